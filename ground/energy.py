"""Steady-state energy of flying and rolling Cobots: the report's "Energy efficiency analysis",
computed from the simulator's own models so that a closed-loop run can be held against it.

Every force and power comes from `sim_bridge`: `Airframe.rotor_power` is exactly what
`SimVehicle.apply_controls` charges the battery per rotor, `Airframe.drag_area` the drag area it
applies, and the inflow is taken from the body-frame velocity as it takes it (axial = the
velocity along the thrust axis, edgewise = the rest). Nothing here integrates in time: the
analysis is the report's steady state (no acceleration, constant body rates).

Flying (one Cobot, four rotors): at speed v along a slope theta at constant height, the thrust
balances weight and drag, T = m g z + D u (u the direction of travel); the tilt sets the drag
area, which sets D, solved as a fixed point. Power = 4 rotor_power(|T|/4, v u.t, v |u x t|),
t the thrust axis.

Rolling (a docked pair, or a cage of n Cobots): pure torque, zero net thrust. The steady torque
balances gravity along the slope, drag and rolling resistance about the contact line,
tau = R (M g sin theta + D) + C_rr M g cos theta R. The report's allocation over opposite rotor
pairs (M with c = SIM_ARM_C, then the (n1, n5) rule) makes one rotor of each pair push: for a pure
torque, two rotors of each Cobot, each f = tau / (2 n c). Their inflow turns with the roll angle;
the power is its average over a turn.

Ranges: battery energy over energy per metre, (power + other loads) / v. `EnergyModel.hotel_w`
is the other loads per Cobot: 0 by default, as the report counts the actuators only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache
from typing import Callable, Iterable, Mapping, NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar

from fsw.core.params import ParamStore
from sim_bridge.airframe import Airframe, avionics_power
from sim_bridge.battery import cell_ocv
from sim_bridge.params import ALL as SIM_PARAMS

# The report's stated battery ("870 kJ battery (2200mAh at 11V)"), kept only to show what its
# figure gives: 2.2 Ah at 11 V is 87.1 kJ, a tenth of it. The model's own energy is computed.
REPORT_BATTERY_J = 870e3
EARTH = {"SIM_GRAVITY": 9.81, "SIM_RHO": 1.225}  # the report's Earth comparison
ROLL_SAMPLES = 96  # roll angles averaged over a turn: within 1e-5 of 192 (rotors that windmill, charged 0, make kinks)
OCV_STEPS = 2000  # trapezoids integrating the cell's OCV over its charge
SPEED_SCAN = 20  # log-spaced speeds scanned before the optimum is refined
FLY_SPEEDS = (0.02, 30.0)  # m/s, where optimal speeds are looked for
ROLL_SPEEDS = (0.005, 5.0)
TRIM_ITERATIONS = 500
TRIM_TOLERANCE = 1e-13


@dataclass(frozen=True)
class EnergyModel:
    """What the analysis needs, all from the simulator's parameters (`from_params`)."""
    airframe: Airframe
    gravity: float  # m/s^2
    arm_c: float  # m, a rotor's offset from the Cobot's centre along x and y (the report's c)
    size: tuple[float, float, float]  # m, a Cobot's box (x, y, z) for the n-Cobot cages
    roll_radius: float  # m, the docked pair's cylinder (the simulator's rolling radius, SIM_SIZE_Y / 2)
    roll_h: float  # m, drag height of the rolling pair, rotor to opposite rotor (2 SIM_DRAG_H)
    roll_offset: float  # m, each Cobot body's centre from the pair's axis (SIM_SIZE_Z / 2)
    battery_j: float  # J per Cobot
    pack_volts: float  # V, the pack's open-circuit voltage at half charge (for the rotors' limit)
    hotel_w: float = 0.0  # W per Cobot drawn besides the rotors

    @classmethod
    def from_params(cls, params: Mapping[str, float] | ParamStore, *, battery_j: float | None = None,
                    hotel_w: float = 0.0) -> "EnergyModel":
        af = Airframe.from_params(params)  # type: ignore[arg-type]  # it only reads p[name]
        size = (params["SIM_SIZE_X"], params["SIM_SIZE_Y"], params["SIM_SIZE_Z"])
        return cls(airframe=af, gravity=params["SIM_GRAVITY"], arm_c=params["SIM_ARM_C"], size=size,
                   roll_radius=size[1] / 2, roll_h=2 * params["SIM_DRAG_H"], roll_offset=size[2] / 2,
                   battery_j=battery_energy(params) if battery_j is None else battery_j,
                   pack_volts=int(params["SIM_BAT_CELLS"]) * cell_ocv(0.5), hotel_w=hotel_w)

    @property
    def mass(self) -> float:
        return self.airframe.mass

    @property
    def max_rotor_thrust(self) -> float:
        """N one rotor gives at full duty on a half-charged pack (the simulator's DC motor model)."""
        return self.airframe.max_thrust(self.pack_volts)

    def with_hotel(self, hotel_w: float) -> "EnergyModel":
        return replace(self, hotel_w=hotel_w)

    def with_battery(self, battery_j: float) -> "EnergyModel":
        return replace(self, battery_j=battery_j)


