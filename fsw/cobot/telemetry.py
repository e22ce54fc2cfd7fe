"""Telemetry of a Cobot: the MAVLink messages built from its topics, and their streams.

Streams run on simulation time at PX4's NORMAL-mode default rates; SET_MESSAGE_INTERVAL changes
them and REQUEST_MESSAGE sends one message once.
"""

from __future__ import annotations

import math
from typing import Callable, Final

from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, Codec, MAVLinkMessage, WireFormat, mav, px4_custom_mode, Answer
from fsw.core.params import ParamStore
from fsw.core.rotation import q_to_euler
from fsw.cobot.offboard import YAW_IGNORE, YAW_RATE_IGNORE
from fsw.cobot.topics import CobotBus, PositionSetpoint, Spool

FLIGHT_SW_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 0xFF  # 0.1.0 release

# Message id -> default interval (s): PX4 mavlink_main.cpp, MAVLINK_MODE_NORMAL.
DEFAULT_STREAMS: dict[int, float] = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    mav.MAVLINK_MSG_ID_ATTITUDE: 1 / 15,
    mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 1 / 10,
    mav.MAVLINK_MSG_ID_ATTITUDE_TARGET: 1 / 2,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 1 / 5,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 1 / 1.5,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: 2.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 2.0,
    mav.MAVLINK_MSG_ID_ALTITUDE: 1.0,
    mav.MAVLINK_MSG_ID_VFR_HUD: 1 / 4,
    mav.MAVLINK_MSG_ID_SS_DOCK_STATUS: 1.0,  # the dialect's: not PX4's
    mav.MAVLINK_MSG_ID_SS_THERMAL_STATUS: 1.0,
}

_SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
            | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_GPS
            | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
            | mav.MAV_SYS_STATUS_AHRS | mav.MAV_SYS_STATUS_SENSOR_BATTERY | mav.MAV_SYS_STATUS_PREARM_CHECK)
_CONTROL_BITS = (mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                 | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                 | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)


# The streams sent most often (34 of the 45 or so messages a Cobot streams a second) are packed
# straight from their wire order: a message object costs 12.6 us to build and pack, the wire tuple
# 2.4. The bytes are the dialect's (tests check).
ATTITUDE: Final = WireFormat(mav.MAVLink_attitude_message).require_order(
    "time_boot_ms", "roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed")
ATTITUDE_QUATERNION: Final = WireFormat(mav.MAVLink_attitude_quaternion_message).require_order(
    "time_boot_ms", "q1", "q2", "q3", "q4", "rollspeed", "pitchspeed", "yawspeed", "repr_offset_q")
GLOBAL_POSITION_INT: Final = WireFormat(mav.MAVLink_global_position_int_message).require_order(
    "time_boot_ms", "lat", "lon", "alt", "relative_alt", "vx", "vy", "vz", "hdg")
VFR_HUD: Final = WireFormat(mav.MAVLink_vfr_hud_message).require_order(
    "airspeed", "groundspeed", "alt", "climb", "heading", "throttle")

Built = MAVLinkMessage | bytes | None  # a message, a frame packed already, or nothing to send yet


