"""The lumped thermal model of a Cobot against the report's Fourier formula, its time constants,
the bay's heat path, its energy books and its steps."""

import math
import random

import pytest

from fsw.core.params import ParamStore
from sim_bridge.airframe import heater_power
from sim_bridge.params import ALL
from sim_bridge.thermal import PARAMS, CobotThermal, ThermalSpec, shell_conductance


@pytest.fixture
def p():
    """The simulator's parameters with the thermal ones, whether or not ALL declares them yet."""
    declared = {s.name for s in ALL}
    return ParamStore(ALL + [s for s in PARAMS if s.name not in declared])


def _cobot(p, t_initial=None):
    return CobotThermal(ThermalSpec.from_params(p), t_initial)


def _balanced(books):
    scale = books.electronics + books.battery + books.heater + abs(books.bay_in) + abs(books.stored) + books.shell
    return abs(books.residual) <= 1e-12 * scale + 1e-12


def test_params_prefixed_and_not_duplicated():
    declared = {s.name: s for s in ALL}
    for spec in PARAMS:
        assert spec.name.startswith("SIM_TH_")
        assert declared.get(spec.name, spec) == spec  # once ALL has them, the same declaration


def test_shell_conductance_is_the_fourier_formula(p):
    k, r1, r2 = 0.004, 0.1, 0.11  # the report: aerogel, r1 about 0.1 m, about 0.01 m thick
    g = ThermalSpec.from_params(p).g_shell
    assert g == pytest.approx(4 * math.pi * k * r1 * r2 / (r2 - r1), rel=1e-12)
    # the heat it loses at 273 K inside and 94 K outside is what airframe.heater_power supplies
    assert g * (273.15 - 94.0) == pytest.approx(heater_power(p) * 0.95, rel=1e-12)
    assert shell_conductance(k, r1, 0.02) < g


@pytest.mark.parametrize("thick,k", [(0.005, 0.004), (0.01, 0.004), (0.03, 0.004), (0.01, 0.0035)])
def test_steady_state_with_the_heater_power_is_the_interior_temperature(p, thick, k):
    p.set("SIM_INS_THICK", thick)
    p.set("SIM_INS_K", k)
    cobot = _cobot(p, t_initial=150.0)
    cobot.step(1e7, 0.0, 0.0, heater_power(p))
    assert cobot.t_elec == pytest.approx(p["SIM_T_INSIDE"], abs=1e-9)
    assert cobot.t_bat == pytest.approx(p["SIM_T_INSIDE"], abs=1e-9)
    shell = cobot.books.shell
    cobot.step(100.0, 0.0, 0.0, heater_power(p))
    q = 4 * math.pi * k * 0.1 * (0.1 + thick) * (273.15 - 94.0) / thick
    assert (cobot.books.shell - shell) / 100.0 == pytest.approx(q, rel=1e-9)


def test_equilibrium_holds_at_the_simulator_rate(p):
    cobot = _cobot(p)
    for _ in range(2500):
        cobot.step(0.004, 0.0, 0.0, heater_power(p))
    assert cobot.t_elec == pytest.approx(p["SIM_T_INSIDE"], abs=1e-9)
    assert cobot.t_bat == pytest.approx(p["SIM_T_INSIDE"], abs=1e-9)


def test_steady_state_with_avionics_and_battery_losses(p):
    spec = ThermalSpec.from_params(p)
    cobot = _cobot(p)
    cobot.step(1e7, 10.1, 2.0, 0.0)
    assert cobot.t_elec == pytest.approx(94.0 + 12.1 / spec.g_shell, rel=1e-12)
    assert cobot.t_bat - cobot.t_elec == pytest.approx(2.0 / p["SIM_TH_G_BAT"], rel=1e-9)


def test_decoupled_cavity_cools_with_c_over_g(p):
    p.set("SIM_TH_G_BAT", 0.0)
    spec = ThermalSpec.from_params(p)
    tau = spec.c_elec / spec.g_shell
    one, many = _cobot(p), _cobot(p)
    one.step(tau, 0.0, 0.0, 0.0)
    for _ in range(250):
        many.step(tau / 250, 0.0, 0.0, 0.0)
    for cobot in (one, many):
        assert cobot.t_elec - 94.0 == pytest.approx((273.15 - 94.0) / math.e, rel=1e-9)
        assert cobot.t_bat == 273.15


def test_coupled_cobot_cools_with_the_slow_mode_near_total_c_over_g(p):
    s = ThermalSpec.from_params(p)
    # the slow root of det(K - lambda C) = 0 for the two nodes
    qa = s.c_elec * s.c_bat
    qb = s.c_elec * s.g_bat + s.c_bat * (s.g_shell + s.g_bat)
    qc = s.g_shell * s.g_bat
    tau = 1 / ((qb - math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa))
    assert tau == pytest.approx((s.c_elec + s.c_bat) / s.g_shell, rel=0.01)
    cobot = _cobot(p)
    cobot.step(3600.0, 0.0, 0.0, 0.0)  # the fast mode (about 160 s) has died out
    before = cobot.t_elec - 94.0
    for _ in range(100):
        cobot.step(100.0, 0.0, 0.0, 0.0)
    assert math.log(before / (cobot.t_elec - 94.0)) == pytest.approx(10000.0 / tau, rel=1e-6)