def sim_params(overrides: Mapping[str, float] | None = None) -> ParamStore:
    """The simulator's parameter store at its defaults, with `overrides` set (validated)."""
    store = ParamStore(SIM_PARAMS)
    for name, value in (overrides or {}).items():
        store.set(name, value)
    return store


def battery_energy(params: Mapping[str, float] | ParamStore) -> float:
    """J a full pack holds: cells x the integral of the cell's open-circuit voltage over its charge.

    This is what `sim_bridge.battery.Battery` delivers from full to empty, less its I^2 R loss
    (0.1 % at the few watts analysed here). The nominal 2.2 Ah x 11.1 V = 87.9 kJ of
    docs/architecture.md is the same capacity at a round 3.7 V a cell."""
    charge_c = params["SIM_BAT_CAP"] * 3.6
    socs = np.linspace(0.0, 1.0, OCV_STEPS + 1)
    volts = np.array([cell_ocv(float(s)) for s in socs])
    mean_ocv = float(np.sum((volts[1:] + volts[:-1]) / 2) / OCV_STEPS)
    return int(params["SIM_BAT_CELLS"]) * mean_ocv * charge_c


@cache
def titan() -> EnergyModel:
    """The simulator's defaults: Titan, the baseline Cobot, its battery; actuators only."""
    return EnergyModel.from_params(sim_params())


@cache
def earth() -> EnergyModel:
    """The same Cobot on Earth (g 9.81, rho 1.225; the rotors' k_t follows rho, C_d stays 2.1)."""
    return EnergyModel.from_params(sim_params(EARTH))


def avionics_hotel_w(params: Mapping[str, float] | ParamStore | None = None) -> float:
    """W per Cobot the simulator draws besides the rotors: avionics and heater (sim_bridge.airframe)."""
    return avionics_power(params if params is not None else sim_params())  # type: ignore[arg-type]


# --- flying ------------------------------------------------------------------------------------
class FlyingTrim(NamedTuple):
    """The steady state of a Cobot flying at constant height over a slope."""
    tilt_deg: float  # thrust axis from the vertical, toward the direction of travel
    thrust_n: float  # total
    drag_n: float
    axial: float  # m/s, velocity along the thrust axis (air entering the disks from above)
    edgewise: float  # m/s, velocity in the rotors' plane
    power_w: float  # the four rotors' electrical power


