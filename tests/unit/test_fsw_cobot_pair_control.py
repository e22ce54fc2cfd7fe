"""A docked pair rolled and flown by its two flight softwares on two pybullet Cobots
(tests/pair_loop.py): sticks, velocity setpoints and a mission in ROLL, through a lossy link
between the two, parking top up, flying docked, and the refusals."""

import math

import pytest

from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, mav
from fsw.core.rotation import q_rotate
from fsw.cobot.control.roll import roll_angle, rolling_direction
from fsw.cobot.mission import MissionItem
from fsw.cobot.topics import NavState
from tests.pair_loop import PairLoop, lay_docked

VELOCITY_ONLY = 0b110111000111
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
ROLL_MODE = NavState.ROLL.px4_mode


def docked(link_loss: float = 0.0) -> PairLoop:
    pair = PairLoop(link_loss=link_loss)
    lay_docked(pair)
    return pair


@pytest.fixture
def pair():
    p = docked()
    yield p
    p.close()


def rolling(pair: PairLoop) -> None:
    acks = pair.command(2, mav.MAV_CMD_DO_SET_MODE, CUSTOM, *ROLL_MODE)
    assert [a.result for a in acks] == [RESULT_ACCEPTED]
    assert [a.result for a in pair.command(2, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)] == [RESULT_ACCEPTED]


def drive(pair: PairLoop, seconds: float, frame) -> None:
    """Send the top Cobot `frame()` every 0.1 s of simulation time, as a ground station streams."""
    top = pair.cobots[2]
    for _ in range(int(round(seconds * 10))):
        top.take(pair.gcs.encode(frame()))
        pair.run(0.1)


def sticks(pair: PairLoop, pitch: float, yaw: float = 0.0):
    return lambda: pair.gcs.mav.manual_control_encode(2, int(pitch * 1000), 0, 500, int(yaw * 1000), 0)


def velocity(pair: PairLoop, north: float, east: float):
    return lambda: pair.gcs.mav.set_position_target_local_ned_encode(
        0, 2, 1, mav.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY, 0, 0, 0, north, east, 0, 0, 0, 0, 0, 0)


def axle(pair: PairLoop) -> tuple[float, float]:
    """Where the pair's axle is (east, north): the middle of the two Cobots."""
    (a, b) = (pair.cobots[k].vehicle.state[0] for k in (1, 2))
    return (a[0] + b[0]) / 2, (a[1] + b[1]) / 2


def test_the_pitch_stick_rolls_the_pair_at_its_rate_with_both_cobots_rotors(pair):
    rolling(pair)
    base = pair.cobots[1].fsw
    start = axle(pair)
    drive(pair, 2.0, sticks(pair, 0.28))  # 0.28 x SS_ROLL_RATE_MAX 2.5 = 0.7 rad/s
    assert base.commander.nav_state is NavState.PAIR_FOLLOW and base.commander.armed
    base_pushed = 0.0
    for _ in range(20):
        drive(pair, 1.0, sticks(pair, 0.28))
        base_pushed = max(base_pushed, max(base.bus.actuator_outputs.latest))
    speed = math.dist(start, axle(pair)) / 22.0
    assert 0.7 * 0.2 * 0.8 < speed < 0.7 * 0.2 * 1.1  # rate x radius, from rest
    assert base_pushed > 0.01  # the base drives its share (the (n1, n5) rule gives it half)
    assert pair.docking.joints  # still one cylinder


def test_the_pair_keeps_rolling_through_30_percent_loss_between_its_cobots():
    distances = []
    for loss in (0.0, 0.3):
        pair = docked(loss)
        try:
            rolling(pair)
            start = axle(pair)
            drive(pair, 30.0, sticks(pair, 0.28))
            distances.append(math.dist(start, axle(pair)))
            assert pair.cobots[1].fsw.commander.nav_state is NavState.PAIR_FOLLOW
            assert pair.lost > 50 or loss == 0.0
        finally:
            pair.close()
    assert distances[1] > 0.9 * distances[0] > 3.0


def test_a_velocity_setpoint_turns_the_pair_and_rolls_it_along(pair):
    rolling(pair)
    top = pair.cobots[2].fsw
    assert rolling_direction(top.bus.vehicle_state.latest.q) == pytest.approx((-1.0, 0.0), abs=0.02)  # south
    start = axle(pair)
    drive(pair, 60.0, velocity(pair, 0.1, 0.1))  # north-east: 45 degrees to turn
    east, north = (b - a for a, b in zip(start, axle(pair)))
    assert north > 2.0 and east > 2.0
    d = rolling_direction(top.bus.vehicle_state.latest.q)
    assert abs(abs(math.degrees(math.atan2(d[1], d[0]))) - 135) < 15  # its axis turned to roll north-east


