"""Land detector: disarmed is landed, liftoff, touchdown after LNDMC_TRIG_TIME."""

import pytest

from fsw.cobot.land_detector import LIFTOFF_HEIGHT_M, LandDetector
from fsw.cobot.topics import VehicleState

S = 1_000_000


def vs(t, z=0.0, vel=(0.0, 0.0, 0.0)):
    return VehicleState(t, (0.0, 0.0, z), vel, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0.0, True)


@pytest.fixture
def ld(params):
    return LandDetector(params)


def airborne(ld, z=-5.0):
    ld.update(vs(0, 0.0), False, 0.0, 0.0)
    assert ld.update(vs(1000, z), True, 0.01, 0.0) is False
    return ld


def test_disarmed_is_landed(ld):
    assert ld.landed
    ld.landed = False
    assert ld.update(vs(0, -10.0, (1.0, 0, 0)), False, 0.5, 0.0) is True
    assert ld.ground_z == -10.0


def test_armed_on_ground_stays_landed(ld):
    ld.update(vs(0), False, 0, 0)
    for i in range(100):
        assert ld.update(vs(i * 10_000, -0.1), True, 0.005, 0.0) is True


def test_liftoff_by_height(ld):
    ld.update(vs(0, 0.0), False, 0, 0)
    assert ld.update(vs(1, -(LIFTOFF_HEIGHT_M - 0.01)), True, 0.01, 0) is True
    assert ld.update(vs(2, -(LIFTOFF_HEIGHT_M + 0.01)), True, 0.01, 0) is False


def test_liftoff_by_climb_rate(ld, params):
    ld.update(vs(0), False, 0, 0)
    assert ld.update(vs(1, 0.0, (0, 0, -2.1 * params["LNDMC_Z_VEL_MAX"])), True, 0.01, 0) is False


def test_touchdown_with_low_thrust_after_trigger_time(ld, params):
    airborne(ld)
    low = 0.2 * params["MPC_THR_HOVER"]
    t0 = 10 * S
    trig = int(params["LNDMC_TRIG_TIME"] * S)
    assert ld.update(vs(t0, -0.1), True, low, 0.0) is False
    assert ld.update(vs(t0 + trig - 1, -0.1), True, low, 0.0) is False
    assert ld.update(vs(t0 + trig, -0.1), True, low, 0.0) is True
    assert ld.ground_z == -0.1


def test_touchdown_by_blocked_descent(ld, params):
    airborne(ld)
    hover = params["MPC_THR_HOVER"]
    t0 = 10 * S
    ld.update(vs(t0, 0.0), True, hover, 0.5)  # commanded descent at 0.5 m/s, no motion
    assert ld.update(vs(t0 + S, 0.0), True, hover, 0.5) is True


def test_no_touchdown_while_hovering(ld, params):
    airborne(ld)
    hover = params["MPC_THR_HOVER"]
    for i in range(500):
        assert ld.update(vs(i * 20_000, -5.0), True, hover, 0.0) is False


def test_no_touchdown_while_moving(ld, params):
    airborne(ld)
    low = 0.1 * params["MPC_THR_HOVER"]
    for i in range(200):
        assert ld.update(vs(i * 20_000, -5.0, (1.0, 0, 0)), True, low, 0.0) is False
    for i in range(200):
        assert ld.update(vs(i * 20_000, -5.0, (0, 0, 0.5)), True, low, 0.0) is False


def test_interrupted_condition_restarts_timer(ld, params):
    airborne(ld)
    low = 0.1 * params["MPC_THR_HOVER"]
    ld.update(vs(0, -0.1), True, low, 0.0)
    ld.update(vs(S // 2, -0.1, (1.0, 0, 0)), True, low, 0.0)  # a gust: moving
    ld.update(vs(S // 2 + 1, -0.1), True, low, 0.0)
    assert ld.update(vs(S, -0.1), True, low, 0.0) is False
    assert ld.update(vs(S // 2 + 1 + S, -0.1), True, low, 0.0) is True