def flying_trim(v: float, slope_deg: float = 0.0, model: EnergyModel | None = None) -> FlyingTrim:
    """Solve the tilt: the drag area depends on the angle between velocity and the body's plane,
    whose sine s is the velocity's component along the thrust axis, which the drag tilts."""
    m = model or titan()
    af = m.airframe
    theta = math.radians(slope_deg)
    ux, uz = math.cos(theta), math.sin(theta)  # direction of travel (horizontal, up)
    weight = af.mass * m.gravity
    s = 0.0
    for _ in range(TRIM_ITERATIONS):
        drag = 0.5 * af.cd * af.rho * af.drag_area(s) * v * v
        tx, tz = drag * ux, weight + drag * uz
        thrust = math.hypot(tx, tz)
        s_next = (ux * tx + uz * tz) / thrust
        if abs(s_next - s) <= TRIM_TOLERANCE:
            s = s_next
            break
        s = s_next
    else:
        raise ArithmeticError(f"flying trim at {v} m/s, slope {slope_deg} deg did not converge")
    rotors = len(af.rotor_xy)
    axial, edgewise = v * s, v * math.sqrt(max(0.0, 1.0 - s * s))
    power = rotors * af.rotor_power(thrust / rotors, axial, edgewise)
    return FlyingTrim(math.degrees(math.atan2(tx, tz)), thrust, drag, axial, edgewise, power)


def flying_power(v: float, slope_deg: float = 0.0, model: EnergyModel | None = None) -> float:
    """W per Cobot: the four rotors' electrical power in steady flight at v m/s along a slope of
    `slope_deg` at constant height (what `SimVehicle.rotor_power` reads in that state)."""
    return flying_trim(v, slope_deg, model).power_w


# --- rolling -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Cage:
    """A rolling body of `cobots` Cobots."""
    cobots: int
    radius: float  # m, rolling radius: the arm of the ground's reaction and of rolling resistance
    area: float  # m^2, frontal area for drag, averaged over a turn
    offset: float  # m, a Cobot body's centre from the rolling axis, along its thrust axis
    name: str = ""


def pair_cage(model: EnergyModel | None = None) -> Cage:
    """The docked pair: the report's A = (h |cos a| + 2 l |sin a|) w averaged over the roll angle a
    (the body turns continuously; |cos| and |sin| both average 2/pi), h = 0.16 m rotor to
    opposite rotor. The cage's own drag is not counted, as in the report's two-Cobot analysis."""
    m = model or titan()
    af = m.airframe
    area = 2 / math.pi * (m.roll_h + 2 * af.drag_l) * af.drag_w
    return Cage(2, m.roll_radius, area, m.roll_offset, "pair")


def rolling_torque(v: float, c_rr: float, slope_deg: float = 0.0, model: EnergyModel | None = None,
                   cage: Cage | None = None) -> float:
    """N m the rotors must apply about the rolling axis to roll steadily at v m/s up `slope_deg`:
    from the rotational equation with no angular acceleration, the ground's reaction (which
    carries gravity along the slope and the drag) acts at the radius, plus tau_rolling =
    C_rr (r . n) R. Negative: the rotors brake a body that would speed up downhill."""
    m = model or titan()
    af = m.airframe
    c = cage or pair_cage(m)
    theta = math.radians(slope_deg)
    weight = c.cobots * af.mass * m.gravity
    drag = 0.5 * af.cd * af.rho * c.area * v * v
    return c.radius * (weight * math.sin(theta) + drag) + c_rr * weight * math.cos(theta) * c.radius


def cage_power(v: float, c_rr: float, slope_deg: float = 0.0, model: EnergyModel | None = None,
               cage: Cage | None = None) -> float:
    """W of all the rotors of a rolling cage (see `rolling_power`)."""
    m = model or titan()
    af = m.airframe
    c = cage or pair_cage(m)
    active = 2 * c.cobots  # one rotor of each opposite pair pushes: two of each Cobot's four
    f = abs(rolling_torque(v, c_rr, slope_deg, m, c)) / (active * m.arm_c)
    if f <= 0.0:
        return 0.0
    # A Cobot body's centre, `offset` out along its thrust axis, moves at v + w x offset with
    # w = v / radius: in its frame (v cos a + v offset / radius, v sin a) at roll angle a. The
    # partner's, turned over, sees the same half a turn later, so one average serves all.
    k = c.offset / c.radius
    total = 0.0
    for i in range(ROLL_SAMPLES):
        a = 2 * math.pi * (i + 0.5) / ROLL_SAMPLES
        total += af.rotor_power(f, v * math.sin(a), v * abs(math.cos(a) + k))
    return active * total / ROLL_SAMPLES


