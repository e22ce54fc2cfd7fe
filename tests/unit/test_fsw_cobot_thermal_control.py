"""Thermal control: the heater's PI thermostat (off above its set-point, saturated far below, its
integral held within the duty's range, no heat on a broken sensor), the too-cold condition's
hysteresis, the module on the bus, the too-cold failsafe for every SS_COLD_ACT and the arming
check that refuses a cold Cobot when the action is above a warning."""

import math

import pytest

from fsw.cobot.commander import ArmingState, Commander, Conditions
from fsw.cobot.failsafe import COLD_OPTIONS, GEOFENCE_OPTIONS, Action, Failsafe, Flags
from fsw.cobot.thermal_control import ColdCondition, ThermalControl, Thermostat
from fsw.cobot.topics import Battery, CobotBus, NavState, ThermalState
from fsw.core.mavlink import RESULT_TEMPORARILY_REJECTED, mav
from hil.contract import ImuSample, SensorStep, TruthState

S = 1_000_000
T0 = 10 * S  # after the spool-up window of an arming at 0
NAN = math.nan


# --- the thermostat -------------------------------------------------------------------------------
@pytest.fixture
def thermostat(params):
    return Thermostat(params)


@pytest.mark.parametrize("above", [0.1, 1.0, 30.0])
def test_no_heat_above_the_set_point(params, thermostat, above):
    for _ in range(100):
        assert thermostat.update(params["SS_HTR_TEMP"] + above, 0.1) == 0.0
    assert thermostat.integral == 0.0


def test_the_proportional_term_is_the_gain_per_kelvin_below(params, thermostat):
    assert params["SS_HTR_P"] == 0.5 and params["SS_HTR_TEMP"] == 5.0
    assert thermostat.update(4.0, 0.0) == pytest.approx(0.5)  # 1 K below, no time for the integral
    assert thermostat.update(4.5, 0.0) == pytest.approx(0.25)
    assert thermostat.update(5.0, 0.0) == 0.0


def test_the_integral_adds_its_gain_per_kelvin_second(params, thermostat):
    duty = thermostat.update(4.0, 10.0)  # 1 K below for 10 s
    assert thermostat.integral == pytest.approx(params["SS_HTR_I"] * 10.0)
    assert duty == pytest.approx(0.5 + 0.05)
    assert thermostat.update(5.0, 1.0) == pytest.approx(0.05)  # at the set-point: what the integral learnt


@pytest.mark.parametrize("temperature", [-20.0, -100.0, -179.0])
def test_far_below_it_saturates_at_full_duty(thermostat, temperature):
    for _ in range(50):
        assert thermostat.update(temperature, 0.1) == 1.0


def test_the_integral_does_not_wind_up_while_the_duty_is_saturated(params, thermostat):
    for _ in range(3600):  # an hour saturated, 180 K below: conditional integration, none of it
        thermostat.update(-175.0, 1.0)
        assert thermostat.duty == 1.0
    assert thermostat.integral == 0.0
    for _ in range(600):  # 1 K below, unsaturated (0.5): it integrates, within the duty's range
        thermostat.update(params["SS_HTR_TEMP"] - 1.0, 1.0)
        assert 0.0 <= thermostat.integral <= 1.0
    assert thermostat.integral == pytest.approx(0.5)  # until P + I saturates, then it holds
    # 2 K above: the proportional term (-1) cancels a full integral at once; no wound-up heat to burn off
    assert thermostat.update(params["SS_HTR_TEMP"] + 2.0, 0.1) == 0.0
    for _ in range(3600):  # an hour far above, saturated off: the integral holds (neither winds down)
        thermostat.update(60.0, 1.0)
        assert thermostat.duty == 0.0
    assert thermostat.integral == pytest.approx(0.5)
    # back 1 K below: P 0.5 and the held integral: full heat at once
    assert thermostat.update(params["SS_HTR_TEMP"] - 1.0, 0.1) == 1.0


@pytest.mark.parametrize("reading", [NAN, math.inf, -math.inf])
def test_no_reading_gives_no_heat_and_leaves_the_integral(thermostat, reading):
    thermostat.update(-2.0, 20.0)
    integral = thermostat.integral
    assert thermostat.duty > 0.0
    assert thermostat.update(reading, 0.1) == 0.0 and thermostat.duty == 0.0
    assert thermostat.integral == integral
    assert thermostat.update(-2.0, 0.0) == pytest.approx(min(0.5 * 7.0 + integral, 1.0))  # a reading again: as before


