"""The steady-state energy analysis (ground/energy.py) and `shapeshifter energy`."""

import math

import numpy as np
import pytest

from fsw.cli import main
from ground import energy as en
from ground import energy_report
from sim_bridge.battery import cell_ocv

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def titan():
    return en.titan()


def _cost(power, v: float) -> float:
    return power(v) / v


def test_hover_power_is_four_rotors_carrying_a_quarter_of_the_weight(titan):
    for model in (titan, en.earth()):
        af = model.airframe
        weight = af.mass * model.gravity
        assert en.flying_power(0.0, 0.0, model) == pytest.approx(4 * af.rotor_power(weight / 4, 0.0, 0.0), rel=1e-12)
    # Titan's low gravity and dense air: a small fraction of Earth's hover power
    assert en.flying_power(0.0, 0.0, titan) < 0.05 * en.flying_power(0.0, 0.0, en.earth())


@pytest.mark.parametrize("v, slope", [(0.5, 0.0), (1.0, 2.0), (1.5, -0.5)])
def test_flying_trim_balances_weight_and_drag(titan, v, slope):
    af = titan.airframe
    trim = en.flying_trim(v, slope, titan)
    theta, tilt = math.radians(slope), math.radians(trim.tilt_deg)
    # thrust along its tilted axis = weight + drag along the direction of travel
    assert trim.thrust_n * math.sin(tilt) == pytest.approx(trim.drag_n * math.cos(theta), rel=1e-9)
    assert trim.thrust_n * math.cos(tilt) == pytest.approx(af.mass * titan.gravity + trim.drag_n * math.sin(theta), rel=1e-9)
    # the drag area is the simulator's, at the angle between velocity and the tilted body's plane
    sin_alpha = trim.axial / v  # travel (cos theta, sin theta) along the axis (sin tilt, cos tilt)
    assert sin_alpha == pytest.approx(math.sin(tilt + theta), abs=1e-12)
    assert trim.drag_n == pytest.approx(0.5 * af.cd * af.rho * af.drag_area(sin_alpha) * v * v, rel=1e-9)
    assert trim.axial ** 2 + trim.edgewise ** 2 == pytest.approx(v * v, rel=1e-12)
    assert trim.power_w == pytest.approx(4 * af.rotor_power(trim.thrust_n / 4, trim.axial, trim.edgewise), rel=1e-12)


def test_climbing_costs_more_than_descending(titan):
    assert en.flying_power(1.0, 2.0, titan) > en.flying_power(1.0, 0.0, titan) > en.flying_power(1.0, -0.5, titan)


def test_rolling_torque_balance(titan):
    af = titan.airframe
    mass, l, g = 2 * af.mass, titan.roll_radius, titan.gravity
    # at rest on flat ground only rolling resistance: C_rr (r . n) l
    assert en.rolling_torque(0.0, 0.05, 0.0, titan) == pytest.approx(0.05 * mass * g * l, rel=1e-12)
    v, c_rr, slope = 0.3, 0.02, 1.5
    area = (titan.roll_h * 2 / math.pi + 2 * af.drag_l * 2 / math.pi) * af.drag_w
    drag = 0.5 * af.cd * af.rho * area * v * v
    theta = math.radians(slope)
    expected = l * (mass * g * math.sin(theta) + drag) + c_rr * mass * g * math.cos(theta) * l
    assert en.rolling_torque(v, c_rr, slope, titan) == pytest.approx(expected, rel=1e-12)
    # downhill on smooth ground the rotors brake: negative torque, yet it still costs power
    assert en.rolling_torque(0.05, 0.0, -1.0, titan) < 0
    assert en.rolling_power(0.05, 0.0, -1.0, titan) > 0


def test_pure_torque_allocation_is_four_rotors_at_tau_over_4c(titan):
    """The report's M over opposite pairs, f_cmd = 0 imposed: a torque about the rolling axis
    alone gives |f| = tau / (4 c) on each pair, one rotor of each pushing."""
    c, k = titan.arm_c, titan.airframe.k_tau
    big_m = np.array([[1, 1, 1, 1], [-c, c, c, -c], [-c, -c, c, c], [-k, k, -k, k]])
    tau = 0.01
    pairs = np.linalg.solve(big_m, [0.0, 0.0, tau, 0.0])
    assert np.allclose(abs(pairs), tau / (4 * c))
    # almost at rest the inflow vanishes: four rotors, each hovering at that thrust
    v = 1e-7
    f = en.rolling_torque(v, 0.01, 0.0, titan) / (4 * c)
    assert en.rolling_power(v, 0.01, 0.0, titan) == pytest.approx(4 * titan.airframe.rotor_power(f, 0.0, 0.0), rel=1e-5)


@pytest.mark.parametrize("kind", ["flying", "rolling"])
def test_optimal_speed_minimises_energy_per_metre(titan, kind):
    if kind == "flying":
        opt = en.flying_optimum(0.0, titan)

        def power(v):
            return en.flying_power(v, 0.0, titan)
        energy = titan.battery_j
    else:
        opt = en.rolling_optimum(0.01, 0.0, titan)

        def power(v):
            return en.rolling_power(v, 0.01, 0.0, titan)
        energy = 2 * titan.battery_j
    best = _cost(power, opt.speed)
    assert best == pytest.approx(opt.cost_j_per_m, rel=1e-12)
    for factor in (0.9, 0.98, 0.999, 1.001, 1.02, 1.1):
        assert _cost(power, opt.speed * factor) >= best * (1 - 1e-9)
    assert all(_cost(power, float(v)) >= best for v in np.geomspace(opt.speed / 10, opt.speed * 10, 41))
    assert opt.range_m == pytest.approx(energy * opt.speed / opt.power_w, rel=1e-12)


