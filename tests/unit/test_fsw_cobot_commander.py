"""Commander: arming table, mode requirements, arming checks, disarm rules, auto-disarm."""

import dataclasses

import pytest

from fsw.cobot.commander import (
    ARMABLE_MODES, ARMING_TABLE, FORCE_MAGIC, MODE_REQUIREMENTS, MODE_TRANSITIONS, REQUIREMENT_TEXT, USER_MODES,
    ArmingEvent, ArmingState, Commander, Conditions,
)
from fsw.cobot.topics import Battery, NavState
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, RESULT_UNSUPPORTED, mav

S = 1_000_000  # microseconds per second


def full_battery(remaining=1.0):
    return Battery(12.4, 1.0, 0.0, remaining, mav.MAV_BATTERY_CHARGE_STATE_OK)


def all_good() -> Conditions:
    return Conditions(rates=True, attitude=True, altitude=True, position=True, home=True, manual=True, offboard=True, mission=True, imu=True,
                      nav_fix=True, landed=True, battery=full_battery(), docked_top=True, docked_base=True)


def put_in(cmd, mode):
    """Make `mode` both the intended and the flown mode."""
    cmd.intended = cmd.nav_state = mode


@pytest.fixture
def events():
    return []


@pytest.fixture
def cmd(params, events):
    return Commander(params, lambda sev, text: events.append((sev, text)))


@pytest.fixture
def ready(cmd):
    """A commander in STANDBY with every condition for arming met."""
    cmd.cond = all_good()
    cmd.update(0)
    assert cmd.arming.state is ArmingState.STANDBY
    return cmd


# --- arming table ------------------------------------------------------------------------------

def test_arming_table_every_row(params):
    rows = Commander(params).arming.rows()
    assert len(rows) == len(ARMING_TABLE)
    for state, event, nxt in rows:
        c = Commander(params)
        c.arming.state = state
        assert c.arming.handle(event) is True
        assert c.arming.state is nxt


def test_arming_table_events_without_row_refused(params):
    for state in ArmingState:
        for event in ArmingEvent:
            if (state, event) in ARMING_TABLE:
                continue
            c = Commander(params)
            c.arming.state = state
            assert c.arming.handle(event) is False, (state, event)
            assert c.arming.state is state


def test_arming_table_shape():
    # no way to arm from INIT, and every way out of ARMED goes to STANDBY
    assert not any(s is ArmingState.INIT and n is ArmingState.ARMED for (s, _), n in ARMING_TABLE.items())
    assert all(n is ArmingState.STANDBY for (s, _), n in ARMING_TABLE.items()
               if s is ArmingState.ARMED and n is not ArmingState.ARMED)


def test_sensors_ready_and_lost(cmd):
    assert cmd.arming.state is ArmingState.INIT
    cmd.cond.imu = True
    cmd.update(0)
    assert cmd.arming.state is ArmingState.INIT  # no nav fix yet
    cmd.cond.nav_fix = True
    cmd.update(1)
    assert cmd.arming.state is ArmingState.STANDBY
    cmd.cond.nav_fix = False
    cmd.update(2)
    assert cmd.arming.state is ArmingState.INIT


def test_arm_disarm_events(ready, events):
    assert ready.request_arm(0).ok
    assert ready.armed and events[-1] == (6, "Armed")
    assert ready.request_arm(1).ok and ready.armed  # arming again is accepted
    assert ready.request_disarm().ok
    assert not ready.armed and events[-1] == (6, "Disarmed")
    assert ready.request_disarm().ok  # disarming a disarmed vehicle is accepted


# --- mode requirements -------------------------------------------------------------------------

def _other_mode(target):
    return NavState.AUTO_LAND if target is not NavState.AUTO_LAND else NavState.AUTO_LOITER


@pytest.mark.parametrize("target", sorted(USER_MODES, key=lambda s: s.name), ids=lambda s: s.name)
def test_mode_accepted_with_all_requirements(cmd, target):
    put_in(cmd, _other_mode(target))
    cmd.cond = Conditions(**{need: True for need in MODE_REQUIREMENTS[target]})
    answer = cmd.request_mode(target)
    assert answer.result == RESULT_ACCEPTED and answer.reason == "" and answer.ok
    assert cmd.nav_state is target


@pytest.mark.parametrize("target,need", [(t, n) for t, needs in MODE_REQUIREMENTS.items() for n in needs
                                         if t in USER_MODES], ids=lambda x: getattr(x, "name", x))