def test_simulator_rate_matches_one_long_step(p):
    fine, coarse = _cobot(p, 200.0), _cobot(p, 200.0)
    for _ in range(15000):
        fine.step(0.004, 10.1, 1.5, 10.0, bay_temp=290.0)
    coarse.step(60.0, 10.1, 1.5, 10.0, bay_temp=290.0)
    assert fine.t_elec == pytest.approx(coarse.t_elec, abs=1e-9)
    assert fine.t_bat == pytest.approx(coarse.t_bat, abs=1e-9)
    assert fine.books.shell == pytest.approx(coarse.books.shell, rel=1e-9)
    assert fine.books.bay_in == pytest.approx(coarse.books.bay_in, rel=1e-9)


def test_bay_path_warms_a_cold_cobot(p):
    spec = ThermalSpec.from_params(p)
    alone, docked = _cobot(p, 94.0), _cobot(p, 94.0)
    temps = []
    for _ in range(360):
        alone.step(10.0, 0.0, 0.0, 0.0)
        docked.step(10.0, 0.0, 0.0, 0.0, bay_temp=293.0)
        temps.append((docked.t_elec, docked.t_bat))
    assert (alone.t_elec, alone.t_bat) == (94.0, 94.0)  # at Titan's temperature nothing flows
    assert all(b[0] > a[0] and b[1] > a[1] for a, b in zip(temps, temps[1:]))
    assert docked.t_bat > 273.15  # warm within the hour
    settled = (spec.g_bay * 293.0 + spec.g_shell * 94.0) / (spec.g_bay + spec.g_shell)
    assert docked.t_elec < settled
    docked.step(1e7, 0.0, 0.0, 0.0, bay_temp=293.0)
    assert docked.t_elec == pytest.approx(settled, rel=1e-12)
    assert docked.books.bay_in > 0.0
    assert docked.books.bay_in == pytest.approx(docked.books.stored + docked.books.shell, rel=1e-12)


def test_a_colder_bay_takes_heat(p):
    cobot = _cobot(p)
    cobot.step(60.0, 0.0, 0.0, 0.0, bay_temp=200.0)
    assert cobot.books.bay_in < 0.0


def test_books_balance_at_every_step(p):
    rng = random.Random(11)
    cobot = _cobot(p)
    electronics = heater = 0.0
    for _ in range(3000):
        dt = rng.choice((0.004, 0.004, 0.004, 0.5, 60.0, 3600.0))
        e_w, b_w, h_w = rng.uniform(0, 15), rng.uniform(0, 5), rng.choice((0.0, 10.0))
        bay = rng.choice((None, None, 240.0, 300.0))
        cobot.step(dt, e_w, b_w, h_w, bay_temp=bay)
        electronics += e_w * dt
        heater += h_w * dt
        assert _balanced(cobot.books)
    books = cobot.books
    assert books.electronics == pytest.approx(electronics, rel=1e-12)
    assert books.heater == pytest.approx(0.95 * heater, rel=1e-12)
    assert books.heater_loss == pytest.approx(0.05 * heater, rel=1e-9)


def test_heater_heats_with_its_efficiency(p):
    cobot = _cobot(p)
    cobot.step(100.0, 0.0, 0.0, 10.0)
    assert cobot.books.heater == pytest.approx(950.0)
    assert cobot.books.heater_loss == pytest.approx(50.0)


@pytest.mark.parametrize("dt", [1e3, 1e5, 1e9])
def test_large_steps_are_stable_and_never_overshoot(p, dt):
    cooling, warming = _cobot(p), _cobot(p, 94.0)
    eps = 1e-9  # K: rounding, where a step lands on the steady state
    for _ in range(20):
        last = (cooling.t_elec, cooling.t_bat, warming.t_elec, warming.t_bat)
        cooling.step(dt, 0.0, 0.0, 0.0)
        warming.step(dt, 0.0, 0.0, 0.0, bay_temp=293.0)
        assert 94.0 - eps <= cooling.t_elec <= last[0] + eps and 94.0 - eps <= cooling.t_bat <= last[1] + eps
        assert last[2] - eps <= warming.t_elec <= 293.0 + eps and last[3] - eps <= warming.t_bat <= 293.0 + eps
        assert _balanced(cooling.books) and _balanced(warming.books)
    if dt >= 1e5:
        assert cooling.t_elec == pytest.approx(94.0, abs=1e-6)


@pytest.mark.parametrize("args", [(0.0, 1.0, 0.0, 0.0), (-0.004, 1.0, 0.0, 0.0), (math.nan, 1.0, 0.0, 0.0),
                                  (0.004, -1.0, 0.0, 0.0), (0.004, 0.0, -1.0, 0.0), (0.004, 0.0, 0.0, -5.0)])
def test_refuses_bad_input_and_changes_nothing(p, args):
    cobot = _cobot(p)
    with pytest.raises(ValueError):
        cobot.step(*args)
    assert (cobot.t_elec, cobot.t_bat) == (273.15, 273.15)
    assert cobot.books.stored == 0.0 and cobot.books.electronics == 0.0