def test_other_loads_make_the_optimum_faster(titan):
    loaded = titan.with_hotel(en.avionics_hotel_w())
    assert loaded.hotel_w > 10.0  # avionics and heater of the baseline budget
    for bare, heavy in ((en.flying_optimum(0.0, titan), en.flying_optimum(0.0, loaded)),
                        (en.rolling_optimum(0.01, 0.0, titan), en.rolling_optimum(0.01, 0.0, loaded))):
        assert heavy.speed > bare.speed
        assert heavy.range_m < bare.range_m


def test_rolling_power_grows_with_rolling_resistance_and_slope(titan):
    for v in (0.05, 0.15, 0.6):
        by_c_rr = [en.rolling_power(v, c, 0.0, titan) for c in (0.01, 0.05, 0.1, 0.2)]
        assert by_c_rr == sorted(by_c_rr) and len(set(by_c_rr)) == 4
        by_slope = [en.rolling_power(v, 0.01, s, titan) for s in (-0.25, 0.0, 0.5, 1.0, 2.0)]
        assert by_slope == sorted(by_slope) and len(set(by_slope)) == 5
    ranges = [en.rolling_optimum(c, 0.0, titan).range_m for c in (0.01, 0.1, 0.2)]
    assert ranges == sorted(ranges, reverse=True)


def test_battery_energy_is_the_ocv_integral(sim_params):
    charge = sim_params["SIM_BAT_CAP"] * 3.6
    cells = int(sim_params["SIM_BAT_CELLS"])
    energy = en.battery_energy(sim_params)
    assert cells * cell_ocv(0.0) * charge < energy < cells * cell_ocv(1.0) * charge
    socs = np.linspace(0, 1, 100001)
    assert energy == pytest.approx(cells * charge * np.mean([cell_ocv(float(s)) for s in socs]), rel=1e-4)
    # the report's 870 kJ is ten times what its 2200 mAh at 11 V hold
    assert en.REPORT_BATTERY_J / (charge * 11.0) == pytest.approx(10.0, rel=0.01)


def test_ranges_scale_with_the_battery(titan):
    big = titan.with_battery(en.REPORT_BATTERY_J)
    a, b = en.rolling_optimum(0.01, 0.0, titan), en.rolling_optimum(0.01, 0.0, big)
    assert b.speed == pytest.approx(a.speed, rel=1e-6)
    assert b.range_m / a.range_m == pytest.approx(en.REPORT_BATTERY_J / titan.battery_j, rel=1e-6)


def test_cobot_count_bounds_are_ordered(titan):
    bounds = en.cobot_count_bounds(range(2, 13), 0.01, titan)
    assert [b.cobots for b in bounds] == list(range(2, 13))
    two = bounds[0]
    assert two.prism == pytest.approx(two.sphere, rel=1e-12)  # both are the docked pair's cylinder
    for b in bounds:
        assert 1.0 < b.lower <= b.upper  # rolling beats flying on consolidated soil
        assert b.lower == min(b.prism, b.sphere) and b.upper == max(b.prism, b.sphere)
    prisms = [b.prism for b in bounds[1:]]
    assert prisms == sorted(prisms, reverse=True)  # its radius grows with n
    assert bounds[-1].sphere > bounds[-1].prism  # a dozen Cobots: the sphere is the smaller cage
    # the cages' geometry: the n-gon's circumscribed cylinder, the sphere's interpolated radius
    assert en.prism_cage(6, titan).radius == pytest.approx(titan.size[0])  # a hexagon's side is its radius
    assert en.sphere_cage(6, titan).radius == pytest.approx(titan.size[0] * math.sqrt(3) / 2)  # the cube
    with pytest.raises(ValueError):
        en.cobot_count_bounds([1], 0.01, titan)


def test_terrain_advantage_shrinks_on_sand_and_uphill(titan):
    advantage, flying = en.terrain_advantage([0.01, 0.1, 0.3], [0.0, 3.0], titan)
    assert advantage.shape == (2, 3) and flying.shape == (2,)
    assert (np.diff(advantage, axis=1) < 0).all()
    assert (advantage[1] < advantage[0]).all()
    assert advantage[0, 0] > 0 > advantage[1, 2]  # rolling wins on flat soil, flying on steep sand
    assert flying[1] < flying[0]


def test_cli_writes_figures_and_table(tmp_path, monkeypatch):
    # a coarse run: the same code on smaller grids
    monkeypatch.setattr(energy_report, "MAP_C_RR", np.array([0.01, 0.1, 0.2, 0.3]))
    monkeypatch.setattr(energy_report, "MAP_SLOPES", np.array([-0.5, 0.0, 2.0, 4.0]))
    monkeypatch.setattr(energy_report, "COBOT_COUNTS", (2, 3, 6))
    monkeypatch.setattr(energy_report, "TITAN_SPEEDS", np.linspace(0.01, 3.0, 25))
    monkeypatch.setattr(energy_report, "EARTH_SPEEDS", np.linspace(0.05, 15.0, 25))
    out = tmp_path / "energy"
    assert main(["energy", "--out", str(out)]) == 0
    for name in energy_report.FIGURES:
        assert (out / f"{name}.png").read_bytes().startswith(PNG_SIGNATURE)
    table = (out / "energy.md").read_text()
    assert "## Closed-loop check" in table and "](./range_vs_velocity.png)" in table
    assert f"{en.titan().battery_j / 1e3:.1f} kJ" in table and "870 kJ" in table


def test_cli_bad_arguments_exit_2(tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("")
    for argv in (["energy", "--bogus"], ["energy", "--out", str(a_file)], ["energy", "--out"]):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
    assert "is not a folder" in capsys.readouterr().err
