"""A Cobot's heat: a lumped two-node model inside the report's aerogel shell.

The report ("Thermal insulation analysis") treats the cavity as a hollow sphere of aerogel,
inner radius r1, thickness r2 - r1, and sizes the heater by Fourier's law,
Q = 4 pi k r1 r2 (T1 - T2) / (r2 - r1), assuming the inside perfectly conductive. Here the inside
has two nodes, so that the battery, the part the cold stops first, has its own temperature:

- the electronics cavity (avionics, frame, the shell's inner surface; heat capacity
  SIM_TH_C_ELEC) takes the avionics' dissipation, the heater's heat, and loses heat through the
  shell to Titan's air (SIM_T_SURF) by the conductance G = 4 pi k r1 r2 / (r2 - r1) of the same
  parameters `airframe.heater_power` uses, so the steady loss is the Fourier formula exactly;
- the battery (SIM_TH_C_BAT) takes its own I^2 R losses and exchanges heat with the cavity
  through SIM_TH_G_BAT;
- docked in a Home-base bay, the cavity also exchanges heat with the bay through the bay's heat
  path SIM_TH_G_BAY ("charging bays ... power and heat transfer").

The heater sits in the cavity, where the report sizes it. Of its electrical power the report's
95 % (SIM_HEATER_EFF) reaches the inside; the rest is booked as `heater_loss` and leaves the
model, as `heater_power` sizes it (were the driver inside the shell it would warm it too: the
heater is sized 5 % large, on the safe side).

Integration: the inputs are held over a step, so the linear system C dT/dt = f - K T has an
exact solution. In the eigenbasis of the symmetric C^-1/2 K C^-1/2 (one 2 x 2 rotation, fixed
per configuration, docked or not) each mode w obeys dw/dt = g - lam w, and
w(dt) = e^(-lam dt) w + dt phi1(-lam dt) g with phi1(z) = (e^z - 1)/z. It is exact at any dt:
the simulator's 0.004 s, or an hour in one step with the mean powers of that hour, and the
temperatures never overshoot (e^(-A dt) of the conductance network is non-negative). The heat
through the shell and the bay path uses the exact integral of the temperature over the step
(phi2), so the energy books balance to rounding at every step; temperatures enter as rises
above Titan's air, so that a long step that lands on equilibrium loses no digits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.params import ParamStore, fparam

PARAMS = [
    # Declared: the report gives no heat capacities. The cavity holds the baseline table's
    # avionics (about 250 g) and frame (250 g) at about 900 J/(kg K) (aluminium, circuit boards).
    fparam("SIM_TH_C_ELEC", 450.0, 1.0, 100000.0, "J/K", "Heat capacity of the electronics cavity inside the shell"),
    # The baseline table's 100 g battery at about 1000 J/(kg K) (Li-ion cells).
    fparam("SIM_TH_C_BAT", 100.0, 1.0, 100000.0, "J/K", "Heat capacity of the battery"),
    # Declared: the pack on the frame through 0.005 m^2 of 2 mm gap filler at 0.2 W/(m K).
    fparam("SIM_TH_G_BAT", 0.5, 0.0, 100.0, "W/K", "Conductance between the battery and the electronics cavity"),
    # Declared: a metal path of about 1 cm^2 and 2 cm through the docking face (aluminium, 200 W/(m K)).
    fparam("SIM_TH_G_BAY", 1.0, 0.0, 100.0, "W/K", "Conductance of a bay's heat path to a docked Cobot"),
]

_PHI2_SERIES = 1e-3  # below this |z| the series of phi2 is exact to rounding, the closed form is not


def shell_conductance(k: float, r1: float, thickness: float) -> float:
    """Conductance of a hollow sphere of conductivity k, Fourier's law: 4 pi k r1 r2 / (r2 - r1)."""
    r2 = r1 + thickness
    return 4 * math.pi * k * r1 * r2 / (r2 - r1)


@dataclass(frozen=True)
class ThermalSpec:
    c_elec: float  # J/K
    c_bat: float  # J/K
    g_shell: float  # W/K, cavity to outside
    g_bat: float  # W/K, battery to cavity
    g_bay: float  # W/K, cavity to a bay, docked
    heater_eff: float
    t_outside: float  # K
    t_inside: float  # K, the interior the heater is sized to keep, and a Cobot's start

    @classmethod
    def from_params(cls, p: ParamStore) -> "ThermalSpec":
        return cls(
            c_elec=p["SIM_TH_C_ELEC"],
            c_bat=p["SIM_TH_C_BAT"],
            g_shell=shell_conductance(p["SIM_INS_K"], p["SIM_INS_R1"], p["SIM_INS_THICK"]),
            g_bat=p["SIM_TH_G_BAT"],
            g_bay=p["SIM_TH_G_BAY"],
            heater_eff=p["SIM_HEATER_EFF"],
            t_outside=p["SIM_T_SURF"],
            t_inside=p["SIM_T_INSIDE"],
        )


@dataclass
class ThermalBooks:
    """Cumulative heat, J. In: electronics + battery + heater + bay_in; out: stored + shell."""

    electronics: float = 0.0
    battery: float = 0.0  # the battery's I^2 R
    heater: float = 0.0  # the heater's heat inside (efficiency x electrical)
    heater_loss: float = 0.0  # the rest of the heater's electrical energy, not inside
    bay_in: float = 0.0  # from the bay through its heat path (negative if the Cobot warmed the bay)
    stored: float = 0.0  # sum of C dT
    shell: float = 0.0  # through the insulation to Titan's air

    @property
    def residual(self) -> float:
        """Heat in less heat stored and lost: zero but for rounding."""
        return self.electronics + self.battery + self.heater + self.bay_in - self.stored - self.shell


