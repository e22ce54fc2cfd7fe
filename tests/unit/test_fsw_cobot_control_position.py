"""Position controller (NED): hover, vertical and horizontal responses, limits."""

import math

import pytest

from fsw.cobot.control.position import PositionController, attitude_from_thrust
from fsw.cobot.control.position import position_gains
from fsw.core.rotation import q_rotate, q_to_euler

NAN = float("nan")
DT = 0.02
ZERO = (0.0, 0.0, 0.0)


@pytest.fixture
def pc(params):
    return PositionController(position_gains(params))


def tilt(q):
    return math.acos(max(-1.0, min(1.0, q_rotate(q, (0, 0, 1))[2])))


def test_gains_from_params(params):
    g = position_gains(params)
    assert g.gravity == 1.352
    assert g.hover_thrust == params["MPC_THR_HOVER"]
    assert g.tilt_max == pytest.approx(math.radians(35.0))
    assert g.pos_p == (0.95, 0.95, 1.0)


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5])
def test_hover_at_zero_error(pc, params, yaw):
    out = pc.update((1.0, 2.0, -3.0), ZERO, (1.0, 2.0, -3.0), ZERO, yaw, DT)
    assert out.thrust == pytest.approx(params["MPC_THR_HOVER"])
    r, p, y = q_to_euler(out.q_sp)
    assert r == pytest.approx(0, abs=1e-12) and p == pytest.approx(0, abs=1e-12)
    assert y == pytest.approx(yaw, abs=1e-12)
    assert out.vel_sp == pytest.approx(ZERO) and out.acc_sp == pytest.approx(ZERO)


def test_upward_velocity_error_increases_thrust(pc, params):
    hover = params["MPC_THR_HOVER"]
    out = pc.update(ZERO, ZERO, (NAN, NAN, NAN), (0.0, 0.0, -0.5), 0.0, DT)  # climb at 0.5 m/s
    assert out.acc_sp[2] < 0
    assert out.thrust > hover
    # collective scales hover thrust by (g - a_z) / g (NED: a_z < 0 is up)
    assert out.thrust == pytest.approx(hover * (1.352 - out.acc_sp[2]) / 1.352)
    down = PositionController(position_gains(params)).update(ZERO, ZERO, (NAN, NAN, NAN), (0, 0, 0.5), 0.0, DT)
    assert down.thrust < hover


def test_position_below_setpoint_climbs(pc, params):
    out = pc.update((0, 0, 0), ZERO, (0, 0, -1.0), ZERO, 0.0, DT)  # setpoint 1 m higher
    assert out.vel_sp[2] == pytest.approx(-1.0)  # MPC_Z_P = 1
    assert out.thrust > params["MPC_THR_HOVER"]


def test_north_acceleration_pitches_nose_down(pc, params):
    out = pc.update(ZERO, ZERO, (NAN, NAN, NAN), (1.0, 0.0, 0.0), 0.0, DT)
    assert out.acc_sp[0] > 0
    r, p, y = q_to_euler(out.q_sp)
    assert p < 0 and abs(r) < 1e-9
    # the thrust (body -z) points north and up
    thrust_dir = q_rotate(out.q_sp, (0, 0, -1))
    assert thrust_dir[0] > 0 and thrust_dir[2] < 0
    # level flight needs more collective when tilted
    assert out.thrust > params["MPC_THR_HOVER"]
    # tilt angle of a = g tan(theta)
    assert math.tan(-p) == pytest.approx(out.acc_sp[0] / 1.352, rel=1e-9)


def test_east_acceleration_rolls_right(pc):
    out = pc.update(ZERO, ZERO, (NAN, NAN, NAN), (0.0, 1.0, 0.0), 0.0, DT)
    r, p, _ = q_to_euler(out.q_sp)
    assert r > 0 and abs(p) < 1e-9


def test_tilt_limited(pc, params):
    out = pc.update(ZERO, ZERO, (100.0, 50.0, NAN), ZERO, 0.3, DT)
    assert tilt(out.q_sp) == pytest.approx(math.radians(params["MPC_TILTMAX_AIR"]), abs=1e-9)
    assert q_to_euler(out.q_sp)[2] == pytest.approx(0.3)


