"""Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED and SET_ATTITUDE_TARGET, PX4 semantics.

The latest setpoint and its arrival time (simulation time) are kept; the stream is "fresh"
while a setpoint arrived within COM_OF_LOSS_T, which is both the requirement for switching to
OFFBOARD and, when it lapses, the offboard-loss failsafe. Type-mask bits follow MAVLink
POSITION_TARGET_TYPEMASK / ATTITUDE_TARGET_TYPEMASK: a set bit means "ignore this field".
Frames: LOCAL_NED and BODY_NED (velocity and acceleration rotated by the heading; positions as
LOCAL_NED, as MAVLink defines it), and their OFFSET variants (position relative to the current
one, BODY_OFFSET's rotated by the heading).
"""

from __future__ import annotations

import math

from fsw.core.mavlink import mav
from fsw.core.params import ParamStore
from fsw.cobot.topics import AttitudeSetpoint, PositionSetpoint, RateSetpoint, VehicleState

NAN = float("nan")

POS_IGNORE = 0b111
VEL_IGNORE = 0b111 << 3
ACC_IGNORE = 0b111 << 6
FORCE_SET = 1 << 9
YAW_IGNORE = 1 << 10
YAW_RATE_IGNORE = 1 << 11

ATT_RATES_IGNORE = 0b111
ATT_THRUST_IGNORE = 1 << 6
ATT_ATTITUDE_IGNORE = 1 << 7

LOCAL_FRAMES = (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED)
BODY_FRAMES = (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED)
OFFSET_FRAMES = (mav.MAV_FRAME_LOCAL_OFFSET_NED, mav.MAV_FRAME_BODY_OFFSET_NED)


class OffboardError(ValueError):
    """A setpoint that was refused; the message says why."""


class OffboardInput:
    def __init__(self, params: ParamStore):
        self.p = params
        self.setpoint: PositionSetpoint | AttitudeSetpoint | RateSetpoint | None = None
        self.received_at: int | None = None
        self.rejected = 0

    def fresh(self, now: int) -> bool:
        return self.received_at is not None and now - self.received_at <= self.p["COM_OF_LOSS_T"] * 1e6

    def position_target(self, now: int, frame: int, mask: int, pos, vel, acc, yaw: float, yaw_rate: float,
                        state: VehicleState | None) -> None:
        """Take a SET_POSITION_TARGET_LOCAL_NED (raises OffboardError when it is refused)."""
        try:
            self.setpoint = _position_setpoint(frame, mask, pos, vel, acc, yaw, yaw_rate, state)
        except OffboardError:
            self.rejected += 1
            raise
        self.received_at = now

    def attitude_target(self, now: int, mask: int, q, rates, thrust: float) -> None:
        """Take a SET_ATTITUDE_TARGET (raises OffboardError when it is refused)."""
        try:
            self.setpoint = _attitude_setpoint(mask, q, rates, thrust)
        except OffboardError:
            self.rejected += 1
            raise
        self.received_at = now


def _used(values, mask: int, first_bit: int) -> tuple[float, float, float]:
    """The three components of a field, NaN where the mask ignores them; used ones must be finite."""
    out = []
    for k in range(3):
        if mask & (1 << (first_bit + k)):
            out.append(NAN)
        elif not math.isfinite(values[k]):
            raise OffboardError(f"non-finite setpoint component {values[k]}")
        else:
            out.append(float(values[k]))
    return tuple(out)


def _position_setpoint(frame: int, mask: int, pos, vel, acc, yaw: float, yaw_rate: float,
                       state: VehicleState | None) -> PositionSetpoint:
    if frame not in LOCAL_FRAMES + BODY_FRAMES:
        raise OffboardError(f"unsupported frame {frame}")
    if mask & FORCE_SET:
        raise OffboardError("force setpoints are not supported")
    p = _used(pos, mask, 0)
    v = _used(vel, mask, 3)
    a = _used(acc, mask, 6)
    if all(math.isnan(x) for x in p + v + a):
        raise OffboardError("setpoint ignores position, velocity and acceleration")
    if (frame in BODY_FRAMES or frame in OFFSET_FRAMES) and state is None:
        raise OffboardError("no vehicle state for a relative frame")
    if frame in BODY_FRAMES:  # velocity and acceleration by the heading; a position only as an offset
        c, s = math.cos(state.yaw), math.sin(state.yaw)
        v, a = _rotate_heading(v, c, s), _rotate_heading(a, c, s)
        if frame == mav.MAV_FRAME_BODY_OFFSET_NED:
            p = _rotate_heading(p, c, s)
    if frame in OFFSET_FRAMES:
        p = tuple(p[k] + state.pos[k] if not math.isnan(p[k]) else NAN for k in range(3))
    yaw_sp = NAN if mask & YAW_IGNORE or not math.isfinite(yaw) else float(yaw)
    yaw_rate_sp = NAN if mask & YAW_RATE_IGNORE or not math.isfinite(yaw_rate) else float(yaw_rate)
    return PositionSetpoint(p, v, yaw_sp, a, yaw_rate_sp)


def _rotate_heading(v: tuple[float, float, float], c: float, s: float) -> tuple[float, float, float]:
    """Body-heading frame (x forward, y right, z down) to NED; a vector with neither horizontal
    component stays as it is, one with only one of them cannot be rotated."""
    if math.isnan(v[0]) and math.isnan(v[1]):
        return v
    if math.isnan(v[0]) or math.isnan(v[1]):
        raise OffboardError("a body-frame setpoint needs both horizontal components")
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _attitude_setpoint(mask: int, q, rates, thrust: float) -> AttitudeSetpoint | RateSetpoint:
    if mask & ATT_THRUST_IGNORE or not math.isfinite(thrust) or not 0.0 <= thrust <= 1.0:
        raise OffboardError("attitude setpoint needs a thrust in [0, 1]")
    if not mask & ATT_ATTITUDE_IGNORE:
        if not all(math.isfinite(x) for x in q):
            raise OffboardError("non-finite attitude quaternion")
        n = math.sqrt(sum(x * x for x in q))
        if n < 1e-6:
            raise OffboardError("zero attitude quaternion")
        yaw_rate = rates[2] if not mask & 0b100 and math.isfinite(rates[2]) else 0.0
        return AttitudeSetpoint(tuple(x / n for x in q), float(thrust), yaw_rate)
    if mask & ATT_RATES_IGNORE == ATT_RATES_IGNORE:
        raise OffboardError("attitude setpoint ignores both attitude and rates")
    r = tuple(0.0 if mask & (1 << k) else rates[k] for k in range(3))
    if not all(math.isfinite(x) for x in r):
        raise OffboardError("non-finite body rate")
    return RateSetpoint(r, float(thrust))