def rolling_power(v: float, c_rr: float, slope_deg: float = 0.0, model: EnergyModel | None = None) -> float:
    """W for the docked pair (all eight rotors): rolling at v m/s on ground of rolling resistance
    `c_rr` up `slope_deg`, by pure torque. Four rotors push, each tau / (4 c); the power is the
    average over a turn of what `Airframe.rotor_power` charges each, with the inflow the
    simulator takes from each body's centre velocity as the body turns."""
    return cage_power(v, c_rr, slope_deg, model, pair_cage(model))


# --- optimal speed and range -------------------------------------------------------------------
class Optimum(NamedTuple):
    speed: float  # m/s that minimises the energy per metre
    power_w: float  # rotor power at that speed, all the Cobots that travel together
    total_w: float  # with their other loads (EnergyModel.hotel_w each)
    cost_j_per_m: float
    range_m: float  # on the batteries of the Cobots that travel together


def range_m(energy_j: float, total_w: float, v: float) -> float:
    """Distance an energy lasts at a power and a speed: E / (P / v)."""
    return math.inf if total_w <= 0.0 else energy_j * v / total_w


def best_speed(power: Callable[[float], float], cobots: int, model: EnergyModel,
               speeds: tuple[float, float]) -> Optimum:
    """The speed that minimises (power(v) + cobots hotel_w) / v: a log-spaced scan (the cost
    curves are unimodal here, the scan makes sure of the basin), then a bounded Brent search
    between the scan's neighbours."""
    hotel = cobots * model.hotel_w

    def cost(v: float) -> float:
        return (power(v) + hotel) / v

    grid = np.geomspace(speeds[0], speeds[1], SPEED_SCAN)
    costs = [cost(float(v)) for v in grid]
    i = int(np.argmin(costs))
    lo, hi = float(grid[max(i - 1, 0)]), float(grid[min(i + 1, SPEED_SCAN - 1)])
    found = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-5 * lo})
    v = float(found.x) if found.fun <= costs[i] else float(grid[i])
    p = power(v)
    return Optimum(v, p, p + hotel, (p + hotel) / v, range_m(cobots * model.battery_j, p + hotel, v))


def flying_optimum(slope_deg: float = 0.0, model: EnergyModel | None = None) -> Optimum:
    """One Cobot flying on its own battery (two flying Cobots each fly this far)."""
    m = model or titan()
    return best_speed(lambda v: flying_power(v, slope_deg, m), 1, m, FLY_SPEEDS)


def rolling_optimum(c_rr: float, slope_deg: float = 0.0, model: EnergyModel | None = None,
                    cage: Cage | None = None) -> Optimum:
    """A rolling cage (the docked pair by default) on all its Cobots' batteries."""
    m = model or titan()
    c = cage or pair_cage(m)
    return best_speed(lambda v: cage_power(v, c_rr, slope_deg, m, c), c.cobots, m, ROLL_SPEEDS)


