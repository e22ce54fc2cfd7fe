"""The Cobot's MAVLink endpoint: telemetry streams, commands, and the parameter protocol.

It translates between the flight software's topics and MAVLink frames, and nothing else. Streams
run on simulation time at PX4's NORMAL-mode default rates (SET_MESSAGE_INTERVAL changes them).
Every COMMAND_LONG / COMMAND_INT addressed to this system gets a COMMAND_ACK; refusals also get
a STATUSTEXT with the reason. Messages for other systems are ignored (mavlink-router rules).
"""

from __future__ import annotations

import logging
import math
from typing import Callable

from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_DENIED, RESULT_UNSUPPORTED, Codec, MAVLinkMessage, frame_target, mav,
    param_value_from_wire, param_value_to_wire, px4_custom_mode,
)
from fsw.core.params import INT, ParamError, ParamStore
from fsw.core.rotation import q_to_euler
from fsw.cobot.commander import FORCE_MAGIC, Answer, ArmingState
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.topics import NavState

log = logging.getLogger("mavlink")

AUTOPILOT_COMPONENT = mav.MAV_COMP_ID_AUTOPILOT1
FLIGHT_SW_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 0xFF  # 0.1.0 release
STATUSTEXT_LEN = 50

# Message id -> default interval (s): PX4 mavlink_main.cpp, MAVLINK_MODE_NORMAL.
DEFAULT_STREAMS: dict[int, float] = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    mav.MAVLINK_MSG_ID_ATTITUDE: 1 / 15,
    mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 1 / 10,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 1 / 5,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: 2.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 2.0,
    mav.MAVLINK_MSG_ID_ALTITUDE: 1.0,
    mav.MAVLINK_MSG_ID_VFR_HUD: 1 / 4,
}

_SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
            | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_GPS
            | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
            | mav.MAV_SYS_STATUS_AHRS | mav.MAV_SYS_STATUS_SENSOR_BATTERY | mav.MAV_SYS_STATUS_PREARM_CHECK)
_IMU_BITS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
             | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_AHRS)
_CONTROL_BITS = (mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                 | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                 | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)


def nav_state_of(main_mode: int, sub_mode: int) -> NavState | None:
    """The navigation state of a PX4 (main, sub) mode pair; AUTO with sub mode 0 is MISSION."""
    if main_mode == 4 and sub_mode == 0:
        sub_mode = 4
    if main_mode != 4:
        sub_mode = 0
    for state in NavState:
        if state.value == (main_mode, sub_mode):
            return state
    return None


