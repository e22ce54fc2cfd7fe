"""Manual control: the pilot's sticks and the setpoints of the manual flight modes, as PX4 makes them.

Sticks arrive as MAVLink MANUAL_CONTROL and are decoded as PX4's mavlink_receiver does (x pitch,
y roll, z throttle 0..1000, r yaw, each /1000). `ManualInput` keeps the latest sticks; they are
fresh for COM_RC_LOSS_T, which is the commander's "manual control" condition.

`ManualFlight` turns sticks into the setpoint each mode flies (NED, heading frame = the held or
current yaw):

- POSCTL (FlightTaskManualPosition): `PositionSetpoint`, sticks -> horizontal velocity up to
  MPC_VEL_MANUAL, vertical as ALTCTL; an axis whose stick is centred holds its position once
  the vehicle has slowed below MPC_HOLD_MAX_XY / MPC_HOLD_MAX_Z.
- ALTCTL (FlightTaskManualAltitude): `PositionSetpoint` with NaN horizontal position and
  velocity and a horizontal acceleration g tan(MPC_MAN_TILT_MAX) per unit stick; throttle ->
  climb rate around mid-stick, altitude held when centred.
- STABILIZED and MANUAL (mc_att_control; PX4 flies MANUAL like STABILIZED on a multicopter):
  `AttitudeSetpoint`, tilt up to MPC_MAN_TILT_MAX, heading integrated from the yaw stick.
- ACRO (mc_rate_control): `RateSetpoint` up to MC_ACRO_*_MAX with expo and super-expo.

Throttle in STABILIZED, MANUAL and ACRO goes through MPC_THR_CURVE, by default rescaled so that
mid-stick is MPC_THR_HOVER: the Cobot hovers at 0.7 % thrust, where a linear stick is useless.
The tilt stick scales by SS_GRAVITY (PX4: Earth's g), so full stick tilts MPC_MAN_TILT_MAX here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.params import ParamSpec, ParamStore, fparam, iparam
from fsw.core.rotation import IDENTITY, Quat, q_from_euler, q_mul, wrap_pi
from fsw.cobot.topics import NAN3, AttitudeSetpoint, NavState, PositionSetpoint, RateSetpoint, VehicleState

NAN = float("nan")
EPS = 1.1920929e-07  # PX4's FLT_EPSILON: "the stick is centred"
STICK_MAX = 1000  # MANUAL_CONTROL full deflection
INT16_MAX = 32767  # MANUAL_CONTROL: this axis is invalid or unused
YAW_RESET_THROTTLE = 0.05  # below this throttle STABILIZED re-aligns its heading (PX4: throttle < -0.9 of [-1, 1])


@dataclass(frozen=True, slots=True)
class Sticks:
    """Pilot input: roll right, pitch forward, yaw right positive in [-1, 1]; throttle 0 (down) .. 1 (up)."""
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    throttle: float = 0.5


def sticks_from_manual_control(x: int, y: int, z: int, r: int) -> Sticks:
    """Decode MANUAL_CONTROL as PX4 does (MAVSDK sends z = throttle 0..1 x 1000). Out-of-range
    values are clamped; an INT16_MAX axis reads as centred, which is what PX4 leaves it at."""
    return Sticks(roll=_axis(y, -STICK_MAX, 0.0), pitch=_axis(x, -STICK_MAX, 0.0), yaw=_axis(r, -STICK_MAX, 0.0),
                  throttle=_axis(z, 0, 0.5))


def _axis(raw: int, lowest: int, centred: float) -> float:
    if raw == INT16_MAX:
        return centred
    return min(max(raw, lowest), STICK_MAX) / STICK_MAX


class ManualInput:
    """The latest sticks and their sim time: fresh for COM_RC_LOSS_T, then manual control is lost."""

    def __init__(self, params: ParamStore):
        self.p = params
        self.sticks: Sticks | None = None
        self.time_usec: int | None = None

    def update(self, sticks: Sticks, now_usec: int) -> None:
        self.sticks = sticks
        self.time_usec = now_usec

    def fresh(self, now_usec: int) -> bool:
        """PX4's ManualControlSelector: valid until the sample is older than the timeout."""
        return self.time_usec is not None and now_usec - self.time_usec <= self.p["COM_RC_LOSS_T"] * 1e6


# Stick shaping, as PX4's mathlib (src/lib/mathlib/math/Functions.hpp)

