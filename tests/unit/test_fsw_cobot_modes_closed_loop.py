"""Closed loop (real pybullet Cobot, real noisy sensors, the estimator): missions, offboard,
manual modes, failsafes and injected failures, flown in one process on simulation time."""

import math

import pytest

from fsw.cobot.failsafe import Action
from fsw.cobot.manual_control import Sticks
from fsw.cobot.mission import MissionItem
from fsw.cobot.offboard import ACC_IGNORE, POS_IGNORE, YAW_IGNORE
from fsw.cobot.topics import NavState
from fsw.core.geo import SOTRA_PATERA, GeoOrigin
from fsw.core.rotation import q_to_euler
from fsw.core.mavlink import mav
from tests.closed_loop import ClosedLoop

S = 1_000_000


@pytest.fixture
def cl():
    loop = ClosedLoop()
    loop.run(2.0)
    yield loop
    loop.close()


def arm(cl, mode):
    cmd = cl.fsw.commander
    answer = cmd.request_mode(mode)
    assert answer.ok, answer.reason
    answer = cmd.request_arm(cl.time_usec)
    assert answer.ok, answer.reason


def take_off(cl):
    arm(cl, NavState.AUTO_TAKEOFF)
    assert cl.run(20.0, until=lambda: cl.fsw.commander.nav_state is NavState.AUTO_LOITER)


def waypoint(seq, north, east, alt, command=mav.MAV_CMD_NAV_WAYPOINT, hold=0.0, home=None):
    origin = GeoOrigin(home.lat, home.lon, home.alt)
    lat, lon, _ = origin.to_global(north - home.pos[0], east - home.pos[1], 0.0)
    return MissionItem(seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, int(seq == 0), 1, hold, 0.0, 0.0,
                       math.nan, int(round(lat * 1e7)), int(round(lon * 1e7)), alt)


def test_mission_from_the_ground_reaches_every_item_and_lands(cl):
    fsw = cl.fsw
    home = fsw.home.latest
    x, y = home.pos[0], home.pos[1]
    items = [
        waypoint(0, x + 4, y, 3.0, hold=1.0, home=home),
        MissionItem(1, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, 2.5, -1, 0, 0, 0, 0),
        waypoint(2, x + 4, y + 4, 4.0, home=home),
        waypoint(3, x, y, 3.0, command=mav.MAV_CMD_NAV_LAND, home=home),
    ]
    fsw.modes.load_mission(items, 0, True)
    arm(cl, NavState.AUTO_MISSION)
    reached = []

    def progress():
        reached.extend(fsw.navigator.mission.drain_reached())
        return not fsw.commander.armed

    assert cl.run(90.0, until=progress), "the mission never ended disarmed"
    assert reached == [0, 1, 2, 3]
    assert fsw.navigator.mission.speed == 2.5
    s = fsw.state.latest
    assert math.dist(s.pos[:2], (x, y)) < 1.0  # landed at the land item


def test_mission_do_jump_repeats(cl):
    fsw = cl.fsw
    take_off(cl)
    home = fsw.home.latest
    x, y = home.pos[0], home.pos[1]
    items = [
        waypoint(0, x + 2, y, 2.5, home=home),
        waypoint(1, x, y, 2.5, home=home),
        MissionItem(2, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_JUMP, 0, 1, 0, 1, 0, 0, 0, 0, 0),
    ]
    fsw.modes.load_mission(items, 0, True)
    assert fsw.commander.request_mode(NavState.AUTO_MISSION).ok
    reached = []
    assert cl.run(60.0, until=lambda: reached.extend(fsw.navigator.mission.drain_reached()) or fsw.navigator.mission.finished)
    assert reached == [0, 1, 2, 0, 1, 2]


def test_mission_refused_without_items(cl):
    answer = cl.fsw.commander.request_mode(NavState.AUTO_MISSION)
    assert not answer.ok and "no valid mission" in answer.reason


