"""Position and velocity control (PX4 PositionControl), NED.

Position P -> velocity setpoint (limited) -> velocity PID -> acceleration setpoint -> thrust
vector: the thrust direction tilts toward the horizontal acceleration (limited by the max tilt)
and the collective thrust scales the hover thrust by the vertical acceleration, both on the
local gravity (Titan's 1.352 m/s^2, not Earth's). NaN in a position setpoint axis means "velocity
control on that axis", as in PX4's trajectory setpoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.core.rotation import Quat, Vec, cross, normalize, q_from_axes

NAN = float("nan")


@dataclass
class PositionGains:
    pos_p: Vec
    vel_p: Vec
    vel_i: Vec
    vel_d: Vec
    vel_max_xy: float
    vel_max_up: float
    vel_max_down: float
    tilt_max: float  # rad
    hover_thrust: float
    thr_min: float
    thr_max: float
    gravity: float


# The dataclasses built every step spell out their __init__: compiled with mypyc, the one a dataclass
# generates runs interpreted (0.33 us a call, this 0.04).
@dataclass
class PositionOutput:
    q_sp: Quat
    thrust: float  # normalized collective thrust
    vel_sp: Vec
    acc_sp: Vec

    def __init__(self, q_sp: Quat, thrust: float, vel_sp: Vec, acc_sp: Vec) -> None:
        self.q_sp = q_sp
        self.thrust = thrust
        self.vel_sp = vel_sp
        self.acc_sp = acc_sp


def position_gains(p: ParamStore) -> PositionGains:
    return PositionGains(
        pos_p=(p["MPC_XY_P"], p["MPC_XY_P"], p["MPC_Z_P"]),
        vel_p=(p["MPC_XY_VEL_P_ACC"], p["MPC_XY_VEL_P_ACC"], p["MPC_Z_VEL_P_ACC"]),
        vel_i=(p["MPC_XY_VEL_I_ACC"], p["MPC_XY_VEL_I_ACC"], p["MPC_Z_VEL_I_ACC"]),
        vel_d=(p["MPC_XY_VEL_D_ACC"], p["MPC_XY_VEL_D_ACC"], p["MPC_Z_VEL_D_ACC"]),
        vel_max_xy=p["MPC_XY_VEL_MAX"], vel_max_up=p["MPC_Z_VEL_MAX_UP"], vel_max_down=p["MPC_Z_VEL_MAX_DN"],
        tilt_max=math.radians(p["MPC_TILTMAX_AIR"]), hover_thrust=p["MPC_THR_HOVER"],
        thr_min=p["MPC_THR_MIN"], thr_max=p["MPC_THR_MAX"], gravity=p["SS_GRAVITY"],
    )


class PositionController:
    def __init__(self, gains: PositionGains):
        self.g = gains
        self.vel_int = [0.0, 0.0, 0.0]
        self._prev_vel: Vec | None = None
        self._vel_dot = [0.0, 0.0, 0.0]

    def reset(self) -> None:
        self.vel_int = [0.0, 0.0, 0.0]
        self._prev_vel = None
        self._vel_dot = [0.0, 0.0, 0.0]

    def update(self, pos: Vec, vel: Vec, pos_sp: Vec, vel_ff: Vec, yaw_sp: float, dt: float,
               acc_ff: Vec = (NAN, NAN, NAN)) -> PositionOutput:
        """An axis with NaN position and NaN velocity is acceleration-controlled by `acc_ff`
        (PX4's ALTCTL horizontal axes); elsewhere `acc_ff` adds to the velocity PID's output."""
        g = self.g
        # lists of the tuples the loops index by axis: compiled, a tuple indexed by a variable is
        # boxed into a new Python tuple at every access
        pos_l, vel_l, pos_sp_l, vel_ff_l, acc_ff_l = list(pos), list(vel), list(pos_sp), list(vel_ff), list(acc_ff)
        pos_p, vel_p, vel_i, vel_d = list(g.pos_p), list(g.vel_p), list(g.vel_i), list(g.vel_d)
        vel_sp = [0.0, 0.0, 0.0]
        acc_only = [math.isnan(pos_sp_l[k]) and math.isnan(vel_ff_l[k]) and not math.isnan(acc_ff_l[k]) for k in range(3)]
        for k in range(3):
            ff = vel_ff_l[k] if not math.isnan(vel_ff_l[k]) else 0.0
            if acc_only[k]:
                vel_sp[k] = vel_l[k]  # no velocity error: the acceleration setpoint rules this axis
            elif math.isnan(pos_sp_l[k]):
                vel_sp[k] = ff
            else:
                vel_sp[k] = ff + pos_p[k] * (pos_sp_l[k] - pos_l[k])
        # limits: horizontal norm, vertical asymmetric (NED: negative is up)
        hor = math.hypot(vel_sp[0], vel_sp[1])
        if hor > g.vel_max_xy:
            vel_sp[0] *= g.vel_max_xy / hor
            vel_sp[1] *= g.vel_max_xy / hor
        vel_sp[2] = min(max(vel_sp[2], -g.vel_max_up), g.vel_max_down)

        prev_l = list(self._prev_vel) if self._prev_vel is not None else vel_l
        alpha = min(dt / 0.05, 1.0)  # 20 Hz low-pass on the velocity derivative
        for k in range(3):
            self._vel_dot[k] += alpha * ((vel_l[k] - prev_l[k]) / dt - self._vel_dot[k])
        self._prev_vel = vel

        acc = [0.0, 0.0, 0.0]
        for k in range(3):
            ff = 0.0 if math.isnan(acc_ff_l[k]) else acc_ff_l[k]
            if acc_only[k]:
                acc[k] = ff
                continue
            e = vel_sp[k] - vel_l[k]
            acc[k] = vel_p[k] * e + self.vel_int[k] - vel_d[k] * self._vel_dot[k] + ff

        body_z, thrust = self._thrust_from_acc(acc)
        # integrate with anti-windup: stop the vertical integrator while the thrust saturates
        saturated = thrust >= g.thr_max - 1e-9 or thrust <= g.thr_min + 1e-9
        for k in range(3):
            if acc_only[k]:
                self.vel_int[k] = 0.0
                continue
            e = vel_sp[k] - vel_l[k]
            if k == 2 and saturated and (e * self.vel_int[k] > 0 or thrust >= g.thr_max - 1e-9):
                continue
            self.vel_int[k] += vel_i[k] * e * dt
            self.vel_int[k] = min(max(self.vel_int[k], -g.gravity), g.gravity)
        q_sp = attitude_from_thrust(body_z, yaw_sp)
        return PositionOutput(q_sp, thrust, (vel_sp[0], vel_sp[1], vel_sp[2]), (acc[0], acc[1], acc[2]))

    def _thrust_from_acc(self, acc: list[float]) -> tuple[Vec, float]:
        """Body z axis (NED; it points down through the base, opposite the thrust) and the
        collective thrust that give the acceleration `acc`."""
        g = self.g
        bz = normalize((-acc[0], -acc[1], g.gravity))
        if bz[2] < math.cos(g.tilt_max):  # limit the tilt against the vertical
            hor = math.hypot(bz[0], bz[1])
            s = math.sin(g.tilt_max) / hor if hor > 1e-9 else 0.0
            bz = (bz[0] * s, bz[1] * s, math.cos(g.tilt_max))
        collective = (g.gravity - acc[2]) * g.hover_thrust / g.gravity
        collective /= max(bz[2], 1e-3)
        return bz, min(max(collective, g.thr_min), g.thr_max)


def attitude_from_thrust(body_z: Vec, yaw: float) -> Quat:
    """PX4 bodyzToAttitude: the attitude whose z axis is `body_z` and whose heading is `yaw`."""
    y_c = (-math.sin(yaw), math.cos(yaw), 0.0)
    x = cross(y_c, body_z)
    if body_z[2] < 0:
        x = (-x[0], -x[1], -x[2])
    if abs(body_z[2]) < 1e-6:
        x = (0.0, 0.0, 1.0)
    x = normalize(x)
    y = cross(body_z, x)
    return q_from_axes(x, y, body_z)


PARAMS: list[ParamSpec] = [
    fparam("MPC_XY_P", 0.95, 0.0, 5.0, "1/s", "Horizontal position P gain (PX4 default)"),
    fparam("MPC_Z_P", 1.0, 0.0, 5.0, "1/s", "Vertical position P gain (PX4 default)"),
    # Titan's low gravity limits horizontal acceleration to g tan(tilt): gains scaled down.
    fparam("MPC_XY_VEL_P_ACC", 0.9, 0.0, 10.0, "1/s", "Horizontal velocity P gain (acceleration per velocity error)"),
    fparam("MPC_XY_VEL_I_ACC", 0.2, 0.0, 10.0, "1/s^2", "Horizontal velocity I gain"),
    fparam("MPC_XY_VEL_D_ACC", 0.1, 0.0, 2.0, "", "Horizontal velocity D gain"),
    fparam("MPC_Z_VEL_P_ACC", 2.0, 0.0, 15.0, "1/s", "Vertical velocity P gain"),
    fparam("MPC_Z_VEL_I_ACC", 1.0, 0.0, 10.0, "1/s^2", "Vertical velocity I gain"),
    fparam("MPC_Z_VEL_D_ACC", 0.0, 0.0, 2.0, "", "Vertical velocity D gain"),
    fparam("MPC_XY_VEL_MAX", 3.0, 0.0, 20.0, "m/s", "Max horizontal velocity"),
    fparam("MPC_XY_CRUISE", 1.7, 0.0, 20.0, "m/s", "Cruise speed of auto modes (report's optimal 1.7 m/s)"),
    fparam("MPC_Z_VEL_MAX_UP", 2.0, 0.1, 8.0, "m/s", "Max climb rate"),
    fparam("MPC_Z_VEL_MAX_DN", 1.0, 0.1, 4.0, "m/s", "Max descent rate"),
    fparam("MPC_ACC_HOR", 0.8, 0.1, 10.0, "m/s^2", "Horizontal acceleration of auto setpoints"),
    fparam("MPC_ACC_UP_MAX", 1.5, 0.1, 10.0, "m/s^2", "Max upward acceleration of auto setpoints"),
    fparam("MPC_ACC_DOWN_MAX", 0.8, 0.1, 10.0, "m/s^2", "Max downward acceleration of auto setpoints"),
    fparam("MPC_TILTMAX_AIR", 35.0, 5.0, 89.0, "deg", "Max tilt in the air"),
    fparam("MPC_THR_HOVER", 0.0068, 0.0001, 0.8, "", "Normalized collective thrust at hover (baseline Cobot on Titan, full battery)"),
    fparam("MPC_THR_MIN", 0.0005, 0.0, 0.5, "", "Min collective thrust in the air"),
    fparam("MPC_THR_MAX", 0.5, 0.0, 1.0, "", "Max collective thrust"),
    fparam("MPC_TKO_SPEED", 1.0, 0.1, 5.0, "m/s", "Takeoff climb rate"),
    fparam("MPC_LAND_SPEED", 0.5, 0.1, 5.0, "m/s", "Landing descent rate"),
    fparam("MPC_LAND_ALT1", 5.0, 0.0, 122.0, "m", "Below this height, descend at MPC_LAND_SPEED"),
    fparam("SS_GRAVITY", 1.352, 0.1, 30.0, "m/s^2", "Local gravity the controllers assume (Titan)"),
]