def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def expo(x: float, e: float) -> float:
    """Blend of linear and cubic: gentle near centre, still full at full deflection."""
    x = _clamp(x, -1.0, 1.0)
    return (1.0 - e) * x + e * x * x * x


def superexpo(x: float, e: float, g: float) -> float:
    """Expo sharpened further toward the end of the travel (ACRO)."""
    x = _clamp(x, -1.0, 1.0)
    g = _clamp(g, 0.0, 0.99)
    return expo(x, e) * (1.0 - g) / (1.0 - abs(x) * g)


def deadzone(x: float, dz: float) -> float:
    """Zero within +-dz, then linear and continuous up to +-1, so a resting stick is exactly centred."""
    x = _clamp(x, -1.0, 1.0)
    dz = _clamp(dz, 0.0, 0.99)
    if abs(x) <= dz:
        return 0.0
    return (x - math.copysign(dz, x)) / (1.0 - dz)


def expo_deadzone(x: float, e: float, dz: float) -> float:
    return expo(deadzone(x, dz), e)


def _limit_unit(x: float, y: float) -> tuple[float, float]:
    """A square gimbal's corner would exceed full deflection: limit the stick vector to the unit circle."""
    n = math.hypot(x, y)
    return (x / n, y / n) if n > 1.0 else (x, y)


