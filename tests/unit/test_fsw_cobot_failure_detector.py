"""Failure detector: roll/pitch beyond FD_FAIL_R/P for FD_FAIL_*_TTRI, motor under-delivery for
FD_ACT_MOT_TOUT, the enables, latching and reset."""

import math

import pytest

from fsw.cobot.failure_detector import MIN_COMMAND, FailureDetector
from fsw.core.rotation import q_from_euler

S = 1_000_000
DT = 4_000  # one 250 Hz step
T0 = 7 * S
LEVEL = q_from_euler(0.0, 0.0, 1.0)
HEALTHY = [0.5, 0.5, 0.5, 0.5]


def tilted(roll_deg=0.0, pitch_deg=0.0):
    return q_from_euler(math.radians(roll_deg), math.radians(pitch_deg), 1.0)


@pytest.fixture
def fd(params):
    return FailureDetector(params)


def run(fd, start, duration_us, q=LEVEL, commanded=HEALTHY, delivered=HEALTHY):
    """Steps at 250 Hz from `start` through `start + duration_us` inclusive; returns the next step's time."""
    t = start
    while t <= start + duration_us:
        fd.update(t, q, commanded, delivered)
        t += DT
    return t


# --- attitude ----------------------------------------------------------------------------------

@pytest.mark.parametrize("roll,pitch", [(61, 0), (-61, 0), (0, 61), (0, -61), (100, 0), (170, 0), (45, 62)])
def test_attitude_beyond_the_limit_for_the_trigger_time_fails(fd, params, roll, pitch):
    ttri = int(params["FD_FAIL_R_TTRI"] * S)
    assert ttri == int(params["FD_FAIL_P_TTRI"] * S)
    run(fd, T0, ttri - DT, tilted(roll, pitch))
    assert not fd.attitude_failed  # one step short
    fd.update(T0 + ttri, tilted(roll, pitch), HEALTHY, HEALTHY)
    assert fd.attitude_failed
    assert not fd.motor_failed


@pytest.mark.parametrize("roll,pitch", [(59, 0), (0, 59), (-59, 0), (40, 40)])
def test_attitude_within_the_limits_never_fails(fd, roll, pitch):
    run(fd, T0, 5 * S, tilted(roll, pitch))
    assert not fd.attitude_failed


def test_attitude_timer_restarts_when_back_within_limits(fd, params):
    ttri = int(params["FD_FAIL_R_TTRI"] * S)
    t = run(fd, T0, ttri - 2 * DT, tilted(roll_deg=80))
    fd.update(t, LEVEL, HEALTHY, HEALTHY)
    t = run(fd, t + DT, ttri - 2 * DT, tilted(roll_deg=80))
    assert not fd.attitude_failed
    run(fd, t, DT, tilted(roll_deg=80))
    assert fd.attitude_failed