def test_mode_refused_for_each_missing_requirement(cmd, target, need):
    start = _other_mode(target)
    put_in(cmd, start)
    cond = all_good()
    setattr(cond, need, False)
    cmd.cond = cond
    answer = cmd.request_mode(target)
    assert answer.result == RESULT_TEMPORARILY_REJECTED and not answer.ok
    assert answer.reason == f"Mode change denied: {target.name}: {REQUIREMENT_TEXT[need]}"
    assert cmd.nav_state is start and cmd.intended is start


@pytest.mark.parametrize("current", list(NavState), ids=lambda s: s.name)
def test_mode_transition_table_every_row(params, current):
    """Each row: from `current`, every listed mode is reachable and every other one refused."""
    assert set(MODE_TRANSITIONS) == set(NavState)
    for target in NavState:
        c = Commander(params)
        c.cond = all_good()
        put_in(c, current)
        answer = c.request_mode(target)
        assert answer.ok == (target in MODE_TRANSITIONS[current] or target is current), (current, target)
        assert c.nav_state is (target if answer.ok else current)


def test_user_modes_all_have_requirements():
    assert USER_MODES <= set(MODE_REQUIREMENTS)
    assert NavState.DESCEND not in USER_MODES and NavState.AUTO_READY not in USER_MODES


def test_requirement_texts_cover_every_need():
    needs = {n for ns in MODE_REQUIREMENTS.values() for n in ns}
    assert needs == set(REQUIREMENT_TEXT)
    fields = {f.name for f in dataclasses.fields(Conditions)}
    assert needs <= fields


def test_unsupported_mode(cmd):
    unsupported = [s for s in NavState if s not in USER_MODES]
    assert set(unsupported) == {NavState.AUTO_READY, NavState.DESCEND, NavState.PAIR_FOLLOW}
    cmd.cond = all_good()
    for target in unsupported:
        answer = cmd.request_mode(target)
        assert answer.result == RESULT_UNSUPPORTED
        assert "not supported" in answer.reason and target.name in answer.reason
        assert cmd.nav_state is NavState.AUTO_LOITER


def test_same_mode_accepted(cmd):
    assert cmd.nav_state is NavState.AUTO_LOITER
    assert cmd.request_mode(NavState.AUTO_LOITER).ok


# --- arming checks -----------------------------------------------------------------------------

def test_arm_refused_in_init(cmd):
    cmd.cond = all_good()  # conditions met, but update() has not run: still INIT
    answer = cmd.request_arm(0)
    assert answer.result == RESULT_TEMPORARILY_REJECTED
    assert answer.reason == "Arming denied: system not ready (sensors)"
    assert not cmd.armed
    assert not cmd.request_arm(0, force=True).ok  # not even forced


@pytest.mark.parametrize("field,reason", [
    ("imu", "no IMU data"), ("nav_fix", "no navigation fix"), ("position", "no valid position estimate"),
    ("home", "no home position"),
])
def test_arm_refused_missing_condition(ready, field, reason):
    setattr(ready.cond, field, False)
    answer = ready.request_arm(0)
    assert answer.result == RESULT_TEMPORARILY_REJECTED
    assert answer.reason == f"Arming denied: {reason}"
    assert not ready.armed


def test_arm_refused_without_battery(ready):
    ready.cond.battery = None
    assert ready.request_arm(0).reason == "Arming denied: no battery data"
    ready.cond.battery = full_battery(-1.0)
    assert ready.request_arm(0).reason == "Arming denied: no battery data"


def test_arm_refused_low_battery(ready, params):
    ready.cond.battery = full_battery(params["BAT_LOW_THR"] - 0.01)
    answer = ready.request_arm(0)
    assert answer.result == RESULT_TEMPORARILY_REJECTED
    assert "low battery" in answer.reason
    assert not ready.armed
    ready.cond.battery = full_battery(params["BAT_LOW_THR"] + 0.01)
    assert ready.request_arm(0).ok


def test_arm_refused_in_non_armable_mode(ready):
    put_in(ready, NavState.AUTO_LAND)
    answer = ready.request_arm(0)
    assert answer.result == RESULT_TEMPORARILY_REJECTED
    assert answer.reason == "Arming denied: mode AUTO_LAND is not armable"
    assert NavState.AUTO_LAND not in ARMABLE_MODES and NavState.AUTO_RTL not in ARMABLE_MODES


def test_arming_check_order(ready):
    # the first failing check is the one reported
    ready.cond.home = False
    ready.cond.battery = None
    assert ready.arming_check() == "no home position"


def test_arm_forced_skips_checks(ready):
    ready.cond.battery = full_battery(0.01)
    put_in(ready, NavState.AUTO_LAND)
    assert ready.request_arm(0, force=True).ok and ready.armed


