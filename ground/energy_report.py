"""`shapeshifter energy`: the report's energy-efficiency figures drawn from `ground.energy`, and
docs/energy.md, a table that puts each number beside the report's and says why they differ.

Every number written comes from the model at the simulator's defaults; the only literals are the
report's own results (its column of the table) and the report's inputs that the model is asked
to replay (its 870 kJ battery, its sweep ranges, its prototype's mass). matplotlib is imported
inside `write_figures` only, as in ground/plot.py, so the command line starts fast.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ground import energy as en

# The report's results ("Energy-efficiency analysis on Titan via simulations", "...for more than
# two Cobots", "Prototype and design considerations"): its column of the table, never an input.
REPORT_ROLL_SPEED = 0.14  # m/s
REPORT_ROLL_RANGE_KM = 267.0  # two Cobots rolling
REPORT_FLY_SPEED = 1.7
REPORT_FLY_RANGE_KM = 135.0
REPORT_ROLL_W = 1.0  # "approximately 1 W" per Cobot
REPORT_FLY_W = 10.0
REPORT_FLY_TERRAIN_KM = 130.0  # "on the order of 130 km for all terrains"
REPORT_BEST_N = "between 3 and 6"
REPORT_HOVER_EARTH_MIN = 8.0  # "approximately eight minutes of flight (on hover, on Earth)"
# The report's inputs the model replays.
REPORT_C_RR = (0.01, 0.2)  # consolidated soil to loose sand
REPORT_SLOPES = (-0.5, 2.0)  # degrees
PROTOTYPE_MASS_KG = 0.8  # the prototype that hovered eight minutes on Earth
COBOT_COUNTS = tuple(range(2, 13))
# The terrain map runs past the report's domain (outlined on the figure) so that the line where
# rolling and flying go equally far shows.
MAP_C_RR = np.round(np.linspace(0.01, 0.30, 30), 6)
MAP_SLOPES = np.round(np.linspace(-0.5, 4.0, 19), 6)
TITAN_SPEEDS = np.linspace(0.01, 3.0, 300)
EARTH_SPEEDS = np.linspace(0.05, 15.0, 300)
FIGURES = ("range_vs_velocity", "power_vs_velocity_titan", "power_vs_velocity_earth",
           "advantage_terrain", "advantage_cobots")

CLOSED_LOOP = "## Closed-loop check"  # the section bench/energy_closed_loop.py writes


@dataclass
class Results:
    """Everything the figures and the table show."""
    model: en.EnergyModel
    earth: en.EnergyModel
    hotel: en.EnergyModel  # with the simulator's avionics and heater
    c_soil: float
    fly: en.Optimum
    roll: en.Optimum
    trim: en.FlyingTrim
    roll_torque: float
    fly_hotel: en.Optimum
    roll_hotel: en.Optimum
    fly_earth: en.Optimum
    roll_earth: en.Optimum
    hover_titan_w: float
    hover_earth_w: float
    hover_proto_w: float
    advantage: np.ndarray  # m, MAP_SLOPES x MAP_C_RR
    fly_by_slope: np.ndarray  # m
    bounds: list[en.CobotCountBound]
    roll_axis_inflow: en.Optimum  # the rotors at the pair's axis velocity instead of the bodies'
    roll_sim_drag: en.Optimum  # each body charged its own flying drag area at its own velocity
    sim_drag_area: float


def analyse() -> Results:
    params = en.sim_params()
    m = en.titan()
    c_soil = params["SIM_CRR_PAD"]
    hotel = m.with_hotel(en.avionics_hotel_w(params))
    fly, roll = en.flying_optimum(0.0, m), en.rolling_optimum(c_soil, 0.0, m)
    advantage, fly_by_slope = en.terrain_advantage(MAP_C_RR, MAP_SLOPES, m)
    pair = en.pair_cage(m)
    sim_area = 2 * 2 / math.pi * (m.airframe.drag_h + 2 * m.airframe.drag_l) * m.airframe.drag_w
    proto = en.EnergyModel.from_params(en.sim_params({**en.EARTH, "SIM_MASS": PROTOTYPE_MASS_KG}))
    return Results(
        model=m, earth=en.earth(), hotel=hotel, c_soil=c_soil, fly=fly, roll=roll,
        trim=en.flying_trim(fly.speed, 0.0, m), roll_torque=en.rolling_torque(roll.speed, c_soil, 0.0, m),
        fly_hotel=en.flying_optimum(0.0, hotel), roll_hotel=en.rolling_optimum(c_soil, 0.0, hotel),
        fly_earth=en.flying_optimum(0.0, en.earth()), roll_earth=en.rolling_optimum(c_soil, 0.0, en.earth()),
        hover_titan_w=en.flying_power(0.0, 0.0, m), hover_earth_w=en.flying_power(0.0, 0.0, en.earth()),
        hover_proto_w=en.flying_power(0.0, 0.0, proto),
        advantage=advantage, fly_by_slope=fly_by_slope, bounds=en.cobot_count_bounds(COBOT_COUNTS, c_soil, m),
        roll_axis_inflow=en.rolling_optimum(c_soil, 0.0, m, replace(pair, offset=0.0)),
        roll_sim_drag=en.rolling_optimum(c_soil, 0.0, m, replace(pair, area=sim_area)), sim_drag_area=sim_area)


def run(out: Path | None = None) -> list[Path]:
    """Compute, draw and write: PNGs into docs/energy and the table into docs/energy.md (relative
    to the current folder, the repository's root), or both into `out`."""
    png_dir = out if out is not None else Path("docs") / "energy"
    md_path = (out if out is not None else Path("docs")) / "energy.md"
    results = analyse()
    files = write_figures(results, png_dir)
    md_path.parent.mkdir(parents=True, exist_ok=True)
    previous = md_path.read_text() if md_path.exists() else None
    md_path.write_text(with_closed_loop(markdown(results, os.path.relpath(png_dir, md_path.parent)),
                                        closed_loop_section(previous)))
    return [*files, md_path]


# --- derived figures -----------------------------------------------------------------------------
def report_implied(r: Results) -> dict[str, float]:
    """What the report's own figures imply: power = its battery x speed / range, per Cobot."""
    roll_pair_w = 2 * en.REPORT_BATTERY_J * REPORT_ROLL_SPEED / (REPORT_ROLL_RANGE_KM * 1e3)
    fly_w = en.REPORT_BATTERY_J * REPORT_FLY_SPEED / (REPORT_FLY_RANGE_KM * 1e3)
    # the C_rr whose torque this model's pair needs to draw the report's power at its speed
    c_rr_eq = brentq(lambda c: en.rolling_power(REPORT_ROLL_SPEED, c, 0.0, r.model) - roll_pair_w, 0.0, 5.0)
    return {"roll_cobot_w": roll_pair_w / 2, "fly_w": fly_w, "c_rr_eq": c_rr_eq,
            "roll_at_report_w": en.rolling_power(REPORT_ROLL_SPEED, r.c_soil, 0.0, r.model) / 2,
            "fly_at_report_w": en.flying_power(REPORT_FLY_SPEED, 0.0, r.model)}


def _in_report_domain() -> tuple[np.ndarray, np.ndarray]:
    slopes = (MAP_SLOPES >= REPORT_SLOPES[0] - 1e-9) & (MAP_SLOPES <= REPORT_SLOPES[1] + 1e-9)
    c_rrs = (MAP_C_RR >= REPORT_C_RR[0] - 1e-9) & (MAP_C_RR <= REPORT_C_RR[1] + 1e-9)
    return slopes, c_rrs


def _crossing(xs: np.ndarray, ys: np.ndarray) -> float | None:
    """The first x where ys goes from positive to not (linear between samples), None if never."""
    for i in range(1, len(xs)):
        if ys[i - 1] > 0 >= ys[i]:
            return float(xs[i - 1] + (xs[i] - xs[i - 1]) * ys[i - 1] / (ys[i - 1] - ys[i]))
    return None


def crossings(r: Results) -> dict[str, float | None]:
    """Where rolling stops going farther: the C_rr on flat ground, the slope on consolidated soil
    and on the report's loose sand."""
    flat = int(np.argmin(abs(MAP_SLOPES)))
    soil = int(np.argmin(abs(MAP_C_RR - r.c_soil)))
    sand = int(np.argmin(abs(MAP_C_RR - REPORT_C_RR[1])))
    return {"c_rr_flat": _crossing(MAP_C_RR, r.advantage[flat]),
            "slope_soil": _crossing(MAP_SLOPES, r.advantage[:, soil]),
            "slope_sand": _crossing(MAP_SLOPES, r.advantage[:, sand])}


# --- figures -------------------------------------------------------------------------------------
def write_figures(r: Results, out_dir: Path) -> list[Path]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir.mkdir(parents=True, exist_ok=True)
    draw = {"range_vs_velocity": _draw_range, "power_vs_velocity_titan": _draw_power_titan,
            "power_vs_velocity_earth": _draw_power_earth, "advantage_terrain": _draw_terrain,
            "advantage_cobots": _draw_cobots}
    written = []
    for name in FIGURES:
        fig = Figure(figsize=(8, 5.5) if name != "advantage_terrain" else (12, 5.5), layout="constrained")
        FigureCanvasAgg(fig)
        draw[name](fig, r)
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=90)
        written.append(path)
    return written


