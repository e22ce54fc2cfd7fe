"""Closed-loop flight with Titan parameters: the flight software flying the pybullet Cobot.

Uses tests/closed_loop.py (real SimVehicle + FlightSoftware in one process, lockstep on
simulation time). Deterministic: sensor noise is seeded; the estimator flies on the noisy sensors.
"""

import math

import pytest

from fsw.cobot.topics import LandedState, NavState, Spool
from fsw.core.rotation import q_rotate, q_to_euler
from tests.closed_loop import ClosedLoop


@pytest.fixture
def cl():
    loop = ClosedLoop()
    yield loop
    loop.close()


def tilt(q):
    return math.acos(max(-1.0, min(1.0, q_rotate(q, (0.0, 0.0, 1.0))[2])))


def take_off(cl):
    cl.run(2.0)
    cmd = cl.fsw.commander
    assert cmd.request_mode(NavState.AUTO_TAKEOFF).ok
    assert cmd.request_arm(cl.time_usec).ok
    assert cl.run(20.0, until=lambda: cmd.nav_state is NavState.AUTO_LOITER), "takeoff never completed"
    assert (6, "Takeoff complete, holding") in cl.messages


def test_on_the_ground_disarmed_motors_off(cl):
    cl.run(2.0)
    assert not cl.fsw.commander.armed
    assert cl.fsw.controls == [0.0] * 4
    assert abs(cl.altitude) < 0.05  # spawned 1 cm above the ground, it settles onto it
    assert cl.fsw.bus.landed_state.latest is LandedState.ON_GROUND


def test_takeoff_settles_at_mis_takeoff_alt_and_stays_level(cl):
    target = cl.fsw_params["MIS_TAKEOFF_ALT"]
    take_off(cl)
    assert cl.fsw.commander.armed and not cl.fsw.land_detector.landed
    cl.run(3.0)
    worst_alt = worst_att = 0.0

    def sample():
        nonlocal worst_alt, worst_att
        s = cl.fsw.state.latest
        r, p, _ = q_to_euler(s.q)
        worst_alt = max(worst_alt, abs(cl.altitude - target))
        worst_att = max(worst_att, abs(r), abs(p))
        return False

    cl.run(5.0, until=sample)
    assert worst_alt < 0.3
    assert worst_att < 0.05
    assert cl.fsw.bus.landed_state.latest is LandedState.IN_AIR
    # horizontal position held over the takeoff point
    assert math.hypot(*cl.fsw.state.latest.pos[:2]) < 0.3


def test_auto_land_descends_lands_and_auto_disarms(cl):
    p = cl.fsw_params
    take_off(cl)
    cl.run(5.0)
    cmd = cl.fsw.commander
    assert cmd.request_mode(NavState.AUTO_LAND).ok
    descent = []
    landed_at = None

    def sample():
        nonlocal landed_at
        if 0.5 < cl.altitude < 2.0:
            descent.append(cl.fsw.state.latest.vel[2])
        if landed_at is None and cl.fsw.land_detector.landed:
            landed_at = cl.time_usec
        return not cmd.armed

    assert cl.run(30.0, until=sample), "never disarmed after landing"
    assert descent, "never descended through 2 m .. 0.5 m"
    mean = sum(descent) / len(descent)
    assert mean == pytest.approx(p["MPC_LAND_SPEED"], abs=0.1)
    assert max(descent) < p["MPC_LAND_SPEED"] + 0.2
    assert landed_at is not None
    assert abs(cl.altitude) < 0.1
    # auto-disarm COM_DISARM_LAND after the touchdown was detected
    assert (cl.time_usec - landed_at) * 1e-6 == pytest.approx(p["COM_DISARM_LAND"], abs=0.05)
    assert (6, "Disarmed (auto, landed)") in cl.messages
    assert cmd.nav_state is NavState.AUTO_LOITER
    cl.run(1.0)
    assert cl.fsw.controls == [0.0] * 4