def test_a_mission_is_rolled_waypoint_by_waypoint_after_mission_start_in_roll(pair):
    top = pair.cobots[2]
    home = top.fsw.bus.home.latest
    origin = GeoOrigin(home.lat, home.lon, home.alt)
    points = [(-3.0, 0.0), (-3.0, 1.5)]  # north, east of home: behind it, then a little east
    items = []
    for seq, (north, east) in enumerate(points):
        lat, lon, _ = origin.to_global(north, east, 0.0)
        items.append(MissionItem(seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                 0.0, 0.5, 0.0, math.nan, int(lat * 1e7), int(lon * 1e7), 0.0))
    top.fsw.modes.load_mission(items, 0, True)
    rolling(pair)
    acks = pair.command(2, mav.MAV_CMD_MISSION_START)
    assert [a.result for a in acks] == [RESULT_ACCEPTED]
    assert pair.run(150, until=lambda: not top.fsw.pair.rolling_mission)
    assert "Rolled mission finished" in [t for _, t in top.texts]
    state = top.fsw.bus.vehicle_state.latest
    face = q_rotate(state.q, (0.0, 0.0, 0.1))  # the axle, in the top's local frame
    assert math.dist((state.pos[0] + face[0] - home.pos[0], state.pos[1] + face[1] - home.pos[1]), points[-1]) < 0.8


def test_with_no_input_the_pair_parks_top_up_and_may_then_take_off_docked(pair):
    rolling(pair)
    top = pair.cobots[2].fsw
    drive(pair, 3.0, sticks(pair, 0.4))  # a third of a turn
    assert abs(math.degrees(roll_angle(top.bus.vehicle_state.latest.q))) > 30
    acks = pair.command(2, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
    assert acks[0].result == RESULT_TEMPORARILY_REJECTED
    assert "lies on its side" in pair.cobots[2].texts[-1][1]
    assert pair.run(20, until=lambda: abs(math.degrees(roll_angle(top.bus.vehicle_state.latest.q))) < 5)
    pair.run(2.0)
    acks = pair.command(2, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
    assert acks[0].result == RESULT_ACCEPTED, pair.cobots[2].texts[-1]


def fly_docked_to(pair: PairLoop, north: float, east: float) -> None:
    top = pair.cobots[2]
    home = top.fsw.bus.home.latest
    lat, lon, _ = GeoOrigin(home.lat, home.lon, home.alt).to_global(home.pos[0] + north, home.pos[1] + east, 0.0)
    acks = pair.command(2, mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, lat, lon, math.nan)
    assert [a.result for a in acks] == [RESULT_ACCEPTED]


def test_the_pair_takes_off_flies_to_a_point_and_lands_as_one_vehicle(pair):
    top, base = pair.cobots[2], pair.cobots[1]
    cmd = top.fsw.commander
    assert cmd.request_mode(NavState.AUTO_TAKEOFF).ok and cmd.request_arm(pair.time_usec).ok
    worst_tilt = 0.0

    def level() -> bool:
        nonlocal worst_tilt
        up = q_rotate(top.vehicle.state[1], (0.0, 0.0, 1.0))[2]  # the top's z axis, ENU up
        worst_tilt = max(worst_tilt, math.degrees(math.acos(min(up, 1.0))))
        return cmd.nav_state is NavState.AUTO_LOITER

    assert pair.run(30, until=level)
    assert worst_tilt < 10  # the docking plane stays level in the climb
    assert base.fsw.commander.nav_state is NavState.PAIR_FOLLOW and base.fsw.commander.armed
    assert top.vehicle.state[0][2] > 2.0 and base.vehicle.state[0][2] > 1.8  # the base came along
    start = top.vehicle.state[0]
    fly_docked_to(pair, 0.0, 5.0)
    assert pair.run(40, until=lambda: math.dist(top.vehicle.state[0][:2], (start[0] + 5.0, start[1])) < 0.3)
    assert cmd.request_mode(NavState.AUTO_LAND).ok
    assert pair.run(40, until=lambda: not cmd.armed and not base.fsw.commander.armed)
    assert pair.docking.joints and base.fsw.commander.nav_state is NavState.AUTO_LOITER
    assert math.dist(top.vehicle.state[0][:2], (start[0] + 5.0, start[1])) < 0.8  # as a single Cobot lands


def test_roll_is_refused_unless_docked_as_the_top_and_undock_while_rolling(pair):
    acks = pair.command(1, mav.MAV_CMD_DO_SET_MODE, CUSTOM, *ROLL_MODE)
    assert acks[0].result == RESULT_TEMPORARILY_REJECTED
    assert "not docked as a pair's top Cobot" in pair.cobots[1].texts[-1][1]
    rolling(pair)
    assert pair.command(2, mav.MAV_CMD_SS_UNDOCK)[0].result == RESULT_TEMPORARILY_REJECTED
    assert "disarm first" in pair.cobots[2].texts[-1][1]
    assert pair.command(2, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)[0].result == RESULT_ACCEPTED
    assert pair.run(5, until=lambda: not pair.cobots[1].fsw.commander.armed)  # the base was told: idle


def test_a_single_cobot_refuses_roll_with_the_reason():
    pair = PairLoop()
    try:
        pair.run(3.0)
        acks = pair.command(2, mav.MAV_CMD_DO_SET_MODE, CUSTOM, *ROLL_MODE)
        assert acks[0].result == RESULT_TEMPORARILY_REJECTED
        assert pair.cobots[2].texts[-1][1] == "Mode change denied: ROLL: not docked as a pair's top Cobot"
    finally:
        pair.close()