class Telemetry:
    def __init__(self, sysid: int, codec: Codec, bus: CobotBus, params: ParamStore, send: Callable[[Built], None]):
        self.sysid = sysid
        self.codec = codec
        self.bus = bus
        self.params = params
        self.send = send
        self.defaults: dict[int, float] = dict(DEFAULT_STREAMS)  # what interval 0 restores
        self.intervals: dict[int, float] = dict(DEFAULT_STREAMS)
        self._next_due: dict[int, float] = {mid: 0.0 for mid in self.intervals}
        self._earliest = 0.0  # when the first stream is due next (0: look)
        self.builders: dict[int, Callable[[], Built]] = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            mav.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            mav.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self._attitude_quaternion,
            mav.MAVLINK_MSG_ID_ATTITUDE_TARGET: self._attitude_target,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self._position_target,
            mav.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            mav.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            mav.MAVLINK_MSG_ID_ALTITUDE: self._altitude,
            mav.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
            mav.MAVLINK_MSG_ID_SS_DOCK_STATUS: self.dock_status,
            mav.MAVLINK_MSG_ID_SS_THERMAL_STATUS: self._thermal_status,
        }

    def add_builder(self, mid: int, builder: Callable[[], Built], interval_s: float | None = None) -> None:
        """A message another part of the endpoint builds (MISSION_CURRENT), optionally streamed."""
        self.builders[mid] = builder
        if interval_s is not None:
            self.defaults[mid] = interval_s
            self.intervals[mid] = interval_s
            self._next_due[mid] = 0.0
            self._earliest = 0.0

    def run_streams(self, now_usec: int) -> None:
        """Send every stream that is due at simulation time `now_usec` (most steps none is)."""
        t = now_usec * 1e-6
        if t < self._earliest:
            return
        earliest = math.inf
        for mid, due in self._next_due.items():
            if t >= due:
                interval = self.intervals[mid]
                due = t + interval if due == 0.0 or t - due > interval else due + interval
                self._next_due[mid] = due
                self.send(self.builders[mid]())
            earliest = min(earliest, due)
        self._earliest = earliest

    def set_interval(self, p: tuple[float, ...]) -> Answer:
        if not math.isfinite(p[0]) or int(p[0]) not in self.builders or int(p[0]) == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return Answer(RESULT_DENIED, f"message {p[0]:g} cannot be streamed")
        mid, interval_us = int(p[0]), p[1]
        if interval_us == -1:
            self.intervals.pop(mid, None)
            self._next_due.pop(mid, None)
        elif interval_us == 0 or not math.isfinite(interval_us):
            if mid in self.defaults:
                self.intervals[mid] = self.defaults[mid]
                self._next_due.setdefault(mid, 0.0)
        elif interval_us > 0:
            self.intervals[mid] = max(interval_us * 1e-6, 0.004)
            self._next_due[mid] = 0.0
        else:
            return Answer(RESULT_DENIED, f"invalid interval {interval_us:g} us")
        self._earliest = 0.0
        return Answer(RESULT_ACCEPTED)

    def request_message(self, message_id: float) -> Answer:
        mid = int(message_id) if math.isfinite(message_id) else -1
        builder = self.builders.get(mid)
        if builder is None:
            return Answer(RESULT_DENIED, f"message {mid} not available")
        msg = builder()
        if msg is None:
            return Answer(RESULT_DENIED, f"message {mid} has no data yet")
        self.send(msg)
        return Answer(RESULT_ACCEPTED)

    # --- message builders -------------------------------------------------------------------
    def custom_mode(self) -> int:
        main, sub = self.bus.vehicle_status.latest.nav_state.px4_mode
        return px4_custom_mode(main, sub)

    def _heartbeat(self) -> MAVLinkMessage:
        vs = self.bus.vehicle_status.latest
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if vs.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        base |= mav.MAV_MODE_FLAG_STABILIZE_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED | mav.MAV_MODE_FLAG_AUTO_ENABLED
        if vs.terminated:
            status = mav.MAV_STATE_FLIGHT_TERMINATION
        elif vs.booting:
            status = mav.MAV_STATE_BOOT
        elif vs.failsafe:
            status = mav.MAV_STATE_CRITICAL
        else:
            status = mav.MAV_STATE_ACTIVE if vs.armed else mav.MAV_STATE_STANDBY
        return self.codec.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base, self.custom_mode(), status)

    def _sys_status(self) -> MAVLinkMessage:
        bus = self.bus
        h = bus.estimator_health.latest
        state = bus.vehicle_state.latest
        position = h.fix and h.position and state is not None and state.valid
        health = _CONTROL_BITS if h.attitude else 0
        for ok, bit in ((h.gyro, mav.MAV_SYS_STATUS_SENSOR_3D_GYRO), (h.accel, mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
                        (h.mag, mav.MAV_SYS_STATUS_SENSOR_3D_MAG), (h.baro, mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
                        (h.attitude, mav.MAV_SYS_STATUS_AHRS), (position, mav.MAV_SYS_STATUS_SENSOR_GPS)):
            if ok:
                health |= bit
        bat = bus.battery.latest
        if bat is not None and bat.remaining >= self.params["BAT_LOW_THR"]:
            health |= mav.MAV_SYS_STATUS_SENSOR_BATTERY
        if bus.vehicle_status.latest.prearm_ok:
            health |= mav.MAV_SYS_STATUS_PREARM_CHECK
        voltage = int(bat.voltage * 1000) if bat else 65535
        current = int(bat.current * 100) if bat else -1
        remaining = int(round(bat.remaining * 100)) if bat and bat.remaining >= 0 else -1
        return self.codec.mav.sys_status_encode(_SENSORS, _SENSORS, health, 0, voltage, current, remaining, 0, 0, 0, 0, 0, 0)

    def _extended_sys_state(self) -> MAVLinkMessage:
        return self.codec.mav.extended_sys_state_encode(mav.MAV_VTOL_STATE_UNDEFINED, int(self.bus.landed_state.latest))

    def _attitude(self) -> bytes | None:
        s = self.bus.vehicle_state.latest
        if s is None:
            return None
        roll, pitch, yaw = q_to_euler(s.q)
        r = s.rates
        return self.codec.wire_frame(ATTITUDE, ATTITUDE.struct.pack(s.time_usec // 1000, roll, pitch, yaw, r[0], r[1], r[2]))

    def _attitude_quaternion(self) -> bytes | None:
        s = self.bus.vehicle_state.latest
        if s is None:
            return None
        q, r = s.q, s.rates
        return self.codec.wire_frame(ATTITUDE_QUATERNION, ATTITUDE_QUATERNION.struct.pack(
            s.time_usec // 1000, q[0], q[1], q[2], q[3], r[0], r[1], r[2], 0.0, 0.0, 0.0, 0.0))

    def _relative_alt(self) -> float:
        s, home = self.bus.vehicle_state.latest, self.bus.home.latest
        return s.alt - home.alt if s is not None and home is not None else 0.0

    def _attitude_target(self) -> MAVLinkMessage | None:
        bus = self.bus
        if not bus.vehicle_status.latest.armed:
            return None
        target = bus.attitude_target.latest
        rates = target.rates or (0.0, 0.0, target.yaw_rate_ff)
        mask = 0 if target.rates is not None else 0b11
        return self.codec.mav.attitude_target_encode(bus.now // 1000, mask, target.q, *rates, target.thrust)

    def _position_target(self) -> MAVLinkMessage | None:
        """The setpoint the position controller flies (PX4 streams its trajectory setpoint)."""
        bus = self.bus
        sp = bus.setpoint.latest
        if not bus.vehicle_status.latest.armed or not isinstance(sp, PositionSetpoint):
            return None
        mask = 0
        for k, v in enumerate(sp.pos + sp.vel + sp.acc):
            if math.isnan(v):
                mask |= 1 << k
        if math.isnan(sp.yaw):
            mask |= YAW_IGNORE
        if math.isnan(sp.yaw_rate):
            mask |= YAW_RATE_IGNORE
        w = [0.0 if math.isnan(x) else x for x in sp.pos + sp.vel + sp.acc]
        return self.codec.mav.position_target_local_ned_encode(
            bus.now // 1000, mav.MAV_FRAME_LOCAL_NED, mask, w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7], w[8],
            0.0 if math.isnan(sp.yaw) else sp.yaw, 0.0 if math.isnan(sp.yaw_rate) else sp.yaw_rate)

    def _global_position(self) -> bytes | None:
        s = self.bus.vehicle_state.latest
        if s is None or not s.valid:
            return None
        hdg = int(round(math.degrees(s.yaw) % 360 * 100))
        v = s.vel
        return self.codec.wire_frame(GLOBAL_POSITION_INT, GLOBAL_POSITION_INT.struct.pack(
            s.time_usec // 1000, int(round(s.lat * 1e7)), int(round(s.lon * 1e7)), int(round(s.alt * 1000)),
            int(round(self._relative_alt() * 1000)), _centi_i16(v[0]), _centi_i16(v[1]), _centi_i16(v[2]), hdg))

    def _local_position(self) -> MAVLinkMessage | None:
        s = self.bus.vehicle_state.latest
        if s is None or not s.valid:
            return None
        return self.codec.mav.local_position_ned_encode(s.time_usec // 1000, *s.pos, *s.vel)

    def _battery_status(self) -> MAVLinkMessage | None:
        b = self.bus.battery.latest
        if b is None:
            return None
        cells = int(self.params["BAT1_N_CELLS"])
        voltages = [int(b.voltage * 1000 / cells)] * min(cells, 10) + [65535] * (10 - min(cells, 10))
        temperature = min(max(round(b.temperature * 100), -32767), 32766) if math.isfinite(b.temperature) else 32767
        current = min(max(round(b.current * 100), -32768), 32767)
        if current == -1:  # -1 cA means "not measured": a charge's last 10 mA reads as 20
            current = -2
        # consumed from full (as QGroundControl shows it, falling while charging), not PX4's since-boot count
        capacity = self.params["BAT1_CAPACITY"]
        consumed = round(capacity * (1.0 - b.remaining)) if b.remaining >= 0 and capacity > 0 else -1
        return self.codec.mav.battery_status_encode(
            0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LION, temperature, voltages, current, consumed, -1,
            int(round(b.remaining * 100)) if b.remaining >= 0 else -1, 0,
            mav.MAV_BATTERY_CHARGE_STATE_CHARGING if b.charging else b.warning)

    def _thermal_status(self) -> MAVLinkMessage | None:
        t = self.bus.thermal.latest
        if t is None:
            return None
        return self.codec.mav.ss_thermal_status_encode(self.bus.now, t.electronics_c, t.battery_c,
                                                       t.duty * self.params["SS_HTR_MAX"], t.duty, int(t.cold))

    def _home_position(self) -> MAVLinkMessage | None:
        h = self.bus.home.latest
        if h is None:
            return None
        q = (math.cos(h.yaw / 2), 0.0, 0.0, math.sin(h.yaw / 2))
        return self.codec.mav.home_position_encode(
            int(round(h.lat * 1e7)), int(round(h.lon * 1e7)), int(round(h.alt * 1000)), *h.pos, q, 0.0, 0.0, 0.0,
            self.bus.now)

    def _altitude(self) -> MAVLinkMessage | None:
        s = self.bus.vehicle_state.latest
        if s is None:
            return None
        rel = self._relative_alt()
        return self.codec.mav.altitude_encode(s.time_usec, s.alt, s.alt, -s.pos[2], rel, rel, math.nan)

    def _vfr_hud(self) -> bytes | None:
        s = self.bus.vehicle_state.latest
        if s is None:
            return None
        ground = math.hypot(s.vel[0], s.vel[1])
        throttle = int(round(min(max(self._thrust(), 0.0), 1.0) * 100))
        return self.codec.wire_frame(VFR_HUD, VFR_HUD.struct.pack(
            ground, ground, s.alt, -s.vel[2], int(round(math.degrees(s.yaw) % 360)), throttle))

    def dock_status(self) -> MAVLinkMessage | None:
        """SS_DOCK_STATUS: the docking state and where this Cobot is (its partner flies by it)."""
        bus = self.bus
        s, d = bus.vehicle_state.latest, bus.dock_status.latest
        if s is None:
            return None
        return self.codec.mav.ss_dock_status_encode(
            s.time_usec, int(round(s.lat * 1e7)), int(round(s.lon * 1e7)), int(round(s.alt * 1000)), d.joint_force,
            d.strength, d.gap, d.partner, d.state, d.role, d.engaged, d.retries_left,
            int(round(math.degrees(s.yaw) % 360 * 100)) % 36000, int(bus.landed_state.latest),
            int(bus.vehicle_status.latest.armed))

    def _thrust(self) -> float:
        """The collective asked of the rotors (0 while they do not turn)."""
        bus = self.bus
        return bus.attitude_target.latest.thrust if bus.spool.latest is Spool.FLYING else 0.0

    def _autopilot_version(self) -> MAVLinkMessage:
        caps = (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
        return self.codec.mav.autopilot_version_encode(
            caps, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x5353_0000 + self.sysid)


def _centi_i16(v: float) -> int:
    """A velocity in cm/s, as an int16 field holds it."""
    return max(-32768, min(32767, int(round(v * 100))))