def test_roll_and_pitch_timers_are_separate(fd, params):
    ttri = int(params["FD_FAIL_R_TTRI"] * S)
    # half the time beyond in roll, then half beyond in pitch: neither lasted long enough
    t = run(fd, T0, ttri // 2, tilted(roll_deg=80))
    run(fd, t, ttri // 2, tilted(pitch_deg=80))
    assert not fd.attitude_failed


@pytest.mark.parametrize("limit_param,other,angle", [("FD_FAIL_R", "FD_FAIL_P", (80, 0)), ("FD_FAIL_P", "FD_FAIL_R", (0, 80))])
def test_zero_limit_disables_that_axis(fd, params, limit_param, other, angle):
    params.set(limit_param, 0)
    run(fd, T0, 3 * S, tilted(*angle))
    assert not fd.attitude_failed
    params.set(limit_param, 60)  # the other axis keeps working when only this one is off
    params.set(other, 0)
    run(fd, T0 + 4 * S, 1 * S, tilted(*angle))
    assert fd.attitude_failed


def test_trigger_time_and_limit_follow_the_parameters(fd, params):
    params.set("FD_FAIL_R", 30)
    params.set("FD_FAIL_R_TTRI", 1.0)
    t = run(fd, T0, 1 * S - DT, tilted(roll_deg=35))
    assert not fd.attitude_failed
    fd.update(t, tilted(roll_deg=35), HEALTHY, HEALTHY)
    assert fd.attitude_failed


# --- motors ------------------------------------------------------------------------------------

def test_motor_under_delivery_for_the_timeout_fails_that_motor(fd, params):
    timeout = params["FD_ACT_MOT_TOUT"] * 1000  # ms -> us
    assert timeout == 100_000
    delivered = [0.5, 0.2, 0.5, 0.5]
    t = run(fd, T0, timeout - DT, delivered=delivered)
    assert not fd.motor_failed
    fd.update(t, LEVEL, HEALTHY, delivered)
    assert fd.failed_motors == {1} and fd.motor_failed
    assert not fd.attitude_failed


def test_motor_timeout_is_in_milliseconds(fd, params):
    params.set("FD_ACT_MOT_TOUT", 500)
    dead = [0.0, 0.5, 0.5, 0.5]
    t = run(fd, T0, 496_000, delivered=dead)
    assert not fd.motor_failed
    fd.update(t, LEVEL, HEALTHY, dead)
    assert fd.failed_motors == {0}


def test_several_motors_fail_independently(fd):
    run(fd, T0, 200_000, delivered=[0.0, 0.5, 0.1, 0.5])
    assert fd.failed_motors == {0, 2}


@pytest.mark.parametrize("commanded,delivered", [
    ([0.5] * 4, [0.25] * 4),  # exactly half is still delivering
    ([0.5] * 4, [0.9] * 4),  # more than commanded (a stuck motor) is not under-delivery
    ([MIN_COMMAND] * 4, [0.0] * 4),  # too small a command to judge
    ([0.0] * 4, [0.0] * 4),
])
def test_no_motor_failure_without_under_delivery(fd, commanded, delivered):
    run(fd, T0, 2 * S, commanded=commanded, delivered=delivered)
    assert not fd.motor_failed


def test_motor_timer_restarts_when_it_delivers_again(fd):
    dead = [0.5, 0.5, 0.5, 0.0]
    t = run(fd, T0, 80_000, delivered=dead)
    fd.update(t, LEVEL, HEALTHY, HEALTHY)
    run(fd, t + DT, 80_000, delivered=dead)
    assert not fd.motor_failed


def test_fd_act_en_zero_disables_motor_detection(fd, params):
    params.set("FD_ACT_EN", 0)
    run(fd, T0, 2 * S, tilted(roll_deg=80), delivered=[0.0] * 4)
    assert not fd.motor_failed
    assert fd.attitude_failed  # the attitude check does not depend on FD_ACT_EN


# --- latching and reset ------------------------------------------------------------------------

def test_failures_latch_until_reset(fd, params):
    t = run(fd, T0, 1 * S, tilted(roll_deg=90), delivered=[0.0, 0.5, 0.5, 0.5])
    assert fd.attitude_failed and fd.failed_motors == {0}
    run(fd, t, 5 * S)  # level and healthy again
    assert fd.attitude_failed and fd.failed_motors == {0}


def test_reset_clears_failures_and_timers(fd, params):
    ttri = int(params["FD_FAIL_R_TTRI"] * S)
    t = run(fd, T0, 1 * S, tilted(roll_deg=90), delivered=[0.0] * 4)
    fd.reset()
    assert not fd.attitude_failed and not fd.motor_failed and fd.failed_motors == set()
    assert fd.p is params
    # the timers restart from the reset: another full time-out and trigger time are needed
    timeout = params["FD_ACT_MOT_TOUT"] * 1000
    t = run(fd, t, timeout - DT, tilted(roll_deg=90), delivered=[0.0] * 4)
    assert not fd.attitude_failed and not fd.motor_failed
    t = run(fd, t, ttri - timeout - DT, tilted(roll_deg=90), delivered=[0.0] * 4)
    assert fd.failed_motors == {0, 1, 2, 3} and not fd.attitude_failed
    fd.update(t, tilted(roll_deg=90), HEALTHY, [0.0] * 4)
    assert fd.attitude_failed