def test_comm_chain_flies_into_the_lava_tube_clear_of_its_walls(cl):
    """Station 2 of the default tube's chain (55 m apart from 15 m in front): 40 m in, from the pad."""
    fsw, cave = cl.fsw, cl.scene.cave
    take_off(cl)
    east, north, _ = cave.world(0.0)
    lat, lon, _ = SOTRA_PATERA.to_global(north, east, 0.0)
    assert fsw.modes.comm_chain(lat, lon, 2, 55.0, 1.75, cave.heading, 15.0).ok
    held = cave.world(40.0)
    widest, low, high, gap = 0.0, math.inf, 0.0, math.inf

    def flown():
        nonlocal widest, low, high, gap
        e, n, up = cl.vehicle.state[0]
        along, across = cave.local(e, n)
        if abs(across) >= cave.width / 2:  # not in line with the opening: how close to the walls
            gap = min(gap, float(cave.footprint_distance(e, n)))
        elif along >= 0:  # in the tube
            widest, low, high = max(widest, abs(across)), min(low, up), max(high, up)
        return not fsw.navigator.route and math.dist((e, n), held[:2]) < 0.5 and math.hypot(*fsw.state.latest.vel[:2]) < 0.1

    assert cl.run(300.0, until=flown), "never held at the station"
    assert fsw.commander.nav_state is NavState.AUTO_LOITER
    assert widest < cave.width / 2 - 1.5  # the body (0.4 m) stays well off the side walls
    assert 1.0 < low and high < cave.height - 1.0  # and off floor and roof, at 1.75 m above home
    assert gap > 2.0  # on the way to the entrance it passed the corner of the tube with room to spare


def test_offboard_velocity_then_loss_holds(cl):
    fsw = cl.fsw
    take_off(cl)
    fsw.p.set("COM_OBL_RC_ACT", 5)  # hold
    mask = POS_IGNORE | ACC_IGNORE | YAW_IGNORE

    def stream(vel):
        fsw.offboard.position_target(cl.time_usec, mav.MAV_FRAME_LOCAL_NED, mask, (0, 0, 0), vel, (0, 0, 0), 0, 0, None)

    stream((1.0, 0.0, 0.0))
    assert fsw.commander.request_mode(NavState.OFFBOARD).ok
    start = fsw.state.latest.pos
    for _ in range(int(5 / 0.05)):  # 20 Hz for 5 s
        stream((1.0, 0.0, 0.0))
        cl.run(0.05)
    s = fsw.state.latest
    assert s.pos[0] - start[0] > 3.5 and abs(s.vel[0] - 1.0) < 0.3
    cl.run(fsw.p["COM_OF_LOSS_T"] + 0.5)  # the stream stops
    assert fsw.commander.nav_state is NavState.AUTO_LOITER
    assert fsw.commander.failsafe.decision.action is Action.HOLD
    assert any("Failsafe activated: AUTO_LOITER" in t for _, t in cl.messages)
    cl.run(5.0)
    assert math.hypot(*fsw.state.latest.vel[:2]) < 0.2


def test_offboard_refused_without_a_stream(cl):
    answer = cl.fsw.commander.request_mode(NavState.OFFBOARD)
    assert not answer.ok and "offboard" in answer.reason


def test_altctl_with_sticks_climbs_and_holds(cl):
    fsw = cl.fsw
    fsw.manual.update(Sticks(throttle=0.5), cl.time_usec)
    arm(cl, NavState.ALTCTL)
    for _ in range(60):  # 3 s of full climb stick
        fsw.manual.update(Sticks(throttle=1.0), cl.time_usec)
        cl.run(0.05)
    climbed = cl.altitude
    assert climbed > 1.5
    for _ in range(100):
        fsw.manual.update(Sticks(throttle=0.5), cl.time_usec)
        cl.run(0.05)
    assert abs(fsw.state.latest.vel[2]) < 0.2