def test_position_step_converges_within_tilt_limit(cl):
    p = cl.fsw_params
    take_off(cl)
    cl.run(3.0)
    x, y, z = cl.fsw.state.latest.pos
    goal = (x + 3.0, y, z)  # 3 m north
    cl.fsw.navigator.hold_at(goal[:2], goal[2])
    tilt_max = math.radians(p["MPC_TILTMAX_AIR"])
    start = cl.time_usec
    worst_tilt = 0.0
    late_error = 0.0
    worst_alt = 0.0

    def sample():
        nonlocal worst_tilt, late_error, worst_alt
        s = cl.fsw.state.latest
        worst_tilt = max(worst_tilt, tilt(s.q))
        worst_alt = max(worst_alt, abs(s.pos[2] - goal[2]))
        if cl.time_usec - start >= 10_000_000:
            late_error = max(late_error, math.dist(s.pos, goal))
        return False

    cl.run(15.0, until=sample)
    s = cl.fsw.state.latest
    assert math.dist(s.pos, goal) < 0.3
    assert late_error < 0.3  # converged and stayed within 0.3 m for the last 5 s
    assert s.pos[0] - x > 2.7  # it really moved north
    assert worst_tilt <= tilt_max + math.radians(0.25)
    assert worst_alt < 0.3  # altitude held through the manoeuvre


def test_arming_refused_in_land_mode_in_the_loop(cl):
    cl.run(2.0)
    cmd = cl.fsw.commander
    assert cmd.request_mode(NavState.AUTO_LAND).ok
    answer = cmd.request_arm(cl.time_usec)
    assert not answer.ok and "not armable" in answer.reason
    cl.run(1.0)
    assert cl.fsw.controls == [0.0] * 4


# --- the topology: modules on the bus, one schedule table ---------------------------------------
def test_the_schedule_runs_the_modules_in_data_flow_order_at_their_rates(cl):
    assert cl.fsw.schedule.table() == [
        ("sensor_injection", 250.0), ("estimator", 250.0), ("battery_status", 250.0), ("thermal_control", 10.0),
        ("commander", 50.0),
        ("docking", 50.0), ("bay_control", 50.0), ("sampler", 50.0), ("flight_mode_manager", 50.0), ("takeoff", 250.0), ("position_control", 50.0), ("attitude_control", 250.0),
        ("rate_control", 250.0), ("pair_control", 250.0), ("control_allocator", 250.0), ("output_injection", 250.0),
        ("failure_detector", 250.0), ("land_detector", 250.0)]


def off_divider(cl):
    """Step until the next step is not one on which the 50 Hz modules run anyway."""
    cl.run(10.0, until=lambda: cl.fsw.schedule.steps % 5 == 2)


def test_a_mode_switch_is_flown_from_the_next_step_not_the_next_50_hz_one(cl):
    take_off(cl)
    off_divider(cl)
    assert cl.fsw.commander.request_mode(NavState.AUTO_LAND).ok
    cl.step()
    assert cl.fsw.navigator.mode is NavState.AUTO_LAND  # vehicle_status woke the flight modes
    assert cl.fsw.bus.nav_landing.latest


def test_arming_sets_home_at_the_next_step(cl):
    cl.run(2.0)
    home = cl.fsw.home.latest
    off_divider(cl)
    assert cl.fsw.commander.request_arm(cl.time_usec).ok
    cl.step()
    assert cl.fsw.home.latest is not home  # PX4 sets home where it arms; the commander woke for it


def test_touchdown_idles_the_attitude_target_in_the_same_step(cl):
    take_off(cl)
    assert cl.fsw.commander.request_mode(NavState.AUTO_LAND).ok
    bus = cl.fsw.bus
    assert cl.run(60.0, until=lambda: bus.spool.latest is Spool.GROUND_IDLE)
    assert bus.attitude_target.latest.thrust == 0.0  # takeoff_status woke the position control
    assert cl.fsw.controls == [0.0] * 4