def _rotate(v: tuple[float, float], yaw: float) -> tuple[float, float]:
    """Heading frame (forward, right) to NED (north, east)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def _q_from_rotation_vector(x: float, y: float) -> Quat:
    """Quaternion of the rotation by angle |(x, y)| about the horizontal axis (x, y) (PX4 AxisAnglef)."""
    angle = math.hypot(x, y)
    if angle < 1e-12:
        return IDENTITY
    s = math.sin(angle / 2) / angle
    return (math.cos(angle / 2), x * s, y * s, 0.0)


class ManualFlight:
    """Setpoints of the manual modes, and the position and heading locks they keep between steps."""

    def __init__(self, params: ParamStore):
        self.p = params
        self.lock: list[float] = [NAN, NAN, NAN]  # held NED position per axis, NaN: not held
        self.yaw_lock = NAN  # held heading of POSCTL and ALTCTL, NaN: turning
        self.yaw_sp = NAN  # heading of STABILIZED and MANUAL, integrated from the yaw stick

    def enter(self, mode: NavState, state: VehicleState) -> None:
        """PX4's activate(): hold the altitude (and in POSCTL the position) where the mode starts;
        the first step locks the heading."""
        x, y, z = state.pos
        self.lock = [x, y, z] if mode is NavState.POSCTL else [NAN, NAN, z]
        self.yaw_lock = NAN
        self.yaw_sp = state.yaw

    def update(self, mode: NavState, sticks: Sticks, state: VehicleState,
               dt: float) -> PositionSetpoint | AttitudeSetpoint | RateSetpoint:
        if mode is NavState.POSCTL:
            return self._position(sticks, state)
        if mode is NavState.ALTCTL:
            return self._altitude(sticks, state)
        if mode in (NavState.STABILIZED, NavState.MANUAL):
            return self._stabilized(sticks, state, dt)
        if mode is NavState.ACRO:
            return self._acro(sticks)
        raise ValueError(f"{mode} is not a manual mode")

    def _position(self, s: Sticks, state: VehicleState) -> PositionSetpoint:
        """FlightTaskManualPosition: velocity in the heading frame, held position when centred."""
        p = self.p
        yaw_rate, yaw = self._heading(s, state)
        e, dz = p["MPC_XY_MAN_EXPO"], p["MPC_HOLD_DZ"]
        fwd, right = _limit_unit(expo_deadzone(s.pitch, e, dz), expo_deadzone(s.roll, e, dz))
        vx, vy = _rotate((fwd * p["MPC_VEL_MANUAL"], right * p["MPC_VEL_MANUAL"]), self._frame(state))
        vz = self._climb_rate(s)
        self._hold((0, 1), math.hypot(vx, vy), math.hypot(state.vel[0], state.vel[1]), p["MPC_HOLD_MAX_XY"], state)
        self._hold((2,), abs(vz), abs(state.vel[2]), p["MPC_HOLD_MAX_Z"], state)
        return PositionSetpoint(tuple(self.lock), (vx, vy, vz), yaw, NAN3, yaw_rate)

    def _altitude(self, s: Sticks, state: VehicleState) -> PositionSetpoint:
        """FlightTaskManualAltitude: tilt sticks as horizontal acceleration, climb rate from throttle."""
        p = self.p
        yaw_rate, yaw = self._heading(s, state)
        scale = p["SS_GRAVITY"] * math.tan(math.radians(p["MPC_MAN_TILT_MAX"]))
        fwd, right = _limit_unit(s.pitch, s.roll)
        ax, ay = _rotate((fwd * scale, right * scale), self._frame(state))
        vz = self._climb_rate(s)
        self._hold((2,), abs(vz), abs(state.vel[2]), p["MPC_HOLD_MAX_Z"], state)
        return PositionSetpoint((NAN, NAN, self.lock[2]), (NAN, NAN, vz), yaw, (ax, ay, NAN), yaw_rate)

    def _stabilized(self, s: Sticks, state: VehicleState, dt: float) -> AttitudeSetpoint:
        """mc_att_control's manual attitude: tilt toward the stick, heading integrated from the yaw rate."""
        yaw_rate = self._yaw_rate(s)
        if math.isnan(self.yaw_sp) or s.throttle < YAW_RESET_THROTTLE:
            self.yaw_sp = state.yaw  # on the ground no heading error builds up
        else:
            self.yaw_sp = wrap_pi(self.yaw_sp + yaw_rate * dt)
        q = q_mul(q_from_euler(0.0, 0.0, self.yaw_sp), self._tilt(s))
        return AttitudeSetpoint(q, self._thrust(s.throttle), yaw_rate)

    def _acro(self, s: Sticks) -> RateSetpoint:
        """mc_rate_control's ACRO: body rates from the sticks (pitch forward is a nose-down rate)."""
        p = self.p
        e, g = p["MC_ACRO_EXPO"], p["MC_ACRO_SUPEXPO"]
        rates = (math.radians(p["MC_ACRO_R_MAX"]) * superexpo(s.roll, e, g),
                 math.radians(p["MC_ACRO_P_MAX"]) * superexpo(-s.pitch, e, g),
                 math.radians(p["MC_ACRO_Y_MAX"]) * superexpo(s.yaw, p["MC_ACRO_EXPO_Y"], p["MC_ACRO_SUPEXPOY"]))
        return RateSetpoint(rates, self._thrust(s.throttle))

    def _yaw_rate(self, s: Sticks) -> float:
        p = self.p
        return math.radians(p["MPC_MAN_Y_MAX"]) * expo_deadzone(s.yaw, p["MPC_YAW_EXPO"], p["MPC_HOLD_DZ"])

    def _heading(self, s: Sticks, state: VehicleState) -> tuple[float, float]:
        """StickYaw: (yaw rate, held heading); the heading is held (not NaN) while the stick is centred."""
        yaw_rate = self._yaw_rate(s)
        if abs(yaw_rate) > EPS:
            self.yaw_lock = NAN
        elif math.isnan(self.yaw_lock):
            self.yaw_lock = state.yaw
        return yaw_rate, self.yaw_lock

    def _frame(self, state: VehicleState) -> float:
        """The heading the sticks are read in: the held one, else the current one."""
        return state.yaw if math.isnan(self.yaw_lock) else self.yaw_lock

    def _climb_rate(self, s: Sticks) -> float:
        """NED vertical velocity: throttle above mid-stick climbs up to MPC_Z_VEL_MAX_UP."""
        p = self.p
        down = 2.0 * (0.5 - s.throttle)
        v_max = p["MPC_Z_VEL_MAX_DN"] if down > 0 else p["MPC_Z_VEL_MAX_UP"]
        return v_max * expo_deadzone(down, p["MPC_Z_MAN_EXPO"], p["MPC_HOLD_DZ"])

    def _hold(self, axes: tuple[int, ...], commanded: float, speed: float, hold_max: float,
              state: VehicleState) -> None:
        """PX4's position/altitude lock: release while commanded, lock once centred and slowed."""
        if commanded >= EPS:
            for k in axes:
                self.lock[k] = NAN
        elif math.isnan(self.lock[axes[0]]) and (hold_max < EPS or speed < hold_max):
            for k in axes:
                self.lock[k] = state.pos[k]

    def _tilt(self, s: Sticks) -> Quat:
        """Tilt toward where the stick points, its norm limited to MPC_MAN_TILT_MAX."""
        t_max = math.radians(self.p["MPC_MAN_TILT_MAX"])
        x, y = s.roll * t_max, -s.pitch * t_max
        n = math.hypot(x, y)
        if n > t_max:
            x, y = x * t_max / n, y * t_max / n
        return _q_from_rotation_vector(x, y)

    def _thrust(self, throttle: float) -> float:
        """MPC_THR_CURVE: 0 and 2 put MPC_THR_HOVER at mid-stick (no hover thrust estimator here,
        so both use the parameter), 1 maps the stick linearly from MPC_MANTHR_MIN to MPC_THR_MAX."""
        p = self.p
        t = _clamp(throttle, 0.0, 1.0)
        lo, hover, hi = p["MPC_MANTHR_MIN"], p["MPC_THR_HOVER"], p["MPC_THR_MAX"]
        if p["MPC_THR_CURVE"] == 1:
            return lo + t * (hi - lo)
        if t < 0.5:
            return lo + (hover - lo) * 2.0 * t
        return hover + (hi - hover) * 2.0 * (t - 0.5)


