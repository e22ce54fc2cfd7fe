"""Quaternion attitude controller: attitude error to body-rate setpoint."""

import math

import pytest

from fsw.cobot.control.attitude import AttitudeController
from fsw.core.rotation import IDENTITY, q_from_euler

BIG = (100.0, 100.0, 100.0)


def ctl(p=(6.5, 6.5, 2.8), yaw_weight=0.4, rate_max=BIG):
    return AttitudeController(p, yaw_weight, rate_max)


def test_no_error_no_rate():
    c = ctl()
    for q in (IDENTITY, q_from_euler(0.2, -0.1, 1.0)):
        assert c.update(q, q) == pytest.approx((0, 0, 0), abs=1e-12)


@pytest.mark.parametrize("err", [0.01, -0.02, 0.005])
def test_small_roll_error(err):
    c = ctl()
    rates = c.update(IDENTITY, q_from_euler(err, 0, 0))
    assert rates[0] == pytest.approx(6.5 * err, rel=1e-3)
    assert rates[1] == pytest.approx(0, abs=1e-9) and rates[2] == pytest.approx(0, abs=1e-9)


@pytest.mark.parametrize("err", [0.01, -0.02])
def test_small_pitch_error(err):
    c = ctl(p=(6.5, 5.0, 2.8))
    rates = c.update(IDENTITY, q_from_euler(0, err, 0))
    assert rates[1] == pytest.approx(5.0 * err, rel=1e-3)
    assert rates[0] == pytest.approx(0, abs=1e-9) and rates[2] == pytest.approx(0, abs=1e-9)


def test_error_measured_in_body_frame():
    # heading east (yaw 90 deg), a roll error is still about the body x axis
    c = ctl()
    rates = c.update(q_from_euler(0, 0, math.pi / 2), q_from_euler(0.01, 0, math.pi / 2))
    assert rates[0] == pytest.approx(0.065, rel=1e-3)
    assert rates[1] == pytest.approx(0, abs=1e-9)


def test_yaw_error_sign_and_no_tilt():
    c = ctl()
    rates = c.update(IDENTITY, q_from_euler(0, 0, 0.1))
    assert rates[2] > 0
    assert rates[0] == pytest.approx(0, abs=1e-12) and rates[1] == pytest.approx(0, abs=1e-12)
    assert c.update(IDENTITY, q_from_euler(0, 0, -0.1))[2] == pytest.approx(-rates[2])


def test_full_yaw_weight_is_plain_p():
    c = ctl(yaw_weight=1.0)
    assert c.update(IDENTITY, q_from_euler(0, 0, 0.01))[2] == pytest.approx(2.8 * 0.01, rel=1e-3)


def test_yaw_weight_is_compensated_in_the_gain_as_px4_does():
    # PX4 divides MC_YAW_P by MC_YAW_WEIGHT: a small yaw error gets the same yaw rate at any weight,
    # while a large one is reduced by the weighting of the reduced attitude
    heavy, light = ctl(yaw_weight=1.0), ctl(yaw_weight=0.2)
    small = q_from_euler(0.01, 0, 0.02)
    assert light.update(IDENTITY, small)[2] == pytest.approx(heavy.update(IDENTITY, small)[2], rel=0.01)
    # pure yaw error theta: the weighted yaw quaternion gives (P / w) * 2 sin(w theta / 2)
    for w, c in ((1.0, heavy), (0.2, light)):
        assert c.update(IDENTITY, q_from_euler(0, 0, 2.5))[2] == pytest.approx(2.8 / w * 2 * math.sin(w * 2.5 / 2), rel=1e-6)
    zero = ctl(yaw_weight=0.0).update(IDENTITY, q_from_euler(0, 0, 0.5))
    assert zero[2] == pytest.approx(0, abs=1e-12)


def test_large_yaw_error_does_not_cost_tilt():
    # with a large yaw error and a tilt error, the tilt correction keeps its full size
    c = ctl()
    for yaw in (0.0, 0.5, 1.0, 2.5):
        rates = c.update(IDENTITY, q_from_euler(0.02, 0, yaw))
        assert math.hypot(rates[0], rates[1]) == pytest.approx(6.5 * 0.02, rel=0.01)


def test_rate_limits():
    c = ctl(rate_max=(0.5, 0.4, 0.3))
    assert c.update(IDENTITY, q_from_euler(0.5, 0, 0))[0] == pytest.approx(0.5)
    assert c.update(IDENTITY, q_from_euler(0, -0.5, 0))[1] == pytest.approx(-0.4)
    assert c.update(IDENTITY, q_from_euler(0, 0, -1.5))[2] == pytest.approx(-0.3)
    rates = c.update(IDENTITY, q_from_euler(0.5, -0.5, 1.5))
    assert abs(rates[0]) <= 0.5 + 1e-12 and abs(rates[1]) <= 0.4 + 1e-12 and abs(rates[2]) <= 0.3 + 1e-12


def test_upside_down_setpoint_still_corrects():
    c = ctl()
    rates = c.update(IDENTITY, q_from_euler(math.pi, 0, 0))
    assert all(math.isfinite(r) for r in rates)
    assert math.hypot(*rates) > 1.0


def test_yaw_feedforward_in_body_frame():
    c = ctl()
    level = c.update(IDENTITY, IDENTITY, yawspeed_ff=0.5)
    assert level == pytest.approx((0, 0, 0.5))
    # rolled +90 deg (right wing down), the world down axis is the body's +y axis
    rolled = q_from_euler(math.pi / 2, 0, 0)
    r = c.update(rolled, rolled, yawspeed_ff=0.5)
    assert r == pytest.approx((0, 0.5, 0), abs=1e-9)
