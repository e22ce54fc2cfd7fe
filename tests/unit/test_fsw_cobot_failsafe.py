"""Failsafes: every row of every action table, latching and clearing, fallbacks, takeover."""

import pytest

from fsw.cobot.commander import MODE_REQUIREMENTS
from fsw.cobot.failsafe import (
    ACTION_STATES, BATTERY_OPTIONS, GEOFENCE_OPTIONS, LINK_LOSS_OPTIONS, MOTOR_FAILURE_OPTIONS,
    OFFBOARD_LOSS_ACTIONS, Action, Failsafe, Flags,
)
from fsw.cobot.topics import NavState

S = 1_000_000
T0 = 10 * S  # well after the spool-up window of an arming at 0


def runs_all(mode):
    return True


def runs_without_position(mode):
    return "position" not in MODE_REQUIREMENTS[mode]


def runs_nothing_but_descend(mode):
    return mode is NavState.DESCEND


@pytest.fixture
def events():
    return []


@pytest.fixture
def fs(params, events):
    f = Failsafe(params, lambda sev, text: events.append((sev, text)))
    f.update(0, healthy(), True, NavState.AUTO_LOITER, runs_all)  # armed at t = 0
    return f


def healthy(**changes) -> Flags:
    flags = Flags(manual_control_lost=False, offboard_signal_lost=False)
    for k, v in changes.items():
        setattr(flags, k, v)
    return flags


def expected_state(action, intended):
    return ACTION_STATES.get(action, intended) if action > Action.WARN else intended


# --- every row of the tables -------------------------------------------------------------------

@pytest.mark.parametrize("value,option", sorted(LINK_LOSS_OPTIONS.items()))
def test_data_link_loss_every_nav_dll_act(params, fs, value, option):
    params.set("NAV_DLL_ACT", value)
    d = fs.update(T0, healthy(gcs_connection_lost=True), True, NavState.AUTO_LOITER, runs_all)
    assert d.action is option.action
    assert d.nav_state is expected_state(option.action, NavState.AUTO_LOITER)
    if option.action > Action.WARN:
        assert d.causes == ["data link lost"]


@pytest.mark.parametrize("value,option", sorted(LINK_LOSS_OPTIONS.items()))
def test_manual_control_loss_every_nav_rcl_act(params, fs, value, option):
    params.set("NAV_RCL_ACT", value)
    d = fs.update(T0, healthy(manual_control_lost=True), True, NavState.POSCTL, runs_all)
    assert d.action >= option.action  # POSCTL without sticks also falls back
    if option.action > Action.WARN:
        assert d.action is option.action


@pytest.mark.parametrize("value,option", sorted(GEOFENCE_OPTIONS.items()))
def test_geofence_every_gf_action(params, fs, value, option):
    params.set("GF_ACTION", value)
    d = fs.update(T0, healthy(geofence_breached=True), True, NavState.AUTO_MISSION, runs_all)
    assert d.action is option.action
    assert d.nav_state is expected_state(option.action, NavState.AUTO_MISSION)


@pytest.mark.parametrize("value,option", sorted(MOTOR_FAILURE_OPTIONS.items()))
def test_motor_failure_every_com_act_fail_act(params, fs, value, option):
    params.set("COM_ACT_FAIL_ACT", value)
    d = fs.update(T0, healthy(fd_motor_failure=True), True, NavState.AUTO_LOITER, runs_all)
    assert d.action is option.action


@pytest.mark.parametrize("level_act,option", sorted(BATTERY_OPTIONS.items()))
def test_battery_every_level_and_com_low_bat_act(params, fs, level_act, option):
    level, act = level_act
    params.set("COM_LOW_BAT_ACT", act)
    d = fs.update(T0, healthy(battery_warning=level), True, NavState.AUTO_MISSION, runs_all)
    assert d.action is option.action
    assert d.nav_state is expected_state(option.action, NavState.AUTO_MISSION)


@pytest.mark.parametrize("value,action", sorted(OFFBOARD_LOSS_ACTIONS.items()))
def test_offboard_loss_every_com_obl_rc_act(params, fs, value, action):
    params.set("COM_OBL_RC_ACT", value)
    d = fs.update(T0, healthy(offboard_signal_lost=True), True, NavState.OFFBOARD, runs_all)
    assert d.action is action
    assert d.nav_state is expected_state(action, NavState.OFFBOARD)