# --- sweeps ------------------------------------------------------------------------------------
def terrain_advantage(c_rrs: Iterable[float], slopes_deg: Iterable[float],
                      model: EnergyModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(rolling range - flying range, flying range), m, each at its optimal speed, one row per
    slope and one column per C_rr (the report's Fig. multi_dim). The pair rolls on both
    batteries; each flying Cobot flies on its own."""
    m = model or titan()
    c_rrs, slopes = list(c_rrs), list(slopes_deg)
    advantage = np.empty((len(slopes), len(c_rrs)))
    flying = np.empty(len(slopes))
    for j, slope in enumerate(slopes):
        flying[j] = flying_optimum(slope, m).range_m
        for i, c_rr in enumerate(c_rrs):
            advantage[j, i] = rolling_optimum(c_rr, slope, m).range_m - flying[j]
    return advantage, flying


# --- more than two Cobots ----------------------------------------------------------------------
# A platonic solid with F faces: (sides of a face, circumradius / edge, inradius / edge).
PLATONIC = {
    4: (3, math.sqrt(6) / 4, math.sqrt(6) / 12),
    6: (4, math.sqrt(3) / 2, 0.5),
    8: (3, math.sqrt(2) / 2, math.sqrt(6) / 6),
    12: (5, math.sqrt(3) * (1 + math.sqrt(5)) / 4, math.sqrt(250 + 110 * math.sqrt(5)) / 20),
}


def prism_cage(n: int, model: EnergyModel | None = None) -> Cage:
    """Lower bound: n Cobots form the faces of a regular n-gon prism, each face a Cobot's length
    (x) by its width (y, along the axis); the cage is the circumscribed cylinder, which rolls on
    its radius and shows the wind its rectangle 2 R w (cage drag). n = 2 is the docked pair's
    cylinder (R = l), with its cage."""
    m = model or titan()
    sx, sy, sz = m.size
    radius = m.roll_radius if n == 2 else sx / (2 * math.sin(math.pi / n))
    apothem = sx / (2 * math.tan(math.pi / n))
    offset = m.roll_offset if n == 2 else apothem - sz / 2
    return Cage(n, radius, 2 * radius * sy, offset, f"{n}-gon prism")


def platonic_sphere(faces: int, model: EnergyModel | None = None) -> tuple[float, float]:
    """(circumradius, inradius) m of the platonic solid whose faces each have a Cobot's footprint
    area (x y): a Cobot per face, the sphere around it the cage."""
    m = model or titan()
    sides, r_circ, r_in = PLATONIC[faces]
    edge = math.sqrt(4 * math.tan(math.pi / sides) * m.size[0] * m.size[1] / sides)
    return r_circ * edge, r_in * edge


def sphere_cage(n: int, model: EnergyModel | None = None) -> Cage:
    """Upper bound: n Cobots as the faces of a "pseudo-platonic solid" in a spherical cage whose
    radius interpolates linearly between the platonic solids of 4, 6, 8 and 12 faces (n = 3 takes
    the tetrahedron's, one face empty); drag on the sphere's disc pi R^2. Every Cobot is taken to
    push about the rolling axis with its full arm c (as on the prism), which only a Cobot whose
    face is parallel to the axis can: the optimistic side. n = 2 is the docked pair's cylinder."""
    m = model or titan()
    if n == 2:
        return replace(prism_cage(2, m), name="pair cylinder")
    faces = sorted(PLATONIC)
    spheres = [platonic_sphere(f, m) for f in faces]
    radius = float(np.interp(n, faces, [r for r, _ in spheres]))
    inradius = float(np.interp(n, faces, [r for _, r in spheres]))
    return Cage(n, radius, math.pi * radius * radius, inradius - m.size[2] / 2, f"{n}-face sphere")


class CobotCountBound(NamedTuple):
    """Max rolling range (on n batteries) over a Cobot's max flying range (on its own), per cage."""
    cobots: int
    prism: float  # the n-gon prism (the report's lower bound)
    sphere: float  # the pseudo-platonic sphere (the report's upper bound)
    prism_speed: float  # m/s, their optimal rolling speeds
    sphere_speed: float

    @property
    def lower(self) -> float:
        """The band's lower edge: the worse cage. The report has the prism always below; here the
        prism's small circumscribed cylinder beats the tetrahedron's sphere at small n."""
        return min(self.prism, self.sphere)

    @property
    def upper(self) -> float:
        return max(self.prism, self.sphere)


def cobot_count_bounds(counts: Iterable[int], c_rr: float, model: EnergyModel | None = None) -> list[CobotCountBound]:
    """The report's Fig. range_v_num_agents on flat ground, both cages for each n."""
    m = model or titan()
    flying = flying_optimum(0.0, m).range_m
    bounds = []
    for n in counts:
        if n < 2:
            raise ValueError(f"{n} Cobots: a pure torque with zero net force takes two or more")
        prism = rolling_optimum(c_rr, 0.0, m, prism_cage(n, m))
        sphere = rolling_optimum(c_rr, 0.0, m, sphere_cage(n, m))
        bounds.append(CobotCountBound(n, prism.range_m / flying, sphere.range_m / flying, prism.speed, sphere.speed))
    return bounds