def _curves(speeds: np.ndarray, model: en.EnergyModel, c_rr: float) -> tuple[np.ndarray, np.ndarray]:
    """Flying power per Cobot and rolling power of the pair; NaN where a rotor would need more
    than its full-duty thrust."""
    limit = model.max_rotor_thrust
    fly, roll = [], []
    for v in speeds:
        trim = en.flying_trim(float(v), 0.0, model)
        fly.append(trim.power_w if trim.thrust_n / len(model.airframe.rotor_xy) <= limit else math.nan)
        f = abs(en.rolling_torque(float(v), c_rr, 0.0, model)) / (4 * model.arm_c)
        roll.append(en.rolling_power(float(v), c_rr, 0.0, model) if f <= limit else math.nan)
    return np.array(fly), np.array(roll)


def _finish(ax, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def _draw_range(fig, r: Results) -> None:
    ax = fig.subplots()
    fly, roll = _curves(TITAN_SPEEDS, r.model, r.c_soil)
    ax.plot(TITAN_SPEEDS, 2 * r.model.battery_j * TITAN_SPEEDS / roll / 1e3, label=f"rolling (2 Cobots, C_rr {r.c_soil:g})")
    ax.plot(TITAN_SPEEDS, r.model.battery_j * TITAN_SPEEDS / fly / 1e3, label="flying (each Cobot on its battery)")
    for opt, colour, what in ((r.roll, "C0", "rolling"), (r.fly, "C1", "flying")):
        ax.axvline(opt.speed, color=colour, ls="--", label=f"{what} optimum {opt.speed:.2f} m/s, {opt.range_m / 1e3:.0f} km")
    ax.set_title(f"Range vs velocity on Titan, {r.model.battery_j / 1e3:.1f} kJ a Cobot")
    _finish(ax, "velocity (m/s)", "range (km)")


def _draw_power(fig, r: Results, model: en.EnergyModel, speeds: np.ndarray, where: str) -> None:
    ax = fig.subplots()
    fly, roll = _curves(speeds, model, r.c_soil)
    ax.semilogy(speeds, roll, label=f"rolling, 2 Cobots docked (C_rr {r.c_soil:g})")
    ax.semilogy(speeds, 2 * fly, label="flying, 2 Cobots")
    fly_opt, roll_opt = en.flying_optimum(0.0, model), en.rolling_optimum(r.c_soil, 0.0, model)
    ax.axvline(roll_opt.speed, color="C0", ls="--", label=f"rolling optimum {roll_opt.speed:.2f} m/s, {roll_opt.power_w:.3g} W")
    ax.axvline(fly_opt.speed, color="C1", ls="--", label=f"flying optimum {fly_opt.speed:.2f} m/s, {2 * fly_opt.power_w:.3g} W")
    ax.set_title(f"Power vs velocity for two Cobots on {where} (g {model.gravity:g} m/s², ρ {model.airframe.rho:g} kg/m³)")
    _finish(ax, "velocity (m/s)", "actuator power, both Cobots (W)")


def _draw_power_titan(fig, r: Results) -> None:
    _draw_power(fig, r, r.model, TITAN_SPEEDS, "Titan")


def _draw_power_earth(fig, r: Results) -> None:
    _draw_power(fig, r, r.earth, EARTH_SPEEDS, "Earth")


def _draw_terrain(fig, r: Results) -> None:
    from matplotlib.colors import SymLogNorm

    lines, field = fig.subplots(1, 2)
    km = r.advantage / 1e3
    for j, slope in enumerate(MAP_SLOPES):
        if slope in (-0.5, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0):
            lines.plot(MAP_C_RR, km[j], label=f"slope {slope:+.1f}°")
    lines.axhline(0.0, color="red", lw=2, label="rolling = flying")
    lines.axvspan(REPORT_C_RR[1], MAP_C_RR[-1], color="0.9", zorder=0)
    lines.set_yscale("symlog", linthresh=1.0)
    lines.set_title("rolling range - flying range (above red: roll)")
    _finish(lines, "rolling resistance C_rr", "range difference (km)")
    norm = SymLogNorm(linthresh=1.0, vmin=-float(np.max(abs(km))), vmax=float(np.max(abs(km))))
    mesh = field.pcolormesh(MAP_C_RR, MAP_SLOPES, km, norm=norm, cmap="RdBu", shading="nearest")
    field.contour(MAP_C_RR, MAP_SLOPES, km, levels=[0.0], colors="red", linewidths=2)
    field.plot([REPORT_C_RR[0], REPORT_C_RR[1], REPORT_C_RR[1], REPORT_C_RR[0], REPORT_C_RR[0]],
               [REPORT_SLOPES[0], REPORT_SLOPES[0], REPORT_SLOPES[1], REPORT_SLOPES[1], REPORT_SLOPES[0]],
               "k--", lw=1, label="the report's domain")
    fig.colorbar(mesh, ax=field, label="rolling - flying range (km)")
    field.set_title("red line: equal ranges (each at its optimal speed)")
    _finish(field, "rolling resistance C_rr", "slope (deg)")
    fig.suptitle(f"Advantage of rolling vs flying on Titan; flying range {r.fly_by_slope.min() / 1e3:.1f}-"
                 f"{r.fly_by_slope.max() / 1e3:.1f} km on all slopes ({MAP_SLOPES[0]:g} to {MAP_SLOPES[-1]:g} deg)")


def _draw_cobots(fig, r: Results) -> None:
    ax = fig.subplots()
    n = np.array([b.cobots for b in r.bounds])
    ax.fill_between(n, [b.lower for b in r.bounds], [b.upper for b in r.bounds], color="C0", alpha=0.2, label="between the bounds")
    ax.plot(n, [b.prism for b in r.bounds], "o-", color="C0", label="n-gon prism (report: lower bound)")
    ax.plot(n, [b.sphere for b in r.bounds], "s--", color="C2", label="pseudo-platonic sphere (report: upper bound)")
    ax.axhline(1.0, color="red", lw=1, label="rolling = flying")
    ax.set_xticks(n)
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"Advantage of rolling vs flying vs number of Cobots (flat, C_rr {r.c_soil:g}, cage drag)")
    _finish(ax, "number of Cobots", "max rolling range / max flying range")