def test_offboard_loss_without_sticks_takes_the_manual_control_loss_action(params, fs):
    params.set("COM_OBL_RC_ACT", 0)  # position mode needs sticks
    params.set("NAV_RCL_ACT", 3)  # land
    d = fs.update(T0, healthy(offboard_signal_lost=True, manual_control_lost=True), True, NavState.OFFBOARD,
                  lambda m: "manual" not in MODE_REQUIREMENTS[m])
    assert d.action is Action.LAND and d.nav_state is NavState.AUTO_LAND


def test_offboard_comes_back_with_its_stream(params, fs):
    """The offboard-loss fallback is level-triggered: PX4 returns to OFFBOARD with the stream."""
    params.set("COM_OBL_RC_ACT", 5)
    assert fs.update(T0, healthy(offboard_signal_lost=True), True, NavState.OFFBOARD, runs_all).nav_state is NavState.AUTO_LOITER
    d = fs.update(T0 + S, healthy(), True, NavState.OFFBOARD, runs_all)
    assert d.action is Action.NONE and d.nav_state is NavState.OFFBOARD


# --- latching, clearing, exceptions ---------------------------------------------------------------

def test_link_loss_stays_after_the_link_returns_until_the_user_switches_mode(params, fs, events):
    params.set("NAV_DLL_ACT", 2)
    assert fs.update(T0, healthy(gcs_connection_lost=True), True, NavState.AUTO_LOITER, runs_all).action is Action.RTL
    assert any("Failsafe activated: AUTO_RTL (data link lost)" in t for _, t in events)
    assert fs.update(T0 + S, healthy(), True, NavState.AUTO_LOITER, runs_all).action is Action.RTL
    assert fs.takeover_allowed()
    fs.user_mode_changed()
    assert fs.update(T0 + 2 * S, healthy(), True, NavState.AUTO_LOITER, runs_all).action is Action.NONE
    assert events[-1] == (5, "Failsafe cleared")


def test_condition_triggers_on_its_rising_edge_only(params, fs):
    params.set("NAV_DLL_ACT", 2)
    fs.update(T0, healthy(gcs_connection_lost=True), True, NavState.AUTO_LOITER, runs_all)
    fs.user_mode_changed()  # the user takes over while the link is still down
    assert fs.update(T0 + S, healthy(gcs_connection_lost=True), True, NavState.POSCTL, runs_all).action is Action.NONE


def test_terminate_never_clears_and_forbids_takeover(params, fs):
    params.set("NAV_DLL_ACT", 5)
    fs.update(T0, healthy(gcs_connection_lost=True), True, NavState.AUTO_LOITER, runs_all)
    assert not fs.takeover_allowed()
    fs.user_mode_changed()
    assert fs.update(T0 + S, healthy(), True, NavState.AUTO_LOITER, runs_all).action is Action.TERMINATE


def test_disarm_clears_latched_failsafes(params, fs):
    params.set("NAV_DLL_ACT", 2)
    fs.update(T0, healthy(gcs_connection_lost=True), True, NavState.AUTO_LOITER, runs_all)
    assert fs.update(T0 + S, healthy(), False, NavState.AUTO_LOITER, runs_all).action is Action.NONE
    assert fs.update(T0 + 2 * S, healthy(), True, NavState.AUTO_LOITER, runs_all).action is Action.NONE


@pytest.mark.parametrize("intended,mask,ignored", [
    (NavState.AUTO_MISSION, 1, True), (NavState.AUTO_MISSION, 2, False), (NavState.AUTO_LOITER, 2, True),
    (NavState.AUTO_RTL, 2, True), (NavState.OFFBOARD, 4, True), (NavState.OFFBOARD, 3, False),
    (NavState.POSCTL, 7, False),
])
def test_data_link_loss_exceptions(params, fs, intended, mask, ignored):
    params.set("NAV_DLL_ACT", 3)
    params.set("COM_DLL_EXCEPT", mask)
    d = fs.update(T0, healthy(gcs_connection_lost=True), True, intended, runs_all)
    assert (d.action is Action.NONE) == ignored


