"""Navigator: takeoff goal, loiter braking, land descent speeds, RTL phases."""

import math

import pytest

from fsw.cobot.navigator import Navigator, RtlPhase
from fsw.cobot.topics import Home, NavState, VehicleState

DT = 0.02


def vs(pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), yaw=0.0, alt=None):
    alt = -pos[2] + 100.0 if alt is None else alt
    return VehicleState(0, pos, vel, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, 0.0, 0.0, alt, True)


HOME = Home((0.0, 0.0, 0.0), 0.0, 0.0, 100.0, 0.0)


@pytest.fixture
def nav(params):
    return Navigator(params)


def test_takeoff_goal_from_mis_takeoff_alt(nav, params):
    nav.enter(NavState.AUTO_TAKEOFF, vs(), HOME)
    assert nav.goal_z == pytest.approx(-params["MIS_TAKEOFF_ALT"]) == pytest.approx(-2.5)
    assert nav.goal_xy == (0.0, 0.0)
    params.set("MIS_TAKEOFF_ALT", 7.0)
    nav.enter(NavState.AUTO_TAKEOFF, vs(), HOME)
    assert nav.goal_z == pytest.approx(-7.0)


def test_takeoff_goal_relative_to_home(nav):
    home = Home((3.0, 4.0, -1.0), 0.0, 0.0, 101.0, 0.0)
    nav.enter(NavState.AUTO_TAKEOFF, vs((3.0, 4.0, -1.0)), home)
    assert nav.goal_z == pytest.approx(-3.5)


def test_takeoff_commanded_altitude(nav):
    nav.takeoff_alt = 110.0  # AMSL: 10 m above home
    nav.enter(NavState.AUTO_TAKEOFF, vs(), HOME)
    assert nav.goal_z == pytest.approx(-10.0)


def test_takeoff_commanded_below_the_minimum_is_raised(nav, params):
    nav.takeoff_alt = 0.0  # AMSL, below home + MIS_TAKEOFF_ALT (PX4 raises it)
    nav.enter(NavState.AUTO_TAKEOFF, vs(), HOME)
    assert nav.goal_z == pytest.approx(-params["MIS_TAKEOFF_ALT"])


def test_takeoff_ramp_climbs_at_tko_speed_and_finishes(nav, params):
    nav.enter(NavState.AUTO_TAKEOFF, vs(yaw=0.4), HOME)
    max_up = 0.0
    for _ in range(2000):
        sp = nav.update(vs((0, 0, nav.ver.pos[0])), HOME, False, DT)
        max_up = max(max_up, -sp.vel[2])
        assert sp.yaw == 0.4
        if nav.finished:
            break
    assert nav.finished
    assert max_up == pytest.approx(params["MPC_TKO_SPEED"], rel=1e-6)
    assert sp.pos[2] == pytest.approx(-2.5, abs=1e-3)


def test_takeoff_not_finished_until_vehicle_there(nav):
    nav.enter(NavState.AUTO_TAKEOFF, vs(), HOME)
    for _ in range(2000):
        nav.update(vs((0, 0, -1.0)), HOME, False, DT)  # the vehicle stuck at 1 m
    assert not nav.finished


def test_loiter_brakes_to_stopping_point(nav, params):
    nav.enter(NavState.AUTO_LOITER, vs((10.0, 0.0, -5.0), (2.0, 0.0, 0.0)), HOME)
    d = 2.0 ** 2 / (2 * params["MPC_ACC_HOR"])
    assert nav.goal_xy == pytest.approx((10.0 + d, 0.0))
    assert nav.goal_z == pytest.approx(-5.0)
    nav.enter(NavState.AUTO_LOITER, vs((1.0, 2.0, -3.0)), HOME)
    assert nav.goal_xy == (1.0, 2.0) and nav.goal_z == -3.0


def test_hold_at(nav):
    nav.enter(NavState.AUTO_TAKEOFF, vs(), HOME)
    nav.hold_at((3.0, 0.0), -2.5)
    assert nav.mode is NavState.AUTO_LOITER and nav.goal_xy == (3.0, 0.0) and nav.goal_z == -2.5
    for _ in range(3000):
        sp = nav.update(vs(), HOME, False, DT)
    assert sp.pos == pytest.approx((3.0, 0.0, -2.5))
    assert sp.vel == pytest.approx((0, 0, 0))


def test_loiter_ramps_at_cruise_speed(nav, params):
    nav.enter(NavState.AUTO_LOITER, vs((0, 0, -5.0)), HOME)
    nav.hold_at((30.0, 40.0), -5.0)
    speeds = []
    for _ in range(3000):
        sp = nav.update(vs((0, 0, -5.0)), HOME, False, DT)
        speeds.append(math.hypot(sp.vel[0], sp.vel[1]))
    assert max(speeds) == pytest.approx(params["MPC_XY_CRUISE"])