def test_force_magic():
    assert FORCE_MAGIC == 21196


# --- disarm ------------------------------------------------------------------------------------

def test_disarm_in_air_refused_unless_forced(ready, events):
    assert ready.request_arm(0).ok
    ready.cond.landed = False
    answer = ready.request_disarm()
    assert answer.result == RESULT_TEMPORARILY_REJECTED
    assert answer.reason == "Disarming denied: not landed"
    assert ready.armed
    assert ready.request_disarm(force=True).ok  # param2 == 21196
    assert not ready.armed and events[-1] == (6, "Disarmed")


def test_disarm_resets_auto_modes(ready):
    for mode in (NavState.AUTO_LAND, NavState.AUTO_RTL, NavState.AUTO_TAKEOFF):
        assert ready.request_arm(0, force=True).ok
        put_in(ready, mode)
        assert ready.request_disarm().ok
        assert ready.nav_state is NavState.AUTO_LOITER and ready.intended is NavState.AUTO_LOITER
    assert ready.request_arm(0).ok
    put_in(ready, NavState.POSCTL)
    ready.request_disarm()
    assert ready.nav_state is NavState.POSCTL


# --- auto-disarm -------------------------------------------------------------------------------

def test_auto_disarm_preflight_without_takeoff(ready, params, events):
    t0 = 5 * S
    assert ready.request_arm(t0).ok
    delay = int(params["COM_DISARM_PRFLT"] * S)
    ready.update(t0 + delay - 1)
    assert ready.armed
    ready.update(t0 + delay)
    assert not ready.armed
    assert events[-1] == (6, "Disarmed (auto, landed)")


def test_auto_disarm_after_landing(ready, params, events):
    t0 = 0
    assert ready.request_arm(t0).ok
    ready.cond.landed = False
    ready.update(t0 + 1 * S)  # took off
    ready.update(t0 + 30 * S)  # long flight: never disarms in the air
    assert ready.armed
    t_land = t0 + 31 * S
    ready.cond.landed = True
    ready.update(t_land)
    delay = int(params["COM_DISARM_LAND"] * S)
    assert delay < params["COM_DISARM_PRFLT"] * S
    ready.update(t_land + delay - 1)
    assert ready.armed
    ready.update(t_land + delay)
    assert not ready.armed
    assert events[-1] == (6, "Disarmed (auto, landed)")


def test_auto_disarm_land_timer_restarts_on_bounce(ready, params):
    assert ready.request_arm(0).ok
    ready.cond.landed = False
    ready.update(1 * S)
    ready.cond.landed = True
    ready.update(2 * S)
    ready.cond.landed = False  # bounced back into the air
    ready.update(3 * S)
    ready.cond.landed = True
    ready.update(4 * S)
    delay = int(params["COM_DISARM_LAND"] * S)
    ready.update(2 * S + delay)  # would have expired counting from the first touchdown
    assert ready.armed
    ready.update(4 * S + delay)
    assert not ready.armed


def test_no_auto_disarm_in_the_pair_modes_and_leaving_one_starts_the_clock_afresh(ready, params):
    """A docked pair rolls (or its base follows) landed and armed for as long as it likes."""
    ready.cond.docked_top = True
    assert ready.request_arm(0).ok and ready.request_mode(NavState.ROLL).ok
    ready.update(3600 * S)
    assert ready.armed
    assert ready.request_mode(NavState.AUTO_LOITER).ok
    delay = int(params["COM_DISARM_PRFLT"] * S)
    ready.update(3600 * S + delay - 1)
    assert ready.armed
    ready.update(3600 * S + delay)
    assert not ready.armed


def test_auto_disarm_never_when_negative(ready, params):
    params.set("COM_DISARM_PRFLT", -1)
    assert ready.request_arm(0).ok
    ready.update(3600 * S)
    assert ready.armed


def test_auto_disarm_uses_current_param(ready, params):
    params.set("COM_DISARM_PRFLT", 3.0)
    assert ready.request_arm(0).ok
    ready.update(3 * S - 1)
    assert ready.armed
    ready.update(3 * S)
    assert not ready.armed


def test_rearm_restarts_preflight_timer(ready, params):
    delay = int(params["COM_DISARM_PRFLT"] * S)
    assert ready.request_arm(0).ok
    ready.update(delay)
    assert not ready.armed
    assert ready.request_arm(delay + 1).ok
    ready.update(delay + 2)
    assert ready.armed
    ready.update(2 * delay + 1)
    assert not ready.armed
