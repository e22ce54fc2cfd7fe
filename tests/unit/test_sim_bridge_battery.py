"""Simulated Li-ion pack: OCV curve, current from power, coulomb counting, empty pack."""


import pytest

from sim_bridge.battery import Battery, ChargeLimits, cell_ocv


def test_ocv_monotonic_and_bounded():
    socs = [i / 1000 for i in range(1001)]
    volts = [cell_ocv(s) for s in socs]
    assert all(b > a for a, b in zip(volts, volts[1:]))
    assert volts[0] == pytest.approx(3.0) and volts[-1] == pytest.approx(4.18)


def test_ocv_clamped_outside_range():
    assert cell_ocv(-0.5) == cell_ocv(0.0)
    assert cell_ocv(1.5) == cell_ocv(1.0)


def test_ocv_interpolates():
    assert cell_ocv(0.45) == pytest.approx((3.68 + 3.74) / 2)


def test_pack_voltage_is_cells_times_ocv_unloaded():
    b = Battery(3, 2200, 0.05, soc=0.5)
    assert b.open_circuit_voltage == pytest.approx(3 * 3.74)
    assert b.voltage == pytest.approx(3 * 3.74)


def test_soc_clamped_at_construction():
    assert Battery(3, 2200, 0.05, soc=1.7).soc == 1.0
    assert Battery(3, 2200, 0.05, soc=-0.2).soc == 0.0


@pytest.mark.parametrize("r", [0.05, 0.0])
def test_draw_delivers_power_and_reduces_soc(r):
    b = Battery(3, 2200, r, soc=0.8)
    voc = b.open_circuit_voltage
    soc0 = b.soc
    b.draw(100.0, 0.5)
    i = b.current
    assert i > 0
    # the terminal power equals what was asked: (Voc - I R) I = P
    assert (voc - i * r) * i == pytest.approx(100.0, rel=1e-9)
    assert b.voltage == pytest.approx(b.open_circuit_voltage - i * r)
    # SoC drops by I dt / capacity (2200 mAh = 7920 C)
    assert soc0 - b.soc == pytest.approx(i * 0.5 / (2200 * 3.6), rel=1e-12)


def test_more_power_more_current_and_sag():
    a, b = Battery(3, 2200, 0.05), Battery(3, 2200, 0.05)
    a.draw(50.0, 0.01)
    b.draw(200.0, 0.01)
    assert b.current > a.current
    assert b.voltage < a.voltage


def test_excess_power_sags_to_half_ocv():
    b = Battery(3, 2200, 0.05, soc=0.5)
    voc = b.open_circuit_voltage
    b.draw(voc * voc / (4 * 0.05) * 2, 0.001)  # twice the deliverable maximum
    assert b.current == pytest.approx(voc / (2 * 0.05))
    assert b.voltage == pytest.approx(voc / 2, rel=1e-3)


def test_no_power_no_current():
    b = Battery(3, 2200, 0.05)
    b.draw(100.0, 0.1)
    b.draw(0.0, 0.1)
    assert b.current == 0.0
    b.draw(-5.0, 0.1)
    assert b.current == 0.0


def test_full_discharge_then_empty_gives_zero_volts():
    b = Battery(3, 100, 0.05, soc=0.01)
    for _ in range(10_000):
        b.draw(20.0, 0.1)
        if b.empty:
            break
    assert b.empty and b.soc == 0.0
    assert b.voltage == 0.0
    b.draw(20.0, 0.1)
    assert b.current == 0.0 and b.soc == 0.0


def test_energy_of_baseline_pack():
    # about 2.2 Ah x 3 x 3.7 V = 87.9 kJ: draw a constant 20 W to empty
    b = Battery(3, 2200, 0.0, soc=1.0)
    energy, dt = 0.0, 1.0
    while not b.empty:
        b.draw(20.0, dt)
        energy += 20.0 * dt
    assert energy == pytest.approx(87_900, rel=0.05)


LIMITS = ChargeLimits(cc_a=2.2, cutoff_a=0.11, full_cell_v=4.18, efficiency=0.92)


def charge_to_full(b: Battery, available_w: float, dt: float = 1.0):
    steps = []
    while not (steps and steps[-1].full):
        steps.append(b.charge(available_w, dt, LIMITS))
        assert len(steps) < 100_000, "the charge never ended"
    return steps


def test_cc_then_cv_then_cut_off():
    b = Battery(3, 2200, 0.05, soc=0.2)
    steps = charge_to_full(b, 100.0)
    currents = [s.current for s in steps]
    assert currents[0] == pytest.approx(2.2)  # constant current, well within 100 W
    cv_from = next(i for i, c in enumerate(currents) if c < 2.2 - 1e-9)
    assert all(c == pytest.approx(2.2) for c in currents[:cv_from])
    assert all(b_ <= a + 1e-12 for a, b_ in zip(currents[cv_from:], currents[cv_from + 1:]))  # it tapers
    assert steps[-1].current == 0.0 and currents[-2] >= LIMITS.cutoff_a
    assert b.soc > 0.995 and b.current == 0.0
    hours = len(steps) / 3600
    assert 0.8 * 0.8 / 1.0 < hours < 2.0  # 80 % of 2.2 Ah at 1 C, and the taper


def test_a_charge_reads_as_a_negative_current():
    b = Battery(3, 2200, 0.05, soc=0.5)
    b.charge(50.0, 0.1, LIMITS)
    assert b.current == pytest.approx(-2.2)


def test_a_small_grant_limits_the_current_and_each_step_s_books_balance():
    b = Battery(3, 2200, 0.05, soc=0.3)
    step = b.charge(10.0, 2.0, LIMITS)
    assert step.current < 2.2 and step.input_w == pytest.approx(10.0)
    assert step.input_w * 2.0 == pytest.approx(step.stored_j + step.pack_heat_j + step.charger_loss_j)


def test_the_energy_gained_is_what_the_charger_took_less_the_losses_within_two_percent():
    b = Battery(3, 2200, 0.05, soc=0.1)
    before = b.soc
    steps = charge_to_full(b, 60.0, dt=0.5)
    taken = sum(s.input_w * 0.5 for s in steps)
    losses = sum(s.pack_heat_j + s.charger_loss_j for s in steps)
    # the chemical energy of the charge gained, integrated along the OCV curve
    n = 10_000
    gained = sum(3 * cell_ocv(before + (b.soc - before) * (k + 0.5) / n) for k in range(n)) * (b.soc - before) / n * b.capacity_c
    assert gained == pytest.approx(taken - losses, rel=0.02)


def test_nothing_granted_nothing_charged_and_a_full_pack_takes_nothing():
    b = Battery(3, 2200, 0.05, soc=0.5)
    assert b.charge(0.0, 1.0, LIMITS).current == 0.0 and b.soc == 0.5
    full = Battery(3, 2200, 0.05, soc=1.0)
    step = full.charge(100.0, 1.0, LIMITS)
    assert step.full and step.input_w == 0.0
