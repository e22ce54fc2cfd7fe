"""Battery estimator: load-compensated initial state of charge and warning levels."""

import pytest

from fsw.cobot.power import VOLTAGE_WEIGHT, BatteryEstimator
from fsw.core.mavlink import mav
from hil.contract import BatteryReading


@pytest.fixture
def est(params):
    return BatteryEstimator(params)


def test_unknown_before_first_reading(est):
    assert est.state.remaining == -1.0
    assert est.state.warning == mav.MAV_BATTERY_CHARGE_STATE_UNDEFINED


@pytest.mark.parametrize("cell,soc", [(4.05, 1.0), (3.5, 0.0), (3.775, 0.5), (4.3, 1.0), (3.0, 0.0)])
def test_voltage_soc_unloaded(est, cell, soc):
    assert est.voltage_soc(3 * cell, 0.0) == pytest.approx(soc)


def test_voltage_soc_compensates_load(est, params):
    r = params["BAT1_R_INTERNAL"]
    loaded_v = 3 * 3.775 - 10.0 * r  # sagged terminal voltage at 10 A
    assert est.voltage_soc(loaded_v, 10.0) == pytest.approx(0.5)
    assert est.voltage_soc(loaded_v, 0.0) < 0.5


def test_first_reading_sets_remaining_from_voltage(est):
    b = est.update(1_000_000, BatteryReading(3 * 3.775, 0.0, 20.0))
    assert b.remaining == pytest.approx(0.5)
    assert b.voltage == pytest.approx(3 * 3.775) and b.current == 0.0
    assert b.warning == mav.MAV_BATTERY_CHARGE_STATE_OK
    assert est.state is b


def test_voltage_sag_moves_remaining_by_at_most_the_fusion_weight(est):
    est.update(0, BatteryReading(12.15, 0.0, 0.0))
    b = est.update(100_000, BatteryReading(10.6, 0.0, 0.0))  # a sag with no current reported
    assert 1.0 - VOLTAGE_WEIGHT <= b.remaining < 1.0


def test_sustained_empty_voltage_pulls_remaining_down(est):
    """PX4 fuses the voltage estimate in, so a pack reading empty (or a wrong sensor) shows."""
    est.update(0, BatteryReading(12.15, 0.0, 0.0))
    for i in range(1, 200):  # 20 s of readings at 10 Hz at the empty voltage
        b = est.update(i * 100_000, BatteryReading(3 * 3.5, 0.0, 0.0))
    assert b.remaining < 0.01
    assert b.warning == mav.MAV_BATTERY_CHARGE_STATE_EMERGENCY


def test_remaining_never_negative(est):
    est.update(0, BatteryReading(3 * 3.6, 0.0, 0.0))
    for i in range(1, 50):
        b = est.update(i * 3_600_000_000, BatteryReading(3 * 3.6, 50.0, 0.0))
        assert b.remaining >= 0.0
    assert not b.charging


def test_a_charge_is_counted_back_and_reported_charging_the_level_warning_apart(est):
    """Unlike PX4's analog monitor (a negative current is a bad reading there), a bay's charge
    counts: consumed falls, remaining rises (never past full), and the pack reports charging
    while the failsafe's level warning stays the level's."""
    est.update(0, BatteryReading(3 * 3.7, 2.0, 21.0))
    low = est.update(3_600_000_000, BatteryReading(3 * 3.7, 2.0, 21.0))  # 2000 mAh out in an hour
    b = est.update(3_600_000_000 + 1_800_000_000, BatteryReading(3 * 3.9, -2.2, 23.5))  # 1100 mAh back in half an hour
    assert b.consumed_mah == pytest.approx(low.consumed_mah - 1100.0)
    assert b.remaining > low.remaining and b.charging and b.temperature == 23.5
    assert b.warning == est.warning(b.remaining)
    for i in range(2, 40):
        b = est.update(i * 3_600_000_000, BatteryReading(3 * 4.18, -2.2, 25.0))
        assert b.remaining <= 1.0
    assert b.remaining == 1.0
    assert not est.update(40 * 3_600_000_000, BatteryReading(3 * 4.18, -0.01, 25.0)).charging  # a trickle is not a charge


def test_consumed_grows_with_current(est):
    est.update(0, BatteryReading(12.0, 10.0, 0.0))
    a = est.update(1_000_000, BatteryReading(12.0, 10.0, 0.0)).consumed_mah
    b = est.update(2_000_000, BatteryReading(12.0, 10.0, 0.0)).consumed_mah
    assert 0 < a < b
    assert b == pytest.approx(2 * a)


def test_no_capacity_uses_voltage(params):
    params.set("BAT1_CAPACITY", -1.0)
    est = BatteryEstimator(params)
    est.update(0, BatteryReading(3 * 4.05, 0.0, 0.0))
    assert est.update(1000, BatteryReading(3 * 3.775, 0.0, 0.0)).remaining == pytest.approx(0.5)


@pytest.mark.parametrize("remaining,state", [
    (0.9, mav.MAV_BATTERY_CHARGE_STATE_OK), (0.15, mav.MAV_BATTERY_CHARGE_STATE_OK),
    (0.149, mav.MAV_BATTERY_CHARGE_STATE_LOW), (0.069, mav.MAV_BATTERY_CHARGE_STATE_CRITICAL),
    (0.049, mav.MAV_BATTERY_CHARGE_STATE_EMERGENCY), (0.0, mav.MAV_BATTERY_CHARGE_STATE_EMERGENCY),
])
def test_warning_levels(est, remaining, state):
    assert est.warning(remaining) == state


def test_warning_follows_params(est, params):
    params.set("BAT_LOW_THR", 0.3)
    assert est.warning(0.25) == mav.MAV_BATTERY_CHARGE_STATE_LOW