PARAMS: list[ParamSpec] = [
    # Manual control (PX4 manual_control, flight tasks, mc_att_control, mc_rate_control)
    fparam("COM_RC_LOSS_T", 0.5, 0.0, 35.0, "s", "Manual control is lost this long after the last stick input"),
    # Titan: PX4's 10 m/s is three times the Cobot's MPC_XY_VEL_MAX, and g tan(35 deg) is 0.95 m/s^2.
    fparam("MPC_VEL_MANUAL", 3.0, 0.5, 20.0, "m/s", "Position mode: horizontal speed at full stick (Cobot default)"),
    fparam("MPC_HOLD_DZ", 0.1, 0.0, 1.0, "", "Stick deadzone of the piloted modes (and position hold)"),
    fparam("MPC_XY_MAN_EXPO", 0.6, 0.0, 1.0, "", "Position mode: horizontal stick expo (0 linear, 1 cubic)"),
    fparam("MPC_Z_MAN_EXPO", 0.6, 0.0, 1.0, "", "Altitude and position modes: throttle stick expo"),
    fparam("MPC_YAW_EXPO", 0.6, 0.0, 1.0, "", "Yaw stick expo"),
    fparam("MPC_HOLD_MAX_XY", 0.8, 0.0, 3.0, "m/s", "Hold the position once slower than this (0: at once)"),
    fparam("MPC_HOLD_MAX_Z", 0.6, 0.0, 3.0, "m/s", "Hold the altitude once slower than this (0: at once)"),
    fparam("MPC_MAN_TILT_MAX", 35.0, 1.0, 70.0, "deg", "Stabilized and altitude modes: tilt at full stick"),
    # PX4's 150 deg/s assumes its MC_YAWRATE_MAX of 200; the Cobot's attitude loop stops at 100.
    fparam("MPC_MAN_Y_MAX", 100.0, 0.0, 400.0, "deg/s", "Yaw rate at full stick (Cobot default: MC_YAWRATE_MAX)"),
    # Titan: PX4's 0.08 is 12 times the Cobot's hover thrust; 0.001 keeps about PX4's 16 % of hover.
    fparam("MPC_MANTHR_MIN", 0.001, 0.0, 1.0, "", "Stabilized and acro: thrust at the lowest throttle (Cobot default)"),
    iparam("MPC_THR_CURVE", 0, 0, 2, "", "Throttle curve: 0 or 2 mid-stick is MPC_THR_HOVER, 1 linear"),
    fparam("MC_ACRO_R_MAX", 100.0, 0.0, 1800.0, "deg/s", "Acro: roll rate at full stick"),
    fparam("MC_ACRO_P_MAX", 100.0, 0.0, 1800.0, "deg/s", "Acro: pitch rate at full stick"),
    fparam("MC_ACRO_Y_MAX", 100.0, 0.0, 1800.0, "deg/s", "Acro: yaw rate at full stick"),
    fparam("MC_ACRO_EXPO", 0.0, 0.0, 1.0, "", "Acro: roll and pitch expo"),
    fparam("MC_ACRO_EXPO_Y", 0.0, 0.0, 1.0, "", "Acro: yaw expo"),
    fparam("MC_ACRO_SUPEXPO", 0.0, 0.0, 0.95, "", "Acro: roll and pitch super expo"),
    fparam("MC_ACRO_SUPEXPOY", 0.0, 0.0, 0.95, "", "Acro: yaw super expo"),
]
