"""Failure injection: SYS_FAILURE_EN gating, each unit x type's effect, OK, instances, refusals,
determinism, and that the input step is never changed."""

import math
from dataclasses import replace

import pytest

from fsw.cobot import failure_injection as fi
from fsw.cobot.failure_injection import FailureInjector
from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_UNSUPPORTED, mav
from hil.contract import BatteryReading, ImuSample, NavFix, SensorStep, TruthState

NAN = float("nan")


def make_step(k: int) -> SensorStep:
    """Step k: every sensor value depends on k, so a repeated or altered value shows."""
    imu = ImuSample((0.1 * k, 0.2, -1.35), (0.01 * k, 0.02, 0.03), (0.2, 0.01 * k, 0.4),
                    1467.0 + 0.1 * k, 0.5 * k, -179.0)
    truth = TruthState((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), -14.5, -40.0, 0.5 * k, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    fix = NavFix(-14.5 + 1e-6 * k, -40.0, 0.5 * k, (1.0, 0.5, 0.1 * k), 0.3, 0.5)
    return SensorStep(4000 * k, imu, truth, fix, BatteryReading(12.4 - 0.01 * k, 1.0, -179.0))


READ = {
    fi.GYRO: lambda s: s.imu.gyro,
    fi.ACCEL: lambda s: s.imu.accel,
    fi.MAG: lambda s: s.imu.mag,
    fi.BARO: lambda s: None if s.imu.abs_pressure_hpa is None else (s.imu.abs_pressure_hpa, s.imu.pressure_alt),
    fi.GPS: lambda s: s.fix,
    fi.BATTERY: lambda s: s.battery,
}


def snapshot(step: SensorStep) -> SensorStep:
    """A deep copy of a step (its readings hold only numbers and tuples)."""
    return replace(step, imu=replace(step.imu), truth=replace(step.truth),
                   fix=step.fix and replace(step.fix), battery=step.battery and replace(step.battery))


@pytest.fixture
def enabled(params):
    params.set("SYS_FAILURE_EN", 1)
    return params


@pytest.fixture
def inj(enabled):
    return FailureInjector(enabled, seed=1)


def run(inj, first, last):
    """(input, output) of steps first..last-1."""
    return [(s, inj.apply_sensors(s)) for s in map(make_step, range(first, last))]


# --- effects, one check per supported sensor unit x type ---------------------------------------

def check_off(inj, unit):
    assert all(READ[unit](out) is None for _, out in run(inj, 1, 10))


def check_stuck(inj, unit, before):
    held = READ[unit](before)
    assert all(READ[unit](out) == held for _, out in run(inj, 2, 10))


def check_garbage(inj, unit):
    pairs = run(inj, 1, 10)
    values = [READ[unit](out) for _, out in pairs]
    assert all(v is not None and v != READ[unit](s) for (s, _), v in zip(pairs, values))
    assert len({repr(v) for v in values}) == len(values)


def check_slow(inj, unit):
    delivered = [READ[unit](out) for _, out in run(inj, 1, 21)]
    kept = [v for v in delivered if v is not None]
    assert len(kept) == 20 // fi.SLOW_DIVIDER
    assert kept == [READ[unit](make_step(k)) for k in range(1, 21, fi.SLOW_DIVIDER)]


def check_intermittent(inj, unit):
    pairs = run(inj, 1, 201)
    kept = [(s, out) for s, out in pairs if READ[unit](out) is not None]
    assert 60 < len(kept) < 140
    assert all(READ[unit](out) == READ[unit](s) for s, out in kept)


def check_gps_wrong(inj, unit):
    for s, out in run(inj, 1, 10):
        north, east, up = GeoOrigin(s.fix.lat_deg, s.fix.lon_deg, s.fix.alt_m).to_local(
            out.fix.lat_deg, out.fix.lon_deg, out.fix.alt_m)
        assert north == pytest.approx(0.0, abs=1e-6) and east == pytest.approx(fi.WRONG_GPS_EAST_M)
        assert up == 0.0 and out.fix.vel_ned == s.fix.vel_ned


def check_battery_wrong(inj, unit):
    empty = inj.p["BAT1_V_EMPTY"] * inj.p["BAT1_N_CELLS"]
    for s, out in run(inj, 1, 10):
        assert out.battery.voltage_v == pytest.approx(empty)
        assert out.battery.current_a == s.battery.current_a


EFFECTS = {fi.OFF: check_off, fi.GARBAGE: check_garbage, fi.SLOW: check_slow, fi.INTERMITTENT: check_intermittent}
SENSOR_CASES = [(u, t) for u in (fi.GYRO, fi.ACCEL, fi.MAG, fi.BARO, fi.GPS)
                for t in (fi.OFF, fi.STUCK, fi.GARBAGE, fi.SLOW, fi.INTERMITTENT)]
SENSOR_CASES += [(fi.GPS, fi.WRONG), (fi.BATTERY, fi.OFF), (fi.BATTERY, fi.WRONG)]


def test_table_covers_every_supported_combination():
    cases = set(SENSOR_CASES) | {(fi.MOTOR, fi.OFF), (fi.MOTOR, fi.STUCK), (fi.MAVLINK_SIGNAL, fi.OFF),
                                 (fi.DOCK_LATCH, fi.OFF), (fi.DOCK_LATCH, fi.STUCK), (fi.SAMPLER_TUBE, fi.STUCK),
                                 (fi.SAMPLER_SEAL, fi.OFF)}
    assert cases == {(u, t) for u, types in fi.SUPPORTED.items() for t in types}


@pytest.mark.parametrize("unit,kind", SENSOR_CASES,
                         ids=[f"{fi._name('FAILURE_UNIT', u)}-{fi._name('FAILURE_TYPE', t)}" for u, t in SENSOR_CASES])
def test_sensor_failure_effect(inj, unit, kind):
    before = make_step(1)
    inj.apply_sensors(before)  # one healthy sample, what STUCK holds
    assert inj.command(unit, kind, 0).result == RESULT_ACCEPTED
    if kind == fi.STUCK:
        check_stuck(inj, unit, before)
    elif kind == fi.WRONG:
        (check_gps_wrong if unit == fi.GPS else check_battery_wrong)(inj, unit)
    else:
        EFFECTS[kind](inj, unit)


@pytest.mark.parametrize("unit,kind", SENSOR_CASES)
def test_sensor_failure_leaves_the_other_sensors_and_truth_alone(inj, unit, kind):
    inj.apply_sensors(make_step(1))
    inj.command(unit, kind, 0)
    for s, out in run(inj, 2, 30):
        assert out.truth == s.truth and out.time_usec == s.time_usec
        assert out.imu.temperature_c == s.imu.temperature_c
        for other, read in READ.items():
            if other != unit:
                assert read(out) == read(s)


def test_stuck_before_any_sample_holds_the_first_one(inj):
    inj.command(fi.GYRO, fi.STUCK, 0)
    outs = [inj.apply_sensors(make_step(k)).imu.gyro for k in range(1, 5)]
    assert outs == [make_step(1).imu.gyro] * 4


def test_stuck_gps_repeats_only_when_a_fix_arrives(inj):
    first = make_step(1)
    inj.apply_sensors(first)
    inj.command(fi.GPS, fi.STUCK, 0)
    without_fix = inj.apply_sensors(replace_fix(make_step(2), None))
    assert without_fix.fix is None
    assert inj.apply_sensors(make_step(3)).fix == first.fix


def replace_fix(step, fix):
    return SensorStep(step.time_usec, step.imu, step.truth, fix, step.battery)


def test_a_new_type_replaces_the_old_one(inj):
    inj.command(fi.GYRO, fi.OFF, 0)
    inj.command(fi.GYRO, fi.STUCK, 0)
    assert inj.active() == ["gyro stuck"]


# --- OK ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("unit,kind", SENSOR_CASES)
def test_ok_clears_the_unit(inj, unit, kind):
    inj.command(unit, kind, 0)
    answer = inj.command(unit, fi.OK, 0)
    assert answer.result == RESULT_ACCEPTED and answer.reason.startswith("Cleared:")
    assert inj.active() == []
    for s, out in run(inj, 1, 10):
        assert out == s


def test_ok_of_a_healthy_unit_is_accepted(inj):
    assert inj.command(fi.BARO, fi.OK, 0).result == RESULT_ACCEPTED


# --- motors -----------------------------------------------------------------------------------

def test_motor_count_comes_from_the_rotor_geometry(inj):
    assert inj.motors == 4


def test_motor_off_one_instance(inj):
    assert inj.command(fi.MOTOR, fi.OFF, 2).reason == "Injected: motor off, instance 2"
    assert inj.apply_outputs([0.5, 0.6, 0.7, 0.8]) == [0.5, 0.0, 0.7, 0.8]
    assert inj.active() == ["motor 2 off"]


def test_motor_off_all_instances(inj):
    inj.command(fi.MOTOR, fi.OFF, 0)
    assert inj.apply_outputs([0.5, 0.6, 0.7, 0.8]) == [0.0] * 4
    assert inj.active() == [f"motor {i} off" for i in range(1, 5)]


def test_motor_stuck_holds_its_last_output(inj):
    inj.apply_outputs([0.5, 0.6, 0.7, 0.8])
    inj.command(fi.MOTOR, fi.STUCK, 3)
    assert inj.apply_outputs([0.1, 0.2, 0.3, 0.4]) == [0.1, 0.2, 0.7, 0.4]
    assert inj.apply_outputs([0.0, 0.0, 0.0, 0.0]) == [0.0, 0.0, 0.7, 0.0]


def test_motor_ok_clears_only_its_instance(inj):
    inj.command(fi.MOTOR, fi.OFF, 0)
    inj.command(fi.MOTOR, fi.OK, 2)
    assert inj.apply_outputs([0.5, 0.6, 0.7, 0.8]) == [0.0, 0.6, 0.0, 0.0]
    inj.command(fi.MOTOR, fi.OK, 0)
    assert inj.apply_outputs([0.5, 0.6, 0.7, 0.8]) == [0.5, 0.6, 0.7, 0.8]
    assert inj.active() == []


@pytest.mark.parametrize("unit,instance", [(fi.MOTOR, 5), (fi.MOTOR, -1), (fi.GYRO, 2), (fi.GPS, 3)])
def test_instance_that_does_not_exist_is_unsupported(inj, unit, instance):
    answer = inj.command(unit, fi.OFF, instance)
    assert answer.result == RESULT_UNSUPPORTED and f"instance {instance}" in answer.reason
    assert inj.active() == []


def test_sensor_instance_one_is_the_sensor(inj):
    inj.command(fi.ACCEL, fi.OFF, 1)
    assert inj.apply_sensors(make_step(1)).imu.accel is None


def test_outputs_are_not_mutated(inj):
    controls = [0.5, 0.6, 0.7, 0.8]
    inj.command(fi.MOTOR, fi.OFF, 0)
    inj.apply_outputs(controls)
    assert controls == [0.5, 0.6, 0.7, 0.8]


# --- MAVLink signal ---------------------------------------------------------------------------

def test_mavlink_signal_off_and_ok(inj):
    assert not inj.mavlink_signal_off
    inj.command(fi.MAVLINK_SIGNAL, fi.OFF, 0)
    assert inj.mavlink_signal_off and inj.active() == ["mavlink_signal off"]
    inj.command(fi.MAVLINK_SIGNAL, fi.OK, 0)
    assert not inj.mavlink_signal_off


# --- refusals ---------------------------------------------------------------------------------

def test_a_failed_latch_keeps_the_magnets_powered_and_a_stuck_one_holding(inj):
    assert inj.apply_magnets(True) and not inj.apply_magnets(False)  # healthy: as commanded
    answer = inj.command(fi.DOCK_LATCH, fi.OFF, 0)
    assert answer.ok and answer.reason == "Injected: dock_latch off, all instances"
    assert inj.apply_magnets(False)  # they never hold
    inj.command(fi.DOCK_LATCH, fi.STUCK, 0)
    assert not inj.apply_magnets(True)  # they never let go
    inj.command(fi.DOCK_LATCH, fi.OK, 0)
    assert inj.apply_magnets(True) and not inj.apply_magnets(False)


def test_disabled_by_default_is_denied(params):
    inj = FailureInjector(params, seed=1)
    assert params["SYS_FAILURE_EN"] == 0
    answer = inj.command(fi.GYRO, fi.OFF, 0)
    assert answer.result == RESULT_DENIED and answer.reason == "Failure injection disabled"
    assert inj.active() == []
    step = make_step(1)
    assert inj.apply_sensors(step) == step


def test_disabled_denies_even_unsupported_and_nan(params):
    inj = FailureInjector(params, seed=1)
    assert inj.command(42, fi.OFF, 0).result == RESULT_DENIED
    assert inj.command(NAN, NAN, NAN).result == RESULT_DENIED


UNSUPPORTED = [
    (fi.GYRO, fi.WRONG), (fi.BARO, mav.FAILURE_TYPE_DELAYED), (fi.GPS, mav.FAILURE_TYPE_DELAYED),
    (mav.FAILURE_UNIT_SENSOR_OPTICAL_FLOW, fi.OFF), (mav.FAILURE_UNIT_SENSOR_VIO, fi.OFF),
    (mav.FAILURE_UNIT_SENSOR_AIRSPEED, fi.OFF), (mav.FAILURE_UNIT_SYSTEM_SERVO, fi.OFF),
    (mav.FAILURE_UNIT_SYSTEM_RC_SIGNAL, fi.OFF), (fi.BATTERY, fi.STUCK), (fi.MOTOR, fi.WRONG),
    (fi.MOTOR, fi.GARBAGE), (fi.MAVLINK_SIGNAL, fi.STUCK), (42, fi.OFF), (fi.GYRO, 99),
    (fi.GYRO, mav.FAILURE_TYPE_ENUM_END),
]


@pytest.mark.parametrize("unit,kind", UNSUPPORTED)
def test_unsupported_combination(inj, unit, kind):
    answer = inj.command(unit, kind, 0)
    assert answer.result == RESULT_UNSUPPORTED and answer.reason
    assert inj.active() == []


@pytest.mark.parametrize("bad", [(NAN, fi.OFF, 0), (fi.GYRO, NAN, 0), (fi.GYRO, fi.OFF, NAN),
                                 (math.inf, fi.OFF, 0), (fi.MOTOR, fi.OFF, -math.inf)])
def test_non_finite_params_are_denied(inj, bad):
    answer = inj.command(*bad)
    assert answer.result == RESULT_DENIED and answer.reason
    assert inj.active() == []


def test_params_are_rounded_as_mavlink_floats(inj):
    assert inj.command(float(fi.MOTOR) + 0.2, float(fi.OFF) - 0.2, 1.9).result == RESULT_ACCEPTED
    assert inj.active() == ["motor 2 off"]


# --- determinism and purity -------------------------------------------------------------------

def trace(params, seed):
    inj = FailureInjector(params, seed)
    inj.command(fi.GYRO, fi.GARBAGE, 0)
    inj.command(fi.GPS, fi.INTERMITTENT, 0)
    return [inj.apply_sensors(make_step(k)) for k in range(50)]


def test_same_seed_same_run(enabled):
    assert trace(enabled, 7) == trace(enabled, 7)


def test_other_seed_other_run(enabled):
    assert trace(enabled, 7) != trace(enabled, 8)


def test_input_step_is_never_mutated(inj):
    for unit, kind in SENSOR_CASES:
        inj.command(unit, kind, 0)
        for k in range(1, 12):
            step = make_step(k)
            before = snapshot(step)
            out = inj.apply_sensors(step)
            assert step == before and out is not step and out.truth is step.truth
