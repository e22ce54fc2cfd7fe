"""Mission execution logic: item targets per frame, feasibility, and the runner walking the items."""

import math

import pytest

from fsw.cobot.mission import MissionItem
from fsw.cobot.mission_runner import MissionRunner, item_target, mission_problem
from fsw.cobot.topics import Home
from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import mav

NAN = math.nan
HOME = Home(pos=(3.0, -2.0, -0.5), lat=-14.5, lon=-40.0, alt=100.0, yaw=0.0)
REL_INT, AMSL_INT = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_GLOBAL_INT
REL, AMSL = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL
WAYPOINT, TAKEOFF, LAND = mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LAND
RTL, LOITER_TIME, LOITER_UNLIM = mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_LOITER_UNLIM
JUMP, SPEED = mav.MAV_CMD_DO_JUMP, mav.MAV_CMD_DO_CHANGE_SPEED
E7_M = 0.01  # 1e-7 degree on Titan is 4.5 mm


def latlon(north, east, home=HOME):
    """Degrees of the point `north`, `east` metres from home."""
    lat, lon, _ = GeoOrigin(home.lat, home.lon, home.alt).to_global(north, east, 0.0)
    return lat, lon


def nav(seq, command=WAYPOINT, north=0.0, east=0.0, alt=5.0, frame=REL_INT, p1=0.0, p2=0.0, p4=NAN, here=False):
    lat, lon = (0.0, 0.0) if here else latlon(north, east)
    x, y = (int(round(lat * 1e7)), int(round(lon * 1e7))) if frame in (REL_INT, AMSL_INT) else (lat, lon)
    return MissionItem(seq, frame, command, 0, 1, p1, p2, 0.0, p4, x, y, alt)


def do(seq, command, p1=0.0, p2=0.0):
    return MissionItem(seq, mav.MAV_FRAME_MISSION, command, 0, 1, p1, p2, 0.0, 0.0, 0, 0, NAN)


def close(a, b, tol=E7_M):
    return all((math.isnan(x) and math.isnan(y)) or abs(x - y) <= tol for x, y in zip(a, b))


# --- item_target: frames -----------------------------------------------------------------------

@pytest.mark.parametrize("frame,alt", [(REL_INT, 4.0), (AMSL_INT, 104.0), (REL, 4.0), (AMSL, 104.0)])
def test_waypoint_placed_around_home_in_every_global_frame(frame, alt):
    t = item_target(nav(0, north=12.0, east=-7.0, alt=alt, frame=frame), HOME)
    assert close(t.pos, (3.0 + 12.0, -2.0 - 7.0, -0.5 - 4.0))
    assert t.seq == 0 and t.command == WAYPOINT


def test_int_frames_scale_by_1e7_and_float_frames_do_not():
    lat, lon = latlon(30.0, 40.0)
    as_int = MissionItem(0, REL_INT, WAYPOINT, 0, 1, 0, 0, 0, NAN, int(round(lat * 1e7)), int(round(lon * 1e7)), 2.0)
    as_float = MissionItem(0, REL, WAYPOINT, 0, 1, 0, 0, 0, NAN, lat, lon, 2.0)
    assert close(item_target(as_int, HOME).pos, item_target(as_float, HOME).pos)
    assert close(item_target(as_int, HOME).pos, (33.0, 38.0, -2.5))


def test_amsl_below_home_is_below_home():
    t = item_target(nav(0, alt=60.0, frame=AMSL_INT), HOME)
    assert t.pos[2] == pytest.approx(-0.5 + 40.0)


@pytest.mark.parametrize("command", [TAKEOFF, LAND])
def test_lat_lon_zero_on_takeoff_and_land_means_here(command):
    t = item_target(nav(0, command, alt=6.0, here=True), HOME)
    assert math.isnan(t.pos[0]) and math.isnan(t.pos[1])
    if command == TAKEOFF:
        assert t.pos[2] == pytest.approx(-6.5)
    else:
        assert math.isnan(t.pos[2])


def test_lat_lon_zero_on_a_waypoint_is_a_real_place():
    t = item_target(nav(0, WAYPOINT, here=True), HOME)
    assert not math.isnan(t.pos[0]) and math.dist(t.pos[:2], HOME.pos[:2]) > 1e6


def test_land_keeps_its_position_and_descends_to_the_ground():
    t = item_target(nav(0, LAND, north=5.0, east=5.0, alt=3.0), HOME)
    assert close(t.pos[:2], (8.0, 3.0)) and math.isnan(t.pos[2])