class MavlinkEndpoint:
    def __init__(self, sysid: int, fsw: FlightSoftware, params: ParamStore, send: Callable[[bytes], None]):
        self.sysid = sysid
        self.fsw = fsw
        self.params = params
        self.codec = Codec(sysid, AUTOPILOT_COMPONENT)
        self._send = send
        self.intervals: dict[int, float] = dict(DEFAULT_STREAMS)
        self._next_due: dict[int, float] = {mid: 0.0 for mid in self.intervals}
        self.ignored = 0
        self._builders: dict[int, Callable[[], MAVLinkMessage | None]] = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            mav.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            mav.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self._attitude_quaternion,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            mav.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            mav.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            mav.MAVLINK_MSG_ID_ALTITUDE: self._altitude,
            mav.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
        }

    # --- output -----------------------------------------------------------------------------
    def send(self, msg: MAVLinkMessage | None) -> None:
        if msg is not None:
            self._send(self.codec.encode(msg))

    def statustext(self, severity: int, text: str) -> None:
        log.info("STATUSTEXT %d %s", severity, text)
        self.send(self.codec.mav.statustext_encode(severity, text[:STATUSTEXT_LEN].encode()))

    def run_streams(self, now_usec: int) -> None:
        """Send every stream that is due at simulation time `now_usec`."""
        t = now_usec * 1e-6
        for mid, due in self._next_due.items():
            if t >= due:
                interval = self.intervals[mid]
                self._next_due[mid] = t + interval if due == 0.0 or t - due > interval else due + interval
                self.send(self._builders[mid]())

    # --- input ------------------------------------------------------------------------------
    def handle(self, msg: MAVLinkMessage) -> None:
        system, component = frame_target(msg)
        if system not in (0, self.sysid) or component not in (0, AUTOPILOT_COMPONENT):
            self.ignored += 1
            return
        mid = msg.get_msgId()
        if mid in (mav.MAVLINK_MSG_ID_COMMAND_LONG, mav.MAVLINK_MSG_ID_COMMAND_INT):
            self._command(msg)
        elif mid == mav.MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
            for i in range(len(self.params)):
                self._param_value(self.params.name_at(i))
        elif mid == mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ:
            self._param_read(msg)
        elif mid == mav.MAVLINK_MSG_ID_PARAM_SET:
            self._param_set(msg)

    # --- parameters -------------------------------------------------------------------------
    def _param_value(self, name: str) -> None:
        spec = self.params.spec(name)
        ptype = mav.MAV_PARAM_TYPE_INT32 if spec.type == INT else mav.MAV_PARAM_TYPE_REAL32
        value = param_value_to_wire(self.params[name], ptype)
        self.send(self.codec.mav.param_value_encode(name.encode(), value, ptype, len(self.params), self.params.index(name)))

    def _param_read(self, msg: MAVLinkMessage) -> None:
        name = _param_name(msg.param_id)
        try:
            name = self.params.name_at(msg.param_index) if msg.param_index >= 0 else name
        except ParamError:
            self.statustext(mav.MAV_SEVERITY_INFO, f"[pm] no param at index {msg.param_index}")
            return
        if name not in self.params:
            self.statustext(mav.MAV_SEVERITY_INFO, f"[pm] unknown param: {name}")
            return
        self._param_value(name)

    def _param_set(self, msg: MAVLinkMessage) -> None:
        name = _param_name(msg.param_id)
        if name not in self.params:
            self.statustext(mav.MAV_SEVERITY_INFO, f"[pm] unknown param: {name}")
            return
        spec = self.params.spec(name)
        wire_is_int = msg.param_type != mav.MAV_PARAM_TYPE_REAL32
        if (spec.type == INT) != wire_is_int:
            self.statustext(mav.MAV_SEVERITY_WARNING, f"[pm] {name}: wrong type")
        else:
            try:
                self.params.set(name, param_value_from_wire(msg.param_value, msg.param_type))
            except ParamError as exc:
                self.statustext(mav.MAV_SEVERITY_WARNING, f"[pm] {exc}")
        self._param_value(name)  # the value now held, changed or not

    # --- commands ---------------------------------------------------------------------------
    def _command(self, msg: MAVLinkMessage) -> None:
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_COMMAND_INT:
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
        else:
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        answer = self._execute(msg.command, params)
        self.send(self.codec.mav.command_ack_encode(msg.command, answer.result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
        if answer.reason:
            severity = mav.MAV_SEVERITY_CRITICAL if answer.result != RESULT_ACCEPTED else mav.MAV_SEVERITY_INFO
            self.statustext(severity, answer.reason)

    def _execute(self, command: int, p: tuple[float, ...]) -> Answer:
        cmd = self.fsw.commander
        now = self.fsw.now
        if command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            if not math.isfinite(p[0]) or round(p[0]) not in (0, 1):
                return Answer(RESULT_DENIED, "Unsupported ARM_DISARM param")
            force = math.isfinite(p[1]) and round(p[1]) == FORCE_MAGIC
            return cmd.request_arm(now, force) if round(p[0]) == 1 else cmd.request_disarm(force)
        if command == mav.MAV_CMD_NAV_TAKEOFF:
            if math.isfinite(p[6]):
                self.fsw.navigator.takeoff_alt = p[6]
            else:
                self.fsw.navigator.takeoff_alt = None
            return cmd.request_mode(NavState.AUTO_TAKEOFF)
        if command == mav.MAV_CMD_NAV_LAND:
            return cmd.request_mode(NavState.AUTO_LAND)
        if command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return cmd.request_mode(NavState.AUTO_RTL)
        if command == mav.MAV_CMD_DO_SET_MODE:
            return self._set_mode(p)
        if command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_interval(p)
        if command == mav.MAV_CMD_REQUEST_MESSAGE:
            return self._request_message(p[0])
        if command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return self._request_message(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        return Answer(RESULT_UNSUPPORTED)

    def _set_mode(self, p: tuple[float, ...]) -> Answer:
        if not all(math.isfinite(v) for v in p[:3]) or not int(p[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Answer(RESULT_UNSUPPORTED, "Mode change denied: only custom (PX4) modes are supported")
        target = nav_state_of(int(p[1]), int(p[2]))
        if target is None:
            return Answer(RESULT_UNSUPPORTED, f"Mode change denied: unknown mode {int(p[1])}.{int(p[2])}")
        return self.fsw.commander.request_mode(target)

    def _set_interval(self, p: tuple[float, ...]) -> Answer:
        if not math.isfinite(p[0]) or int(p[0]) not in self._builders or int(p[0]) == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return Answer(RESULT_DENIED, f"message {p[0]:g} cannot be streamed")
        mid, interval_us = int(p[0]), p[1]
        if interval_us == -1:
            self.intervals.pop(mid, None)
            self._next_due.pop(mid, None)
        elif interval_us == 0 or not math.isfinite(interval_us):
            if mid in DEFAULT_STREAMS:
                self.intervals[mid] = DEFAULT_STREAMS[mid]
                self._next_due.setdefault(mid, 0.0)
        elif interval_us > 0:
            self.intervals[mid] = max(interval_us * 1e-6, 0.004)
            self._next_due[mid] = 0.0
        else:
            return Answer(RESULT_DENIED, f"invalid interval {interval_us:g} us")
        return Answer(RESULT_ACCEPTED)

    def _request_message(self, message_id: float) -> Answer:
        mid = int(message_id) if math.isfinite(message_id) else -1
        builder = self._builders.get(mid)
        if builder is None:
            return Answer(RESULT_DENIED, f"message {mid} not available")
        msg = builder()
        if msg is None:
            return Answer(RESULT_DENIED, f"message {mid} has no data yet")
        self.send(msg)
        return Answer(RESULT_ACCEPTED)

    # --- message builders -------------------------------------------------------------------
    def custom_mode(self) -> int:
        main, sub = self.fsw.commander.nav_state.value
        return px4_custom_mode(main, sub)

    def _heartbeat(self) -> MAVLinkMessage:
        cmd = self.fsw.commander
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if cmd.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        base |= mav.MAV_MODE_FLAG_STABILIZE_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED | mav.MAV_MODE_FLAG_AUTO_ENABLED
        status = mav.MAV_STATE_ACTIVE if cmd.armed else mav.MAV_STATE_STANDBY
        if cmd.arming.state is ArmingState.INIT:
            status = mav.MAV_STATE_BOOT
        return self.codec.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base, self.custom_mode(), status)

    def _sys_status(self) -> MAVLinkMessage:
        fsw = self.fsw
        c = fsw.commander.cond
        health = 0
        if c.imu:
            health |= _IMU_BITS | _CONTROL_BITS
        if c.nav_fix and c.position:
            health |= mav.MAV_SYS_STATUS_SENSOR_GPS
        bat = fsw.battery.latest
        if bat is not None and bat.remaining >= self.params["BAT_LOW_THR"]:
            health |= mav.MAV_SYS_STATUS_SENSOR_BATTERY
        if fsw.commander.armed or not fsw.commander.arming_check():
            health |= mav.MAV_SYS_STATUS_PREARM_CHECK
        voltage = int(bat.voltage * 1000) if bat else 65535
        current = int(bat.current * 100) if bat else -1
        remaining = int(round(bat.remaining * 100)) if bat and bat.remaining >= 0 else -1
        return self.codec.mav.sys_status_encode(_SENSORS, _SENSORS, health, 0, voltage, current, remaining, 0, 0, 0, 0, 0, 0)

    def _extended_sys_state(self) -> MAVLinkMessage:
        return self.codec.mav.extended_sys_state_encode(mav.MAV_VTOL_STATE_UNDEFINED, int(self.fsw.landed_state.latest))

    def _attitude(self) -> MAVLinkMessage | None:
        s = self.fsw.state.latest
        if s is None:
            return None
        roll, pitch, yaw = q_to_euler(s.q)
        return self.codec.mav.attitude_encode(s.time_usec // 1000, roll, pitch, yaw, *s.rates)

    def _attitude_quaternion(self) -> MAVLinkMessage | None:
        s = self.fsw.state.latest
        if s is None:
            return None
        return self.codec.mav.attitude_quaternion_encode(s.time_usec // 1000, *s.q, *s.rates)

    def _relative_alt(self) -> float:
        s, home = self.fsw.state.latest, self.fsw.home.latest
        return s.alt - home.alt if s is not None and home is not None else 0.0

    def _global_position(self) -> MAVLinkMessage | None:
        s = self.fsw.state.latest
        if s is None or not s.valid:
            return None
        hdg = int(round(math.degrees(s.yaw) % 360 * 100))
        vn, ve, vd = (max(-32768, min(32767, int(round(v * 100)))) for v in s.vel)
        return self.codec.mav.global_position_int_encode(
            s.time_usec // 1000, int(round(s.lat * 1e7)), int(round(s.lon * 1e7)), int(round(s.alt * 1000)),
            int(round(self._relative_alt() * 1000)), vn, ve, vd, hdg)

    def _local_position(self) -> MAVLinkMessage | None:
        s = self.fsw.state.latest
        if s is None or not s.valid:
            return None
        return self.codec.mav.local_position_ned_encode(s.time_usec // 1000, *s.pos, *s.vel)

    def _battery_status(self) -> MAVLinkMessage | None:
        b = self.fsw.battery.latest
        if b is None:
            return None
        cells = int(self.params["BAT1_N_CELLS"])
        voltages = [int(b.voltage * 1000 / cells)] * min(cells, 10) + [65535] * (10 - min(cells, 10))
        return self.codec.mav.battery_status_encode(
            0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LION, 0, voltages, int(b.current * 100),
            int(b.consumed_mah), -1, int(round(b.remaining * 100)) if b.remaining >= 0 else -1, 0, b.warning)

    def _home_position(self) -> MAVLinkMessage | None:
        h = self.fsw.home.latest
        if h is None:
            return None
        q = (math.cos(h.yaw / 2), 0.0, 0.0, math.sin(h.yaw / 2))
        return self.codec.mav.home_position_encode(
            int(round(h.lat * 1e7)), int(round(h.lon * 1e7)), int(round(h.alt * 1000)), *h.pos, q, 0.0, 0.0, 0.0,
            self.fsw.now)

    def _altitude(self) -> MAVLinkMessage | None:
        s = self.fsw.state.latest
        if s is None:
            return None
        rel = self._relative_alt()
        return self.codec.mav.altitude_encode(s.time_usec, s.alt, s.alt, -s.pos[2], rel, rel, math.nan)

    def _vfr_hud(self) -> MAVLinkMessage | None:
        s = self.fsw.state.latest
        if s is None:
            return None
        ground = math.hypot(s.vel[0], s.vel[1])
        throttle = int(round(min(max(self.fsw.thrust, 0.0), 1.0) * 100))
        return self.codec.mav.vfr_hud_encode(ground, ground, int(round(math.degrees(s.yaw) % 360)), throttle, s.alt, -s.vel[2])

    def _autopilot_version(self) -> MAVLinkMessage:
        caps = (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
        return self.codec.mav.autopilot_version_encode(
            caps, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x5353_0000 + self.sysid)


def _param_name(raw: str | bytes) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]