def test_data_link_loss_ignored_while_landing_and_disarmed(params, fs):
    params.set("NAV_DLL_ACT", 2)
    assert fs.update(T0, healthy(gcs_connection_lost=True), True, NavState.AUTO_LAND, runs_all).action is Action.NONE
    f2 = Failsafe(params, lambda s, t: None)
    assert f2.update(T0, healthy(gcs_connection_lost=True), False, NavState.AUTO_LOITER, runs_all).action is Action.NONE


def test_manual_control_missing_at_arming_is_not_a_failsafe(params):
    f = Failsafe(params, lambda s, t: None)
    f.update(0, healthy(manual_control_lost=True), True, NavState.AUTO_LOITER, runs_all)
    assert f.update(T0, healthy(manual_control_lost=True), True, NavState.AUTO_LOITER, runs_all).action is Action.NONE


def test_battery_already_low_at_arming_only_warns(params):
    params.set("COM_LOW_BAT_ACT", 2)
    f = Failsafe(params, lambda s, t: None)
    f.update(0, healthy(battery_warning=3), True, NavState.AUTO_LOITER, runs_all)
    assert f.update(T0, healthy(battery_warning=3), True, NavState.AUTO_LOITER, runs_all).action is Action.WARN
    assert f.update(T0 + S, healthy(battery_warning=4), True, NavState.AUTO_LOITER, runs_all).action is Action.LAND


# --- failure detector ---------------------------------------------------------------------------------

def test_attitude_failure_in_spoolup_disarms(params, fs):
    assert fs.update(S, healthy(fd_critical_failure=True), True, NavState.AUTO_LOITER, runs_all).action is Action.DISARM


def test_attitude_failure_in_flight_warns_with_the_circuit_breaker_set(params, fs):
    assert params["CBRK_FLIGHTTERM"] == 121212
    assert fs.update(T0, healthy(fd_critical_failure=True), True, NavState.AUTO_LOITER, runs_all).action is Action.WARN


def test_attitude_failure_in_flight_terminates_without_the_circuit_breaker(params, fs):
    params.set("CBRK_FLIGHTTERM", 0)
    d = fs.update(T0, healthy(fd_critical_failure=True), True, NavState.AUTO_LOITER, runs_all)
    assert d.action is Action.TERMINATE and not fs.takeover_allowed()


# --- fallbacks when a mode cannot run ---------------------------------------------------------------

def test_posctl_without_position_falls_back_to_altctl(fs):
    d = fs.update(T0, healthy(), True, NavState.POSCTL, runs_without_position)
    assert d.action is Action.FALLBACK_ALTCTL and d.nav_state is NavState.ALTCTL


def test_altctl_that_cannot_run_falls_back_to_stabilized(fs):
    d = fs.update(T0, healthy(), True, NavState.ALTCTL, lambda m: m not in (NavState.ALTCTL, NavState.POSCTL))
    assert d.action is Action.FALLBACK_STAB and d.nav_state is NavState.STABILIZED


def test_auto_mode_without_position_descends(fs):
    """Loiter cannot run -> RTL -> Land -> Descend, as PX4's action fallback chain."""
    d = fs.update(T0, healthy(), True, NavState.AUTO_LOITER, runs_without_position)
    assert d.action is Action.DESCEND and d.nav_state is NavState.DESCEND


def test_rtl_action_lands_when_rtl_cannot_run(params, fs):
    params.set("NAV_DLL_ACT", 2)
    d = fs.update(T0, healthy(gcs_connection_lost=True), True, NavState.AUTO_LOITER, lambda m: m is not NavState.AUTO_RTL)
    assert d.action is Action.LAND and d.nav_state is NavState.AUTO_LAND


def test_nothing_runs_but_descend(fs):
    d = fs.update(T0, healthy(), True, NavState.AUTO_MISSION, runs_nothing_but_descend)
    assert d.nav_state is NavState.DESCEND


def test_most_severe_action_wins(params, fs):
    params.set("NAV_DLL_ACT", 1)  # hold
    params.set("COM_LOW_BAT_ACT", 2)  # land at critical
    d = fs.update(T0, healthy(gcs_connection_lost=True, battery_warning=3), True, NavState.AUTO_MISSION, runs_all)
    assert d.action is Action.LAND
    assert fs.active() == ["Critical battery: LAND", "data link lost: HOLD"]


def test_without_an_attitude_even_descend_cannot_run_so_it_terminates(fs):
    d = fs.update(T0, healthy(), True, NavState.AUTO_LOITER, lambda m: False)
    assert d.action is Action.TERMINATE