def test_rtl_has_no_position():
    assert all(math.isnan(v) for v in item_target(do(0, RTL), HOME).pos)
    assert all(math.isnan(v) for v in item_target(nav(0, RTL, north=9.0), HOME).pos)


# --- item_target: hold, acceptance, yaw --------------------------------------------------------

@pytest.mark.parametrize("command,p1,hold", [
    (WAYPOINT, 2.5, 2.5), (WAYPOINT, -1.0, 0.0), (WAYPOINT, NAN, 0.0), (LOITER_TIME, 7.0, 7.0),
    (LOITER_TIME, NAN, 0.0), (LOITER_UNLIM, 3.0, math.inf), (TAKEOFF, 15.0, 0.0), (LAND, 4.0, 0.0),
])
def test_hold_time(command, p1, hold):
    assert item_target(nav(0, command, p1=p1), HOME).hold_s == hold


@pytest.mark.parametrize("command,p2,radius", [
    (WAYPOINT, 3.0, 3.0), (WAYPOINT, 0.0, 0.0), (WAYPOINT, -2.0, 0.0), (WAYPOINT, NAN, 0.0), (LOITER_TIME, 3.0, 0.0),
])
def test_acceptance_radius_only_from_a_waypoint(command, p2, radius):
    assert item_target(nav(0, command, p2=p2), HOME).acceptance_m == radius


@pytest.mark.parametrize("command,p4,yaw", [
    (WAYPOINT, 90.0, math.pi / 2), (TAKEOFF, -45.0, -math.pi / 4), (WAYPOINT, NAN, NAN), (LAND, 90.0, NAN),
    (LOITER_TIME, 90.0, NAN), (LOITER_UNLIM, 90.0, NAN),
])
def test_yaw_in_degrees_from_waypoint_and_takeoff(command, p4, yaw):
    got = item_target(nav(0, command, p4=p4), HOME).yaw
    assert (math.isnan(got) and math.isnan(yaw)) or got == pytest.approx(yaw)


# --- mission_problem ---------------------------------------------------------------------------

def test_problem_no_mission():
    assert mission_problem([], HOME, 500.0) == "no mission"


def test_problem_no_home():
    assert mission_problem([nav(0)], None, 500.0) == "no home position"


def test_problem_first_waypoint_too_far():
    assert mission_problem([nav(0, north=600.0)], HOME, 500.0) == "first waypoint too far from home (600 m)"
    assert mission_problem([nav(0, north=400.0)], HOME, 500.0) == ""


@pytest.mark.parametrize("limit", [0.0, -1.0])
def test_problem_distance_check_disabled(limit):
    assert mission_problem([nav(0, north=9000.0)], HOME, limit) == ""


def test_problem_only_the_first_positioned_nav_item_counts():
    far = nav(1, north=600.0)
    assert mission_problem([nav(0, north=10.0), far], HOME, 500.0) == ""
    assert mission_problem([do(0, SPEED, p2=2.0), far], HOME, 500.0).startswith("first waypoint too far")
    assert mission_problem([do(0, RTL), far], HOME, 500.0).startswith("first waypoint too far")


def test_problem_follows_mis_dist_1wp_from_the_params(params):
    items = [nav(0, east=450.0)]
    assert mission_problem(items, HOME, params["MIS_DIST_1WP"]) == ""
    params.set("MIS_DIST_1WP", 400.0)
    assert mission_problem(items, HOME, params["MIS_DIST_1WP"]) == "first waypoint too far from home (450 m)"


# --- MissionRunner -----------------------------------------------------------------------------

def fly(runner, limit=50):
    """Fly every NAV_ item at once; the order of the items flown."""
    flown = []
    for _ in range(limit):
        t = runner.active(HOME)
        if t is None:
            break
        flown.append(t.seq)
        runner.complete()
    return flown


def test_fresh_runner_is_empty():
    r = MissionRunner()
    assert r.active(HOME) is None and r.finished and r.drain_reached() == []


def test_walks_nav_items_and_reports_reached():
    r = MissionRunner()
    r.load([nav(0), nav(1, north=5.0), nav(2, LAND)])
    assert not r.finished and r.current == 0
    assert fly(r) == [0, 1, 2]
    assert r.finished and r.current == 3
    assert r.drain_reached() == [0, 1, 2]
    assert r.drain_reached() == []