def test_velocity_limits(pc, params):
    out = pc.update(ZERO, ZERO, (300.0, 400.0, -100.0), ZERO, 0.0, DT)
    assert math.hypot(out.vel_sp[0], out.vel_sp[1]) == pytest.approx(params["MPC_XY_VEL_MAX"])
    assert out.vel_sp[0] / out.vel_sp[1] == pytest.approx(0.75)  # direction kept
    assert out.vel_sp[2] == pytest.approx(-params["MPC_Z_VEL_MAX_UP"])
    out = PositionController(position_gains(params)).update(ZERO, ZERO, (0, 0, 100.0), ZERO, 0.0, DT)
    assert out.vel_sp[2] == pytest.approx(params["MPC_Z_VEL_MAX_DN"])


def test_thrust_limits(params):
    params.set("MPC_THR_MAX", 0.01)  # below what a 2 m/s climb command asks for
    up = PositionController(position_gains(params)).update(ZERO, ZERO, (NAN, NAN, NAN), (0, 0, -100.0), 0.0, DT)
    assert up.thrust == pytest.approx(0.01)
    pc2 = PositionController(position_gains(params))
    down = pc2.update((0, 0, -10), (0, 0, -5.0), (NAN, NAN, NAN), (0, 0, 1.0), 0.0, DT)
    assert down.thrust == pytest.approx(params["MPC_THR_MIN"])


def test_velocity_feedforward_added_to_position_loop(pc):
    out = pc.update((0, 0, 0), ZERO, (1.0, 0.0, 0.0), (0.5, 0.2, 0.0), 0.0, DT)
    assert out.vel_sp == pytest.approx((0.95 + 0.5, 0.2, 0.0))


def test_nan_velocity_feedforward_ignored(pc):
    out = pc.update((0, 0, 0), ZERO, (1.0, 0.0, 0.0), (NAN, NAN, NAN), 0.0, DT)
    assert out.vel_sp == pytest.approx((0.95, 0.0, 0.0))


def test_integrator_accumulates_and_resets(pc, params):
    for _ in range(10):
        pc.update(ZERO, ZERO, (NAN, NAN, NAN), (0.1, 0, 0), 0.0, DT)
    assert pc.vel_int[0] == pytest.approx(10 * params["MPC_XY_VEL_I_ACC"] * 0.1 * DT)
    pc.reset()
    assert pc.vel_int == [0.0, 0.0, 0.0]
    out = pc.update(ZERO, ZERO, ZERO, ZERO, 0.0, DT)
    assert out.thrust == pytest.approx(params["MPC_THR_HOVER"])


def test_integrator_limited_to_gravity(pc):
    for _ in range(5000):
        pc.update(ZERO, ZERO, (NAN, NAN, NAN), (3.0, 0, 0), 0.0, DT)
    assert abs(pc.vel_int[0]) <= 1.352 + 1e-12


def test_vertical_integrator_stops_at_max_thrust(params):
    params.set("MPC_THR_MAX", 0.01)
    pc = PositionController(position_gains(params))
    for _ in range(200):
        out = pc.update(ZERO, ZERO, (NAN, NAN, NAN), (0, 0, -100.0), 0.0, DT)
    assert out.thrust == pytest.approx(params["MPC_THR_MAX"])
    assert pc.vel_int[2] == 0.0  # saturated from the first step: never wound up


def test_derivative_damps_velocity_change(params):
    g = position_gains(params)
    pc = PositionController(g)
    pc.update(ZERO, ZERO, (NAN, NAN, NAN), ZERO, 0.0, DT)
    out = pc.update(ZERO, (0.1, 0, 0), (NAN, NAN, NAN), (0.1, 0, 0), 0.0, DT)
    # no velocity error, but the velocity grew: the D term pushes back
    assert out.acc_sp[0] < 0


@pytest.mark.parametrize("bz", [(0, 0, 1), (0.3, 0, 0.954), (0, -0.2, 0.98), (0.1, 0.1, 0.99)])
@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_attitude_from_thrust(bz, yaw):
    n = math.sqrt(sum(c * c for c in bz))
    bz = tuple(c / n for c in bz)
    q = attitude_from_thrust(bz, yaw)
    assert q_rotate(q, (0, 0, 1)) == pytest.approx(bz, abs=1e-9)
    x = q_rotate(q, (1, 0, 0))
    assert math.atan2(x[1], x[0]) == pytest.approx(yaw, abs=1e-9)