def test_manual_control_loss_in_posctl_returns(cl):
    fsw = cl.fsw
    take_off(cl)
    fsw.manual.update(Sticks(), cl.time_usec)
    assert fsw.commander.request_mode(NavState.POSCTL).ok
    cl.run(fsw.p["COM_RC_LOSS_T"] + 0.5)  # no more sticks
    assert fsw.commander.nav_state is NavState.AUTO_RTL  # NAV_RCL_ACT 2


def test_data_link_loss_lands(cl):
    fsw = cl.fsw
    fsw.p.set("NAV_DLL_ACT", 3)
    fsw.gcs_heartbeat()
    take_off(cl)
    fsw.gcs_heartbeat()
    cl.run(fsw.p["COM_DL_LOSS_T"] - 1.0)
    assert fsw.commander.nav_state is NavState.AUTO_LOITER
    assert cl.run(2.0, until=lambda: fsw.commander.nav_state is NavState.AUTO_LAND)
    assert cl.run(30.0, until=lambda: not fsw.commander.armed)


def test_fix_failure_descends(cl):
    fsw = cl.fsw
    take_off(cl)
    fsw.p.set("SYS_FAILURE_EN", 1)
    assert fsw.injector.command(mav.FAILURE_UNIT_SENSOR_GPS, mav.FAILURE_TYPE_OFF, 0).ok
    assert cl.run(10.0, until=lambda: fsw.commander.nav_state is NavState.DESCEND)
    assert cl.run(30.0, until=lambda: not fsw.commander.armed), "never landed without a fix"


def test_motor_off_is_detected_and_terminates_when_configured(cl):
    fsw = cl.fsw
    fsw.p.set("SYS_FAILURE_EN", 1)
    fsw.p.set("COM_ACT_FAIL_ACT", 4)
    take_off(cl)
    cl.run(5.0)
    assert fsw.injector.command(mav.FAILURE_UNIT_SYSTEM_MOTOR, mav.FAILURE_TYPE_OFF, 1).ok
    assert cl.run(2.0, until=lambda: fsw.commander.terminated)
    assert fsw.failure_detector.failed_motors == {0}
    assert (0, "Flight termination active") in cl.messages
    cl.run(8.0)
    assert fsw.controls == [0.0] * 4
    assert cl.altitude < 0.3  # it fell


def fly_sticks(cl, sticks, seconds):
    for _ in range(int(seconds / 0.05)):
        cl.fsw.manual.update(sticks, cl.time_usec)
        cl.run(0.05)


def test_stabilized_takes_off_on_throttle_and_stays_level(cl):
    fsw = cl.fsw
    fsw.manual.update(Sticks(throttle=0.0), cl.time_usec)
    arm(cl, NavState.STABILIZED)
    fly_sticks(cl, Sticks(throttle=0.0), 1.0)
    assert fsw.land_detector.landed  # idle throttle: it stays down
    fly_sticks(cl, Sticks(throttle=0.6), 3.0)
    assert cl.altitude > 0.5
    roll, pitch, _ = q_to_euler(fsw.state.latest.q)
    assert abs(roll) < 0.05 and abs(pitch) < 0.05
    fly_sticks(cl, Sticks(throttle=0.6, roll=0.5), 1.0)  # half stick: half of MPC_MAN_TILT_MAX
    roll, _, _ = q_to_euler(fsw.state.latest.q)
    assert roll == pytest.approx(0.5 * math.radians(fsw.p["MPC_MAN_TILT_MAX"]), abs=0.08)


def test_acro_holds_rates_from_the_sticks(cl):
    fsw = cl.fsw
    fsw.manual.update(Sticks(throttle=0.0), cl.time_usec)
    arm(cl, NavState.ACRO)
    fly_sticks(cl, Sticks(throttle=0.6), 3.0)
    assert cl.altitude > 0.5
    fly_sticks(cl, Sticks(throttle=0.6, yaw=0.5), 1.0)
    yaw_rate = fsw.state.latest.rates[2]
    assert yaw_rate == pytest.approx(0.5 * math.radians(fsw.p["MC_ACRO_Y_MAX"]), rel=0.2)