# --- the table -----------------------------------------------------------------------------------
def _km(metres: float) -> str:
    return "unbounded" if math.isinf(metres) else f"{metres / 1e3:.3g} km" if metres < 1e6 else f"{metres / 1e3:,.0f} km"


def _at(x: float | None, unit: str, last: float) -> str:
    """"at X unit", or "beyond the map's last value" when the line does not cross the map."""
    return f"at {x:.3g}{unit}" if x is not None else f"beyond {last:g}{unit}"


def markdown(r: Results, png_rel: str) -> str:
    m, af = r.model, r.model.airframe
    imp = report_implied(r)
    scale = en.REPORT_BATTERY_J / m.battery_j  # ranges scale with energy when only the actuators draw
    report_inputs_kj = en.sim_params()["SIM_BAT_CAP"] * 3.6 * 11.0 / 1e3  # the report's "2200mAh at 11V"
    cross = crossings(r)
    in_slopes, in_c = _in_report_domain()
    domain = r.advantage[np.ix_(in_slopes, in_c)]
    fly_dom = r.fly_by_slope[in_slopes]
    best = max(r.bounds, key=lambda b: b.upper)
    best_prism = max(r.bounds, key=lambda b: b.prism)
    best_sphere = max((b for b in r.bounds if b.cobots > 2), key=lambda b: b.sphere)
    ratio = r.roll.range_m / r.fly.range_m
    two = en.prism_cage(2, m)  # the n = 2 cage of the count study: what share of its torque is drag
    v2 = next(b.prism_speed for b in r.bounds if b.cobots == 2)
    drag_share = two.radius * 0.5 * af.cd * af.rho * two.area * v2 * v2 / en.rolling_torque(v2, r.c_soil, 0.0, m, two)
    f_roll = abs(r.roll_torque) / (4 * m.arm_c)
    hover_earth_min = m.battery_j / r.hover_earth_w / 60
    proto_min = m.battery_j / r.hover_proto_w / 60
    rows = [
        ("Battery energy per Cobot", f"{m.battery_j / 1e3:.1f} kJ: the OCV curve of `sim_bridge/battery.py` "
         f"integrated over {en.sim_params()['SIM_BAT_CAP']:g} mAh x {int(en.sim_params()['SIM_BAT_CELLS'])} cells "
         f"(mean {m.battery_j / (en.sim_params()['SIM_BAT_CAP'] * 3.6):.2f} V)",
         f"{en.REPORT_BATTERY_J / 1e3:.0f} kJ (\"2200mAh at 11V\")",
         f"The report's own inputs give {report_inputs_kj:.1f} kJ: its 870 kJ is ten times too large. "
         "docs/architecture.md's 87.9 kJ is the same capacity at a round 11.1 V. Below, ranges are also "
         "given with 870 kJ (they scale with the energy; the optimal speeds do not move)."),
        ("Rolling: optimal speed (pair, flat, consolidated soil)", f"{r.roll.speed:.3f} m/s", f"{REPORT_ROLL_SPEED} m/s",
         f"{abs(r.roll.speed / REPORT_ROLL_SPEED - 1) * 100:.0f} % apart: below it the torque floor of rolling "
         "resistance keeps the rotors' induced power while the distance shrinks; above it drag grows as v²."),
        ("Rolling: range of the pair (both batteries)", f"{_km(r.roll.range_m)}; {_km(r.roll.range_m * scale)} with 870 kJ",
         f"{REPORT_ROLL_RANGE_KM:.0f} km",
         f"Power, not energy: with the report's battery this model rolls {r.roll.range_m * scale / (REPORT_ROLL_RANGE_KM * 1e3):.0f} "
         "times farther (next row)."),
        ("Rolling: actuator power per Cobot at the optimum", f"{r.roll.power_w / 2 * 1e3:.0f} mW "
         f"(torque {r.roll_torque * 1e3:.1f} mN m, four rotors at {f_roll * 1e3:.1f} mN each)",
         f"about {REPORT_ROLL_W:g} W", f"267 km at 0.14 m/s on 2 x 870 kJ implies {imp['roll_cobot_w']:.2f} W per Cobot, "
         f"not 1 W. This model draws {imp['roll_at_report_w'] * 1e3:.0f} mW per Cobot at 0.14 m/s; to draw "
         f"{imp['roll_cobot_w']:.2f} W there its pair would need the torque of C_rr {imp['c_rr_eq']:.2f}. The report does "
         "not give its rotors' thrusts; at C_rr 0.01 the torque is tiny and so is a rotor's induced power."),
        ("Flying: optimal speed", f"{r.fly.speed:.2f} m/s (tilt {r.trim.tilt_deg:.1f} deg)", f"{REPORT_FLY_SPEED} m/s",
         f"Titan's dense air (ρ {af.rho:g}) and C_d {af.cd:g} on the tilted body: drag is "
         f"{r.trim.drag_n:.2f} N at the optimum, against a weight of {m.mass * m.gravity:.2f} N, and the "
         "tilt turns the body's large face into the wind, so power climbs steeply past 1 m/s."),
        ("Flying: range of one Cobot (each flies on its own battery)", f"{_km(r.fly.range_m)}; {_km(r.fly.range_m * scale)} with 870 kJ",
         f"{REPORT_FLY_RANGE_KM:.0f} km", "Mostly the battery; with 870 kJ this model flies "
         f"{r.fly.range_m * scale / (REPORT_FLY_RANGE_KM * 1e3):.2f} times the report's range: its power per metre at "
         "its optimum is lower (next row)."),
        ("Flying: actuator power per Cobot at the optimum", f"{r.fly.power_w:.2f} W (hover {r.hover_titan_w:.2f} W)",
         f"about {REPORT_FLY_W:g} W", f"135 km at 1.7 m/s on 870 kJ implies {imp['fly_w']:.1f} W. This model at 1.7 m/s draws "
         f"{imp['fly_at_report_w']:.1f} W; its own optimum is slower and cheaper."),
        ("Rolling range / flying range", f"{ratio:.1f}", f"{REPORT_ROLL_RANGE_KM / REPORT_FLY_RANGE_KM:.2f}",
         "Follows from the two power rows."),
        (f"Flying range over slopes {REPORT_SLOPES[0]:g}..{REPORT_SLOPES[1]:g} deg",
         f"{_km(float(fly_dom.min()))} - {_km(float(fly_dom.max()))}; {_km(float(fly_dom.min()) * scale)} - "
         f"{_km(float(fly_dom.max()) * scale)} with 870 kJ", f"about {REPORT_FLY_TERRAIN_KM:.0f} km on all terrains",
         "As in the report, nearly flat: climbing costs m g v sin θ, small against the drag."),
        (f"Rolling advantage over the report's terrains (C_rr {REPORT_C_RR[0]:g}-{REPORT_C_RR[1]:g}, slope "
         f"{REPORT_SLOPES[0]:g}..{REPORT_SLOPES[1]:g} deg)",
         f"{_km(float(domain.min()))} to {_km(float(domain.max()))}; rolling wins on "
         f"{100 * float(np.mean(domain > 0)):.0f} % of the domain. Equal ranges: on flat ground "
         f"{_at(cross['c_rr_flat'], '', float(MAP_C_RR[-1])).replace('at ', 'at C_rr ')}; on consolidated soil "
         f"{_at(cross['slope_soil'], ' deg', float(MAP_SLOPES[-1]))} uphill; on loose sand (C_rr {REPORT_C_RR[1]:g}) "
         f"{_at(cross['slope_sand'], ' deg', float(MAP_SLOPES[-1]))} uphill",
         "rolling wins on compact, flat or downhill ground; flying on loose sand and uphill",
         "Same ordering, shifted: rolling's power is small enough here that flying wins only past the report's "
         "corner of loose sand and 2 deg uphill (see the figure; the map runs beyond the report's domain to show "
         "the line)."),
        ("Best number of Cobots (ratio of max ranges, flat, cage drag)",
         f"{best.cobots} (ratio {best.upper:.1f}); prism best at {best_prism.cobots}, sphere best at "
         f"{best_sphere.cobots} ({best_sphere.sphere:.1f})", REPORT_BEST_N,
         "Rolling resistance torque is C_rr N R: a bigger cage needs more torque per Cobot from the same arm c, "
         f"and at the pair's optimal speed drag makes only {100 * drag_share:.0f} % of the torque, so sharing drag "
         "among more Cobots does not pay for the larger radius. Among the spheres alone the cube (6) is best, "
         "the mission design's choice. See the section on more than two Cobots."),
        ("Hover on Earth, battery only", f"{r.hover_earth_w:.0f} W, {hover_earth_min:.1f} min at {m.mass:g} kg; "
         f"{r.hover_proto_w:.0f} W, {proto_min:.1f} min at the prototype's {PROTOTYPE_MASS_KG:g} kg",
         f"about {REPORT_HOVER_EARTH_MIN:.0f} min (prototype)",
         "The physics battery gives the report's order of minutes; its 870 kJ would hover "
         f"{en.REPORT_BATTERY_J / r.hover_earth_w / 60:.0f} min at {m.mass:g} kg."),
    ]
    out = [
        "# Energy analysis: flying against rolling",
        "",
        "Generated by `shapeshifter energy` (`ground/energy.py`, `ground/energy_report.py`); do not edit by",
        "hand, run the command again. The report's \"Energy efficiency analysis\" and \"Energy-efficiency",
        "analysis on Titan via simulations\" (shared/PAPER.md), recomputed in the steady state from the",
        "emulator's own models: `Airframe.rotor_power` (what the simulator charges the battery per rotor),",
        "`Airframe.drag_area`, the battery of `sim_bridge/battery.py` and the parameters of",
        "`sim_bridge/params.py`.",
        "",
        f"Inputs (simulator defaults): g {m.gravity:g} m/s², ρ {af.rho:g} kg/m³, Cobot {m.mass:g} kg, "
        f"C_d {af.cd:g}, flying drag height {af.drag_h:g} m, rolling h {m.roll_h:g} m (2 x the flying one), "
        f"l {m.roll_radius:g} m, w {af.drag_w:g} m, rotor arm c {m.arm_c:g} m, k_t {af.k_t:.3g} N s², "
        f"η = η_p η_m η_c {af.eta:.4g}, rotor disk {af.disk_area * 1e4:.1f} cm², "
        f"{m.battery_j / 1e3:.1f} kJ a Cobot, consolidated soil C_rr {r.c_soil:g}. Only the actuators draw "
        "power, as in the report (see the next section for the simulator's other loads).",
        "",
        "- Flying: four equal rotors; the tilt balances weight and drag at constant height over the slope",
        "  (A = drag_area of the tilted body, a fixed point); inflow from the body-frame velocity as",
        "  `SimVehicle.apply_controls` takes it (axial along the thrust axis, edgewise in the rotors' plane).",
        "- Rolling pair: pure torque τ = l (M g sin θ + D) + C_rr M g cos θ l, D with the report's A averaged",
        "  over the roll angle; the report's allocation over opposite pairs with the (n1, n5) rule: four",
        "  rotors push, f = τ / (4 c); power averaged over a turn, each body's rotors at that body's centre",
        f"  velocity (its centre {m.roll_offset:g} m off the axis, as the simulator's bodies are).",
        "- Ranges: battery energy / (power / v), the pair on both batteries, a flying Cobot on its own.",
        "",
        "## Results beside the report's",
        "",
        "| quantity | this model | report | why they differ |",
        "| --- | --- | --- | --- |",
        *(f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows),
        "",
        "## With the simulator's other loads",
        "",
        f"The simulator's battery also feeds the avionics and the heater, {r.hotel.hotel_w:.1f} W a Cobot",
        "(`sim_bridge.airframe.avionics_power`), which the report leaves out. Counted, they move every",
        "optimum to a faster speed, and a closed-loop run's battery sees them:",
        "",
        "| | optimal speed | rotor power | total power | range |",
        "| --- | --- | --- | --- | --- |",
        f"| flying, one Cobot | {r.fly_hotel.speed:.2f} m/s | {r.fly_hotel.power_w:.2f} W | {r.fly_hotel.total_w:.1f} W | {_km(r.fly_hotel.range_m)} |",
        f"| rolling pair, C_rr {r.c_soil:g} | {r.roll_hotel.speed:.2f} m/s | {r.roll_hotel.power_w:.2f} W | {r.roll_hotel.total_w:.1f} W | {_km(r.roll_hotel.range_m)} |",
        "",
        f"(The report's flying figures, 1.7 m/s and about 10 W, are close to this row's {r.fly_hotel.speed:.2f} m/s and "
        f"{r.fly_hotel.power_w:.1f} W of rotor power; the report does not say it counted other loads.)",
        "",
        "## Earth",
        "",
        f"The same Cobot with g {r.earth.gravity:g} m/s² and ρ {r.earth.airframe.rho:g} kg/m³ (k_t follows ρ; C_d stays "
        f"{r.earth.airframe.cd:g}): flying optimum {r.fly_earth.speed:.2f} m/s at {r.fly_earth.power_w:.0f} W a Cobot "
        f"(hover {r.hover_earth_w:.0f} W), range {_km(r.fly_earth.range_m)}; the rolling pair {r.roll_earth.speed:.2f} m/s "
        f"at {r.roll_earth.power_w:.2f} W, range {_km(r.roll_earth.range_m)}. On Titan the same Cobot flies on "
        f"{r.hover_titan_w / r.hover_earth_w * 100:.1f} % of its Earth hover power.",
        "",
        "## Figures",
        "",
        f"![Range vs velocity]({png_rel}/range_vs_velocity.png)",
        f"![Power vs velocity, Titan]({png_rel}/power_vs_velocity_titan.png)",
        f"![Power vs velocity, Earth]({png_rel}/power_vs_velocity_earth.png)",
        f"![Rolling advantage against terrain]({png_rel}/advantage_terrain.png)",
        f"![Rolling advantage against the number of Cobots]({png_rel}/advantage_cobots.png)",
        "",
        "Curves stop where a rotor would need more than its full-duty thrust "
        f"({m.max_rotor_thrust:.1f} N on Titan at the half-charged pack's {m.pack_volts:.2f} V).",
        "",
        "## More than two Cobots: the geometry assumed",
        "",
        "The report names its two bounds but not their dimensions; these are this model's:",
        "",
        f"- Each Cobot is its box, {m.size[0]:g} x {m.size[1]:g} x {m.size[2]:g} m, {m.mass:g} kg, four rotors at arm c.",
        "- Cage drag is counted (the report's n-Cobot study does): the cage's whole projected area, C_d as above.",
        "  At n = 2 both bounds are the docked pair's cylinder, radius l, area 2 l w.",
        "- Lower bound (the report's): a regular n-gon prism, each face a Cobot's length by its width along the",
        "  axis; it rolls on its circumscribed cylinder, R = x / (2 sin(π/n)), frontal rectangle 2 R w.",
        "- Upper bound (the report's): a Cobot on each face of a pseudo-platonic solid in a sphere; each platonic",
        "  solid (4, 6, 8, 12 faces) sized so that a face has a Cobot's footprint area; the sphere's radius",
        "  interpolated linearly in n between them (n = 3 takes the tetrahedron's, n > 12 is not used); drag on",
        "  the disc π R². Every Cobot is taken to push about the rolling axis with its full arm (optimistic).",
        "- Both: pure torque with zero net force; two rotors of each Cobot push, f = τ / (2 n c); inflow as for the",
        "  pair, at the Cobot's centre (its face's inradius less half its thickness from the axis).",
        "- The ratio is the cage's max rolling range on n batteries over one Cobot's max flying range on its own.",
        "  A single Cobot cannot roll by pure torque with zero net force from four coplanar rotors without",
        "  reversing propellers, so n starts at 2.",
        "",
        "In this model the prism beats the sphere at small n (a triangle's circumscribed cylinder is smaller",
        "than a tetrahedron's sphere); the figure shades between the two, whichever is higher.",
        "",
        "| n | prism R (m) | prism ratio | sphere R (m) | sphere ratio |",
        "| --- | --- | --- | --- | --- |",
        *(f"| {b.cobots} | {en.prism_cage(b.cobots, m).radius:.3f} | {b.prism:.1f} | {en.sphere_cage(b.cobots, m).radius:.3f} | {b.sphere:.1f} |"
          for b in r.bounds),
        "",
        "## Where the closed-loop simulator may differ from this steady state",
        "",
        f"- Rotor inflow of the rolling pair: with every rotor at the pair's axis velocity instead of its body's "
        f"centre the optimum is {r.roll_axis_inflow.speed:.3f} m/s and {_km(r.roll_axis_inflow.range_m)} "
        f"(against {r.roll.speed:.3f} m/s and {_km(r.roll.range_m)}).",
        f"- Drag of the pair: charged as the report's cylinder (h {m.roll_h:g} m) at the pair's centre velocity, the "
        "simulator's drag is this analysis's but for the average over a turn (here the torque of the mean area). "
        f"Charged instead to each body with its own flying h ({af.drag_h:g} m) at its own velocity, the pair would "
        f"show about {r.sim_drag_area:.3f} m² averaged over a turn against the {en.pair_cage(m).area:.3f} m² used "
        f"here; with that area (its drag taken at the axis velocity, an approximation) the optimum is "
        f"{r.roll_sim_drag.speed:.3f} m/s and {_km(r.roll_sim_drag.range_m)}.",
        "- Allocation: this analysis uses the report's (n1, n5) rule, forward thrust only. A controller that spins",
        "  propellers backwards (the simulator's `SIM_PROP_REV`) or pushes with all rotors pays more.",
        "- The simulator's battery also feeds the avionics and heater (section above); its rotors respond with a",
        "  lag and the controllers never hold exactly steady, which this analysis does not see.",
        "",
    ]
    return "\n".join(out)


def with_closed_loop(text: str, section: str) -> str:
    """The document with `section` (starting with CLOSED_LOOP) as its closed-loop section, at its end."""
    return text.split(CLOSED_LOOP)[0].rstrip("\n") + "\n\n" + section.rstrip("\n") + "\n"


def closed_loop_section(previous: str | None) -> str:
    """The closed-loop section the document had (bench/energy_closed_loop.py writes it: a run of
    the whole swarm's physics takes a minute, more than this command may), kept when the rest is
    generated again; or how to add it."""
    if previous is not None and CLOSED_LOOP in previous:
        return CLOSED_LOOP + previous.split(CLOSED_LOOP, 1)[1]
    return (f"{CLOSED_LOOP}\n\nNot run yet for this document: `python -m bench.energy_closed_loop --write "
            "docs/energy.md` flies and rolls 100 m with the flight software in the loop and puts the comparison here.\n")