def test_the_thermostat_holds_a_cavity_at_its_set_point_without_offset(params, thermostat):
    """A lumped cavity losing heat to Titan's -179 C surface: the PI settles it on SS_HTR_TEMP."""
    capacity, conductance, heater_w, ambient = 800.0, 0.05, params["SS_HTR_MAX"], -179.0
    t, dt = 0.0, 1.0
    for _ in range(20_000):
        duty = thermostat.update(t, dt)
        assert 0.0 <= duty <= 1.0
        t += (duty * heater_w - conductance * (t - ambient)) * dt / capacity
    assert t == pytest.approx(params["SS_HTR_TEMP"], abs=0.05)
    assert thermostat.duty == pytest.approx(conductance * (t - ambient) / heater_w, abs=0.01)


# --- the too-cold condition -----------------------------------------------------------------------
@pytest.fixture
def cold(params):
    return ColdCondition(params)


def test_cold_below_the_threshold_and_held_until_the_hysteresis_above_it(params, cold):
    limit, hyst = params["SS_COLD_TEMP"], params["SS_COLD_HYST"]
    assert (limit, hyst) == (-10.0, 2.0)
    assert cold.update(0.0, 0.0) is False
    assert cold.update(limit, 0.0) is False  # at it: not below
    assert cold.update(limit - 0.01, 0.0) is True
    assert cold.update(limit + 1.0, 0.0) is True  # above the threshold, inside the hysteresis
    assert cold.update(limit + hyst - 0.01, 0.0) is True
    assert cold.update(limit + hyst, 0.0) is False  # SS_COLD_HYST above: clear
    assert cold.update(limit + 1.0, 0.0) is False  # and not set again until below the threshold
    assert cold.update(limit - 0.5, 0.0) is True


def test_the_colder_of_the_cavity_and_the_battery_counts(cold):
    assert cold.update(20.0, -10.5) is True
    assert cold.update(-10.5, 20.0) is True
    assert cold.update(-7.0, 20.0) is False


def test_an_unknown_temperature_is_ignored(cold):
    assert cold.update(NAN, -11.0) is True  # the known one counts
    assert cold.update(NAN, NAN) is True  # nothing known: held
    assert cold.update(-9.0, NAN) is True  # inside the hysteresis
    assert cold.update(0.0, NAN) is False
    assert cold.update(NAN, NAN) is False
    assert cold.update(math.inf, -math.inf) is False  # not finite: no reading either


def test_a_thermostat_cycle_cannot_toggle_it(params, cold):
    """A temperature swinging by less than the hysteresis about the threshold sets it once."""
    states = [cold.update(-10.0 + 0.9 * math.sin(k / 5.0), 0.0) for k in range(200)]
    assert states[0] is False and all(states[states.index(True):])


def test_the_thresholds_are_read_live(params, cold):
    params.set("SS_COLD_TEMP", -30.0)
    assert cold.update(-20.0, 0.0) is False
    params.set("SS_COLD_TEMP", -15.0)
    assert cold.update(-20.0, 0.0) is True


