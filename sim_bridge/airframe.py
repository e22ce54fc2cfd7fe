"""Cobot airframe: the rotor, motor and drag model derived from the declared parameters.

Rotor i sits at (x_i, y_i) in the FRD body frame with spin direction d_i, numbered as in the
report's allocation matrix M (rows -c c c -c / -c -c c c / -k_tau k_tau -k_tau k_tau):
rotor 1 rear-right, 2 rear-left, 3 front-left, 4 front-right; 1 and 3 turn one way, 2 and 4 the
other. Thrust is f = k_t w^2 with k_t = C_T rho D^4 / (2 pi)^2, so it scales with Titan's air
density. The reaction torque is k_tau f, where k_tau follows from momentum theory and the
propeller efficiency: shaft power k_tau f w equals the induced power f v_h / eta_p, which gives
k_tau = sqrt(k_t / (2 rho A)) / eta_p, a constant. Each motor is a DC motor (Kv, R) driven by a
duty cycle u from the battery voltage; its speed settles where motor torque meets the
propeller's load, which is what limits the rotor speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.params import ParamStore

RPM_TO_RAD_S = 2 * math.pi / 60


@dataclass(frozen=True)
class Airframe:
    mass: float
    size: tuple[float, float, float]
    rotor_xy: tuple[tuple[float, float], ...]  # FRD
    spin: tuple[int, ...]  # reaction torque sign about body z (FRD) per unit thrust
    k_t: float
    k_tau: float
    disk_area: float
    eta: float  # eta_p * eta_m * eta_c
    kt_motor: float  # motor torque constant, N m / A (= 1 / Kv in SI)
    r_motor: float
    tau_motor: float
    cd: float
    drag_h: float
    drag_l: float
    drag_w: float
    rho: float

    @classmethod
    def from_params(cls, p: ParamStore) -> "Airframe":
        rho = p["SIM_RHO"]
        d = p["SIM_PROP_D"]
        k_t = p["SIM_PROP_CT"] * rho * d**4 / (2 * math.pi) ** 2
        disk = math.pi * (d / 2) ** 2
        k_tau = math.sqrt(k_t / (2 * rho * disk)) / p["SIM_ETA_P"]
        c = p["SIM_ARM_C"]
        return cls(
            mass=p["SIM_MASS"],
            size=(p["SIM_SIZE_X"], p["SIM_SIZE_Y"], p["SIM_SIZE_Z"]),
            rotor_xy=((-c, c), (-c, -c), (c, -c), (c, c)),
            spin=(-1, 1, -1, 1),
            k_t=k_t,
            k_tau=k_tau,
            disk_area=disk,
            eta=p["SIM_ETA_P"] * p["SIM_ETA_M"] * p["SIM_ETA_C"],
            kt_motor=1.0 / (p["SIM_MOT_KV"] * RPM_TO_RAD_S),
            r_motor=p["SIM_MOT_R"],
            tau_motor=p["SIM_MOT_TAU"],
            cd=p["SIM_CD"],
            drag_h=p["SIM_DRAG_H"],
            drag_l=p["SIM_DRAG_L"],
            drag_w=p["SIM_DRAG_W"],
            rho=rho,
        )

    def motor_speed(self, duty: float, voltage: float) -> float:
        """Steady rotor speed (rad/s) at duty cycle u: Kt (uV - Kt w) / R = k_tau k_t w^2."""
        u = min(max(duty, 0.0), 1.0)
        if u <= 0.0 or voltage <= 0.0:
            return 0.0
        a = self.k_tau * self.k_t
        b = self.kt_motor**2 / self.r_motor
        c = self.kt_motor * u * voltage / self.r_motor
        return (-b + math.sqrt(b * b + 4 * a * c)) / (2 * a)

    def max_thrust(self, voltage: float) -> float:
        """Thrust of one rotor at full duty, N."""
        w = self.motor_speed(1.0, voltage)
        return self.k_t * w * w

    def drag_area(self, sin_alpha: float, cobots: int = 1) -> float:
        """A = (h |cos a| + 2 l |sin a|) w, a = angle between the velocity and the body's x-y plane.
        A docked pair (`cobots` 2) is the report's rolling cylinder: h from a rotor to the one
        opposite it, the two Cobots' heights."""
        s = min(abs(sin_alpha), 1.0)
        return (cobots * self.drag_h * math.sqrt(1.0 - s * s) + 2 * self.drag_l * s) * self.drag_w

    def rotor_power(self, thrust: float, axial_inflow: float, edgewise: float) -> float:
        """Electrical power of one rotor, P = f (v_i + v_axial) / (eta_p eta_m eta_c).

        `axial_inflow` is the speed of the air through the disk from above (climb speed along
        the thrust axis: the report's -v_inf sin a); `edgewise` the in-plane airspeed. The induced
        velocity solves momentum theory, v_i = v_h^2 / sqrt(edgewise^2 + (axial + v_i)^2).
        """
        if thrust <= 0.0:
            return 0.0
        vh2 = thrust / (2 * self.rho * self.disk_area)
        vi = math.sqrt(vh2)
        for _ in range(4):  # fixed point, converges in a few steps for non-descending flight
            vi = vh2 / math.sqrt(edgewise * edgewise + (axial_inflow + vi) ** 2 + 1e-12)
        return max(0.0, thrust * (vi + axial_inflow) / self.eta)


def heater_power(p: ParamStore) -> float:
    """Heater power holding the interior temperature, from Fourier's law on a hollow sphere:
    Q = 4 pi k r1 r2 (T1 - T2) / (r2 - r1), divided by the heater efficiency."""
    r1 = p["SIM_INS_R1"]
    r2 = r1 + p["SIM_INS_THICK"]
    q = 4 * math.pi * p["SIM_INS_K"] * r1 * r2 * (p["SIM_T_INSIDE"] - p["SIM_T_SURF"]) / (r2 - r1)
    return max(0.0, q) / p["SIM_HEATER_EFF"]


def electronics_power(p: ParamStore) -> float:
    """Constant electrical loads of a Cobot (baseline power budget), all dissipated inside it."""
    loads = ("SIM_P_THERMOC", "SIM_P_RADMON", "SIM_P_AUTOPIL", "SIM_P_COMPUTER", "SIM_P_CAMERAS", "SIM_P_RADIO")
    return sum(p[name] for name in loads)


def avionics_power(p: ParamStore) -> float:
    """The report's budget: the constant loads plus the heater sized to hold the interior (the
    simulated Cobot's heater is its thermostat's, `sim_bridge.vehicle`)."""
    return electronics_power(p) + heater_power(p)