@dataclass(frozen=True)
class _Modes:
    """C^-1/2 K C^-1/2 = R diag(lam1, lam2) R^T, R the rotation by an angle of cosine c, sine s."""

    lam1: float
    lam2: float
    c: float
    s: float


def _modes(a: float, b: float, d: float) -> _Modes:
    """Eigen-decomposition of the symmetric [[a, b], [b, d]] by one Jacobi rotation."""
    theta = 0.5 * math.atan2(2 * b, a - d)
    c, s = math.cos(theta), math.sin(theta)
    return _Modes(a * c * c + 2 * b * c * s + d * s * s, a * s * s - 2 * b * c * s + d * c * c, c, s)


def _phi1(z: float) -> float:
    """(e^z - 1) / z: the exact step of a mode of rate -z per unit time."""
    return 1.0 if z == 0.0 else math.expm1(z) / z


def _phi2(z: float) -> float:
    """(e^z - 1 - z) / z^2: the same for the integral over the step."""
    if abs(z) < _PHI2_SERIES:
        return 0.5 + z * (1 / 6 + z * (1 / 24 + z / 120))
    return (math.expm1(z) - z) / (z * z)


def _mode_step(lam: float, dt: float, w: float, g: float) -> tuple[float, float]:
    """One mode, dw/dt = g - lam w, over dt exactly: its change and its integral. Written in w
    and g apart, neither cancels: what an hour's step to equilibrium loses stays exact."""
    z = -lam * dt
    p1 = dt * _phi1(z)
    return math.expm1(z) * w + p1 * g, p1 * w + dt * dt * _phi2(z) * g


class CobotThermal:
    """The two temperatures (K) of one Cobot and its heat books."""

    def __init__(self, spec: ThermalSpec, t_initial: float | None = None):
        self.spec = spec
        t0 = spec.t_inside if t_initial is None else t_initial  # pre-heated in the lander (report)
        self.t_elec = t0
        self.t_bat = t0
        self.books = ThermalBooks()
        self._sqrt_c = (math.sqrt(spec.c_elec), math.sqrt(spec.c_bat))
        self._free = self._decompose(0.0)
        self._docked = self._decompose(spec.g_bay)

    def _decompose(self, g_bay: float) -> _Modes:
        """The modes of the network with a bay conductance g_bay, fixed per configuration."""
        s = self.spec
        return _modes(
            (s.g_shell + s.g_bat + g_bay) / s.c_elec,
            -s.g_bat / (self._sqrt_c[0] * self._sqrt_c[1]),
            s.g_bat / s.c_bat,
        )

    def step(
        self, dt: float, electronics_w: float, battery_w: float, heater_w: float, bay_temp: float | None = None
    ) -> None:
        """Advance dt seconds with the powers held: the avionics' dissipation, the battery's I^2 R,
        the heater's electrical power; docked in a bay at `bay_temp` (K), or not (None)."""
        if not dt > 0.0:
            raise ValueError(f"thermal step dt {dt} s must be positive")
        if min(electronics_w, battery_w, heater_w) < 0.0:
            raise ValueError(f"thermal inputs must not be negative: {electronics_w}, {battery_w}, {heater_w} W")
        s = self.spec
        g_bay = 0.0 if bay_temp is None else s.g_bay
        bay_rise = 0.0 if bay_temp is None else bay_temp - s.t_outside
        heat = s.heater_eff * heater_w
        modes = self._free if bay_temp is None else self._docked
        de, db, ie = self._propagate(
            modes, dt, self.t_elec - s.t_outside, self.t_bat - s.t_outside, electronics_w + heat + g_bay * bay_rise, battery_w
        )
        self.t_elec += de
        self.t_bat += db
        b = self.books
        b.electronics += electronics_w * dt
        b.battery += battery_w * dt
        b.heater += heat * dt
        b.heater_loss += (heater_w - heat) * dt
        b.stored += s.c_elec * de + s.c_bat * db
        b.shell += s.g_shell * ie
        b.bay_in += g_bay * (bay_rise * dt - ie)

    def _propagate(
        self, m: _Modes, dt: float, rise_e: float, rise_b: float, src_e: float, src_b: float
    ) -> tuple[float, float, float]:
        """The exact change over dt of both temperatures, and the integral over dt of the cavity's
        rise above the outside (K s), from their rises above the outside at the start and the heat
        sources (W, the bay's pull on the cavity included), in the scaled modes w = R^T C^1/2 rise."""
        se, sb = self._sqrt_c
        w1, w2 = m.c * se * rise_e + m.s * sb * rise_b, m.c * sb * rise_b - m.s * se * rise_e
        g1, g2 = m.c * src_e / se + m.s * src_b / sb, m.c * src_b / sb - m.s * src_e / se
        d1, i1 = _mode_step(m.lam1, dt, w1, g1)
        d2, i2 = _mode_step(m.lam2, dt, w2, g2)
        return (m.c * d1 - m.s * d2) / se, (m.s * d1 + m.c * d2) / sb, (m.c * i1 - m.s * i2) / se