def test_do_items_take_effect_and_count_as_reached():
    r = MissionRunner()
    r.load([do(0, SPEED, p2=2.5), do(1, mav.MAV_CMD_DO_SET_CAM_TRIGG_DIST), nav(2, north=5.0)])
    t = r.active(HOME)
    assert t.seq == 2 and r.current == 2
    assert r.speed == 2.5
    assert r.drain_reached() == [0, 1]


@pytest.mark.parametrize("p2", [-1.0, 0.0, NAN])
def test_change_speed_without_a_speed_changes_nothing(p2):
    r = MissionRunner()
    r.load([do(0, SPEED, p2=1.5), do(1, SPEED, p2=p2), nav(2)])
    r.active(HOME)
    assert r.speed == 1.5


def test_do_jump_repeats_the_given_number_of_times():
    r = MissionRunner()
    r.load([nav(0), nav(1, north=3.0), do(2, JUMP, p1=0, p2=2)])
    assert fly(r) == [0, 1, 0, 1, 0, 1]
    assert r.drain_reached() == [0, 1, 2, 0, 1, 2, 0, 1, 2]
    assert r.finished


def test_do_jump_into_the_middle():
    r = MissionRunner()
    r.load([nav(0), nav(1), nav(2), do(3, JUMP, p1=1, p2=1), nav(4)])
    assert fly(r) == [0, 1, 2, 1, 2, 4]


@pytest.mark.parametrize("p1,p2", [(0, 0), (5, 3), (-1, 3)])
def test_do_jump_without_repeats_or_target_passes(p1, p2):
    r = MissionRunner()
    r.load([nav(0), do(1, JUMP, p1=p1, p2=p2), nav(2)])
    assert fly(r) == [0, 2]


def test_do_jump_forever():
    r = MissionRunner()
    r.load([nav(0), do(1, JUMP, p1=0, p2=-1)])
    assert fly(r, limit=40) == [0] * 40
    assert not r.finished


def test_jump_counts_restart_on_load():
    items = [nav(0), do(1, JUMP, p1=0, p2=1)]
    r = MissionRunner()
    r.load(items)
    assert fly(r) == [0, 0]
    r.load(items)
    assert fly(r) == [0, 0]


def test_jump_loop_without_a_nav_item_is_bounded():
    r = MissionRunner()
    r.load([do(0, SPEED, p2=2.0), do(1, JUMP, p1=0, p2=-1), nav(2)])
    assert r.active(HOME) is None
    assert r.finished
    assert 0 < len(r.drain_reached()) <= 4 * 3 + 4


def test_finite_jump_loop_without_a_nav_item_ends():
    r = MissionRunner()
    r.load([do(0, JUMP, p1=0, p2=3)])
    assert r.active(HOME) is None and r.finished and r.current == 1
    assert r.drain_reached() == [0, 0, 0, 0]


def test_jump_loop_without_a_nav_item_stays_finished_quietly():
    r = MissionRunner()
    r.load([do(0, JUMP, p1=0, p2=-1)])
    assert r.active(HOME) is None
    r.drain_reached()
    assert r.active(HOME) is None
    assert r.drain_reached() == []


def test_rtl_item_hands_over_without_reached():
    r = MissionRunner()
    r.load([nav(0), do(1, RTL), nav(2)])
    assert fly(r, limit=1) == [0]
    t = r.active(HOME)
    assert t.command == RTL and t.seq == 1
    r.hand_over()
    assert r.finished
    assert r.drain_reached() == [0]
    assert r.current == 1


@pytest.mark.parametrize("seq,current,finished", [(-3, 0, False), (0, 0, False), (2, 2, False), (3, 3, True), (9, 3, True)])
def test_set_current_is_clamped(seq, current, finished):
    r = MissionRunner()
    r.load([nav(0), nav(1), nav(2)])
    r.set_current(seq)
    assert (r.current, r.finished) == (current, finished)


def test_set_current_after_finishing_restarts():
    r = MissionRunner()
    r.load([nav(0), nav(1)])
    fly(r)
    assert r.finished
    r.set_current(1)
    assert not r.finished and r.active(HOME).seq == 1


def test_load_starts_at_current_and_forgets_the_speed():
    r = MissionRunner()
    r.load([do(0, SPEED, p2=2.0), nav(1)])
    r.active(HOME)
    assert r.speed == 2.0
    r.load([nav(0), nav(1), nav(2)], current=2)
    assert r.speed is None and r.current == 2 and r.active(HOME).seq == 2
    r.load([nav(0)], current=5)
    assert r.current == 1 and r.finished