# --- the module on the bus ------------------------------------------------------------------------
LEVEL = TruthState((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), -14.5, -40.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def sensed(time_usec, electronics_c):
    return SensorStep(time_usec, ImuSample((0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4), 1467.0, 0.0,
                                           electronics_c), LEVEL, None, None)


def test_the_module_publishes_what_it_read_and_commanded(params):
    bus = CobotBus()
    module = ThermalControl(bus, params)
    module.update(0, 0.1)
    assert bus.thermal.latest is None  # no sensors yet
    bus.sensors.publish(sensed(100_000, -12.0))
    module.update(100_000, 0.1)
    t = bus.thermal.latest
    assert t.electronics_c == -12.0 and math.isnan(t.battery_c)  # no battery reading yet
    assert t.duty == 1.0 and t.cold is True
    bus.battery.publish(Battery(12.0, 1.0, 0.0, 0.9, mav.MAV_BATTERY_CHARGE_STATE_OK, temperature=3.0))
    bus.sensors.publish(sensed(200_000, 6.0))
    module.update(200_000, 0.1)
    t = bus.thermal.latest
    assert (t.electronics_c, t.battery_c) == (6.0, 3.0) and t.cold is False
    assert t.duty == pytest.approx(max(0.5 * -1.0 + module.thermostat.integral, 0.0))
    bus.battery.publish(Battery(12.0, 1.0, 0.0, 0.9, mav.MAV_BATTERY_CHARGE_STATE_OK, temperature=-11.0))
    module.update(300_000, 0.1)
    assert bus.thermal.latest.cold is True  # a cold battery in a warm cavity
    assert bus.thermal.latest == ThermalState(6.0, -11.0, bus.thermal.latest.duty, True)


# --- the failsafe ---------------------------------------------------------------------------------
def runs_all(mode):
    return True


@pytest.fixture
def events():
    return []


@pytest.fixture
def fs(params, events):
    f = Failsafe(params, lambda severity, text: events.append((severity, text)))
    f.update(0, Flags(manual_control_lost=False, offboard_signal_lost=False), True, NavState.AUTO_MISSION, runs_all)
    return f


def flags(too_cold):
    return Flags(manual_control_lost=False, offboard_signal_lost=False, too_cold=too_cold)


def test_the_cold_options_are_com_wind_max_acts():
    assert COLD_OPTIONS is GEOFENCE_OPTIONS
    assert {v: o.action for v, o in COLD_OPTIONS.items()} == {
        0: Action.NONE, 1: Action.WARN, 2: Action.HOLD, 3: Action.RTL, 4: Action.TERMINATE, 5: Action.LAND}


def test_too_cold_with_no_action_does_nothing(params, fs, events):
    params.set("SS_COLD_ACT", 0)
    d = fs.update(T0, flags(True), True, NavState.AUTO_MISSION, runs_all)
    assert d.action is Action.NONE and d.nav_state is NavState.AUTO_MISSION and events == []


def test_too_cold_warns_by_default(params, fs, events):
    assert params["SS_COLD_ACT"] == 1
    d = fs.update(T0, flags(True), True, NavState.AUTO_MISSION, runs_all)
    assert d.action is Action.WARN and d.nav_state is NavState.AUTO_MISSION and not d.takes_control
    assert events == [(4, "Failsafe warning: too cold")]
    fs.update(T0 + S, flags(True), True, NavState.AUTO_MISSION, runs_all)
    assert len(events) == 1  # on its rising edge only
    assert fs.update(T0 + 2 * S, flags(False), True, NavState.AUTO_MISSION, runs_all).action is Action.NONE


@pytest.mark.parametrize("act, action, state", [
    (2, Action.HOLD, NavState.AUTO_LOITER), (3, Action.RTL, NavState.AUTO_RTL), (5, Action.LAND, NavState.AUTO_LAND),
])
def test_too_cold_takes_control(params, fs, events, act, action, state):
    params.set("SS_COLD_ACT", act)
    d = fs.update(T0, flags(True), True, NavState.AUTO_MISSION, runs_all)
    assert d.action is action and d.nav_state is state and d.causes == ["too cold"]
    assert events[-1] == (2, f"Failsafe activated: {state.name} (too cold)")
    # latched: warm again, it holds until the user changes mode
    assert fs.update(T0 + S, flags(False), True, NavState.AUTO_MISSION, runs_all).nav_state is state
    fs.user_mode_changed()
    assert fs.update(T0 + 2 * S, flags(False), True, NavState.AUTO_MISSION, runs_all).action is Action.NONE


def test_too_cold_terminates_with_act_4(params, fs):
    params.set("SS_COLD_ACT", 4)
    assert fs.update(T0, flags(True), True, NavState.AUTO_MISSION, runs_all).action is Action.TERMINATE
    assert not fs.takeover_allowed()


@pytest.mark.parametrize("act", [1, 2, 5])
def test_too_cold_on_the_ground_disarmed_is_no_failsafe(params, act):
    params.set("SS_COLD_ACT", act)
    f = Failsafe(params, lambda s, t: None)
    assert f.update(T0, flags(True), False, NavState.AUTO_LOITER, runs_all).action is Action.NONE


# --- the arming check -----------------------------------------------------------------------------
def ready(params, too_cold):
    cmd = Commander(params)
    cmd.cond = Conditions(rates=True, attitude=True, altitude=True, position=True, home=True, manual=True,
                          offboard=True, mission=True, imu=True, nav_fix=True, landed=True,
                          battery=Battery(12.4, 1.0, 0.0, 1.0, mav.MAV_BATTERY_CHARGE_STATE_OK))
    cmd.flags.too_cold = too_cold
    cmd.update(0)
    assert cmd.arming.state is ArmingState.STANDBY
    return cmd


@pytest.mark.parametrize("act, refused", [(0, False), (1, False), (2, True), (3, True), (4, True), (5, True)])
def test_arming_is_refused_too_cold_only_above_a_warning(params, act, refused):
    params.set("SS_COLD_ACT", act)
    cmd = ready(params, too_cold=True)
    assert cmd.arming_check() == ("too cold (below -10 C)" if refused else "")
    assert cmd.status.latest.prearm_ok is not refused
    answer = cmd.request_arm(S)
    if refused:
        assert answer.result == RESULT_TEMPORARILY_REJECTED and answer.reason == "Arming denied: too cold (below -10 C)"
        assert not cmd.armed
    else:
        assert answer.ok and cmd.armed


@pytest.mark.parametrize("act", [0, 1, 2, 5])
def test_a_warm_cobot_arms_whatever_the_action(params, act):
    params.set("SS_COLD_ACT", act)
    cmd = ready(params, too_cold=False)
    assert cmd.arming_check() == "" and cmd.request_arm(S).ok


def test_the_refusal_names_the_threshold_set(params):
    params.set("SS_COLD_ACT", 2)
    params.set("SS_COLD_TEMP", -25.5)
    assert ready(params, too_cold=True).arming_check() == "too cold (below -25.5 C)"