def test_route_moves_the_hold_point_as_each_point_is_reached(nav, params):
    nav.enter(NavState.AUTO_TAKEOFF, vs(), HOME)
    route = [(10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    nav.follow(vs((0.0, 0.0, -2.5)), route, -1.75)
    assert nav.mode is NavState.AUTO_LOITER and nav.goal_xy == route[0] and nav.goal_z == -1.75
    assert nav.route == route[1:] and nav.yaw == pytest.approx(0.0)  # heading for the first point
    goals, pos = [route[0]], (0.0, 0.0, -2.5)
    for _ in range(6000):  # a vehicle that sits on its setpoint
        sp = nav.update(vs(pos), HOME, False, DT)
        pos = sp.pos
        if goals[-1] != nav.goal_xy:
            goals.append(nav.goal_xy)
    assert goals == route and not nav.route  # each in turn, holding at the last
    assert sp.pos == pytest.approx((0.0, 10.0, -1.75)) and sp.vel == pytest.approx((0, 0, 0))
    assert nav.yaw == pytest.approx(math.pi, abs=0.15)  # the last leg runs south (from within NAV_ACC_RAD)


def test_route_waits_for_the_vehicle(nav, params):
    nav.follow(vs((0.0, 0.0, -2.0)), [(10.0, 0.0), (20.0, 0.0)], -2.0)
    for _ in range(3000):  # the setpoint reaches the first point; the vehicle stays behind
        nav.update(vs((10.0 - 1.5 * params["NAV_ACC_RAD"], 0.0, -2.0)), HOME, False, DT)
    assert nav.goal_xy == (10.0, 0.0)
    nav.update(vs((10.0 - 0.5 * params["NAV_ACC_RAD"], 0.0, -2.0)), HOME, False, DT)
    assert nav.goal_xy == (20.0, 0.0)


def test_a_new_mode_or_reposition_drops_the_route(nav):
    nav.follow(vs(), [(10.0, 0.0), (20.0, 0.0)], -2.0)
    nav.reposition(vs(), (5.0, 5.0), -3.0, math.nan)
    assert nav.route == [] and nav.goal_xy == (5.0, 5.0)
    nav.follow(vs(), [(10.0, 0.0), (20.0, 0.0)], -2.0)
    nav.enter(NavState.AUTO_LOITER, vs((1.0, 1.0, -2.0)), HOME)
    assert nav.route == [] and nav.goal_xy == (1.0, 1.0)


@pytest.mark.parametrize("height,speed_param", [(2.0, "MPC_LAND_SPEED"), (20.0, "MPC_Z_VEL_MAX_DN")])
def test_land_descent_speed(nav, params, height, speed_param):
    state = vs((1.0, 2.0, -height))
    nav.enter(NavState.AUTO_LAND, state, HOME)
    sp = nav.update(state, HOME, False, DT)
    assert math.isnan(sp.pos[2])  # velocity control on the vertical axis
    assert sp.vel[2] == pytest.approx(params[speed_param])  # NED: positive is down
    assert sp.pos[:2] == pytest.approx((1.0, 2.0))


def test_land_without_home_descends_slowly(nav, params):
    state = vs((0, 0, -50.0))
    nav.enter(NavState.AUTO_LAND, state, None)
    assert nav.update(state, None, False, DT).vel[2] == pytest.approx(params["MPC_LAND_SPEED"])


def test_rtl_phases(nav, params):
    start = vs((20.0, -10.0, -3.0))
    nav.enter(NavState.AUTO_RTL, start, HOME)
    assert nav.rtl_phase is RtlPhase.CLIMB
    assert nav.goal_z == pytest.approx(-params["RTL_RETURN_ALT"])
    assert nav.goal_xy == (20.0, -10.0)
    # climbing: horizontal setpoint stays put
    sp = nav.update(start, HOME, False, DT)
    assert nav.rtl_phase is RtlPhase.CLIMB and sp.pos[:2] == pytest.approx((20.0, -10.0))
    # reached return altitude: return to home
    nav.update(vs((20.0, -10.0, -10.0)), HOME, False, DT)
    assert nav.rtl_phase is RtlPhase.RETURN and nav.goal_xy == (0.0, 0.0)
    # still far from home
    nav.update(vs((5.0, -3.0, -10.0)), HOME, False, DT)
    assert nav.rtl_phase is RtlPhase.RETURN
    # within NAV_ACC_RAD of home: descend to RTL_DESCEND_ALT
    nav.update(vs((0.5, 0.2, -10.0)), HOME, False, DT)
    assert nav.rtl_phase is RtlPhase.DESCEND
    assert nav.goal_z == pytest.approx(-params["RTL_DESCEND_ALT"])
    # at descend altitude: land
    sp = nav.update(vs((0.1, 0.0, -5.2)), HOME, False, DT)
    assert nav.rtl_phase is RtlPhase.LAND
    assert math.isnan(sp.pos[2]) and sp.vel[2] > 0


def test_rtl_above_return_altitude_keeps_altitude(nav):
    nav.enter(NavState.AUTO_RTL, vs((5.0, 5.0, -30.0)), HOME)
    assert nav.goal_z == pytest.approx(-30.0)
    nav.update(vs((5.0, 5.0, -30.0)), HOME, False, DT)
    assert nav.rtl_phase is RtlPhase.RETURN


def test_rtl_reentry_restarts_at_climb(nav):
    nav.enter(NavState.AUTO_RTL, vs((0, 0, -10.0)), HOME)
    nav.update(vs((0, 0, -10.0)), HOME, False, DT)
    assert nav.rtl_phase is RtlPhase.RETURN
    nav.enter(NavState.AUTO_RTL, vs((0, 0, -10.0)), HOME)
    assert nav.rtl_phase is RtlPhase.CLIMB


def test_rtl_ramp_speed_limited_by_cruise(nav, params):
    nav.enter(NavState.AUTO_RTL, vs((60.0, 0.0, -10.0)), HOME)
    speeds = []
    for _ in range(500):
        sp = nav.update(vs((60.0, 0.0, -10.0)), HOME, False, DT)
        speeds.append(math.hypot(sp.vel[0], sp.vel[1]))
    assert nav.rtl_phase is RtlPhase.RETURN
    assert sp.vel[0] < 0  # heading home
    assert max(speeds) <= params["MPC_XY_CRUISE"] + 1e-9
