"""The HIL contract PX4 uses with its simulators, as plain data and MAVLink frames.

One simulation step for one vehicle is a datagram of MAVLink frames: HIL_SENSOR (IMU, baro, mag),
HIL_STATE_QUATERNION (ground truth), HIL_GPS when a navigation fix is due, and BATTERY_STATUS
(the power module's voltage and current). The vehicle answers with HIL_ACTUATOR_CONTROLS
carrying the same `time_usec`, which is how the lockstep barrier matches answers to steps.
Units follow MAVLink on the wire and SI (NED/FRD) in the dataclasses.

The contract is per vehicle; the transport batches it per host process. Sim -> host, one message
per step carries each Cobot's datagram unchanged behind a 3-byte entry header (system id, length):
the frames come from the simulator's system id, so they cannot say whose they are. Host -> sim,
one message is the concatenation of the Cobots' HIL_ACTUATOR_CONTROLS frames, each from its Cobot's
system id.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Iterable

from fsw.core.mavlink import Codec, Frame, WireFormat, mav, split_frames

G_EARTH = 9.80665  # MAVLink's mG unit is defined on standard gravity

# HIL_SENSOR fields_updated: accel, gyro, mag, abs pressure, pressure alt, temperature.
_SENSOR_FIELDS = 0b111 | 0b111000 | 0b111000000 | 0x200 | 0x800 | 0x1000
ACTUATOR_FLAG_LOCKSTEP = mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
NUM_CONTROLS = 16


@dataclass(slots=True)
class ImuSample:
    """One IMU/baro/mag sample. A field is None when that sensor produced no data this step
    (an injected "off" failure); the simulator always fills every field."""
    accel: tuple[float, float, float] | None  # specific force, FRD, m/s^2
    gyro: tuple[float, float, float] | None  # body rates, FRD, rad/s
    mag: tuple[float, float, float] | None  # gauss, FRD
    abs_pressure_hpa: float | None
    pressure_alt: float | None
    temperature_c: float


@dataclass(slots=True)
class NavFix:
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned: tuple[float, float, float]
    eph_m: float
    epv_m: float


@dataclass(slots=True)
class TruthState:
    q: tuple[float, float, float, float]  # FRD in NED
    rates: tuple[float, float, float]
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned: tuple[float, float, float]
    accel_ned: tuple[float, float, float]


@dataclass(slots=True)
class BatteryReading:
    voltage_v: float
    current_a: float
    temperature_c: float


@dataclass(slots=True)
class SensorStep:
    time_usec: int
    imu: ImuSample
    truth: TruthState
    fix: NavFix | None
    battery: BatteryReading | None


# The lockstep's messages, read and written straight from and to their wire tuples: a HIL
# datagram each way per Cobot and step is the swarm's hottest code (message objects cost about
# 20 us a frame to pack or parse, the wire tuples a few).
HIL_SENSOR = WireFormat(mav.MAVLink_hil_sensor_message).require_order(
    "time_usec", "xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro", "xmag", "ymag", "zmag", "abs_pressure",
    "diff_pressure", "pressure_alt", "temperature", "fields_updated", "id")
HIL_STATE = WireFormat(mav.MAVLink_hil_state_quaternion_message).require_order(
    "time_usec", "attitude_quaternion", "rollspeed", "pitchspeed", "yawspeed", "lat", "lon", "alt", "vx", "vy", "vz",
    "ind_airspeed", "true_airspeed", "xacc", "yacc", "zacc")
HIL_GPS = WireFormat(mav.MAVLink_hil_gps_message).require_order(
    "time_usec", "lat", "lon", "alt", "eph", "epv", "vel", "vn", "ve", "vd", "cog", "fix_type", "satellites_visible",
    "id", "yaw")
BATTERY = WireFormat(mav.MAVLink_battery_status_message).require_order(
    "current_consumed", "energy_consumed", "temperature", "voltages", "current_battery", "id", "battery_function",
    "type", "battery_remaining", "time_remaining", "charge_state", "voltages_ext", "mode", "fault_bitmask")
HIL_ACTUATORS = WireFormat(mav.MAVLink_hil_actuator_controls_message).require_order(
    "time_usec", "flags", "controls", "mode")
_S, _Q, _G, _B, _A = HIL_SENSOR.at, HIL_STATE.at, HIL_GPS.at, BATTERY.at, HIL_ACTUATORS.at
_UNUSED_CELLS = (65535,) * 9  # BATTERY_STATUS voltages of cells 2..10: not present
_NO_EXT_CELLS = (0,) * 4


def encode_step(codec: Codec, step: SensorStep) -> bytes:
    imu, truth, t = step.imu, step.truth, step.time_usec
    accel, gyro, mag = imu.accel, imu.gyro, imu.mag
    assert accel is not None and gyro is not None and mag is not None, "the simulator fills every IMU field"
    frames = [
        codec.wire_frame(HIL_SENSOR, HIL_SENSOR.struct.pack(
            t, *accel, *gyro, *mag, imu.abs_pressure_hpa, 0.0, imu.pressure_alt, imu.temperature_c,
            _SENSOR_FIELDS, 0)),
        codec.wire_frame(HIL_STATE, HIL_STATE.struct.pack(
            t, *truth.q, *truth.rates, int(round(truth.lat_deg * 1e7)), int(round(truth.lon_deg * 1e7)),
            int(round(truth.alt_m * 1000)), *(_clamp_i16(v * 100) for v in truth.vel_ned), 0, 0,
            *(_clamp_i16(a / G_EARTH * 1000) for a in truth.accel_ned))),
    ]
    fix = step.fix
    if fix is not None:
        vn, ve, vd = fix.vel_ned
        ground = math.hypot(vn, ve)
        cog = int(round(math.degrees(math.atan2(ve, vn)) % 360 * 100)) if ground > 0.05 else 65535
        frames.append(codec.wire_frame(HIL_GPS, HIL_GPS.struct.pack(
            t, int(round(fix.lat_deg * 1e7)), int(round(fix.lon_deg * 1e7)), int(round(fix.alt_m * 1000)),
            _clamp_u16(fix.eph_m * 100), _clamp_u16(fix.epv_m * 100), _clamp_u16(ground * 100),
            _clamp_i16(vn * 100), _clamp_i16(ve * 100), _clamp_i16(vd * 100), cog, 3, 10, 0, 0)))
    bat = step.battery
    if bat is not None:
        frames.append(codec.wire_frame(BATTERY, BATTERY.struct.pack(
            -1, -1, int(bat.temperature_c * 100), _clamp_u16(bat.voltage_v * 1000), *_UNUSED_CELLS,
            _clamp_i16(bat.current_a * 100), 0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LION, -1, 0, 0,
            *_NO_EXT_CELLS, 0, 0)))
    return b"".join(frames)


def step_frames(datagram: bytes) -> dict[int, Frame]:
    """The valid frames of a step datagram by message id (the last of each id)."""
    return {frame.msg_id: frame for frame in split_frames(datagram)[0]}


def decode_step(datagram: bytes) -> SensorStep | None:
    """The step carried by one datagram, or None when it lacks HIL_SENSOR or ground truth (or they
    disagree on the time)."""
    frames = step_frames(datagram)
    sensor, state, gps, bat = (frames.get(f.id) for f in (HIL_SENSOR, HIL_STATE, HIL_GPS, BATTERY))
    if sensor is None or state is None:
        return None
    s, q = HIL_SENSOR.values(sensor.payload), HIL_STATE.values(state.payload)
    time_usec = s[_S["time_usec"]]
    if time_usec != q[_Q["time_usec"]]:
        return None
    acc, gyro, mag = _S["xacc"], _S["xgyro"], _S["xmag"]
    imu = ImuSample(s[acc:acc + 3], s[gyro:gyro + 3], s[mag:mag + 3], s[_S["abs_pressure"]], s[_S["pressure_alt"]],
                    s[_S["temperature"]])
    at, rates, vel, accel = _Q["attitude_quaternion"], _Q["rollspeed"], _Q["vx"], _Q["xacc"]
    truth = TruthState(
        q[at:at + 4], q[rates:rates + 3], q[_Q["lat"]] * 1e-7, q[_Q["lon"]] * 1e-7, q[_Q["alt"]] * 1e-3,
        (q[vel] * 0.01, q[vel + 1] * 0.01, q[vel + 2] * 0.01),
        (q[accel] * G_EARTH / 1000, q[accel + 1] * G_EARTH / 1000, q[accel + 2] * G_EARTH / 1000),
    )
    fix = None
    if gps is not None:
        g = HIL_GPS.values(gps.payload)
        if g[_G["fix_type"]] >= 3:
            fix = NavFix(g[_G["lat"]] * 1e-7, g[_G["lon"]] * 1e-7, g[_G["alt"]] * 1e-3,
                         (g[_G["vn"]] * 0.01, g[_G["ve"]] * 0.01, g[_G["vd"]] * 0.01), g[_G["eph"]] * 0.01, g[_G["epv"]] * 0.01)
    battery = None
    if bat is not None:
        b = BATTERY.values(bat.payload)
        battery = BatteryReading(b[_B["voltages"]] * 1e-3, b[_B["current_battery"]] * 0.01, b[_B["temperature"]] * 0.01)
    return SensorStep(time_usec, imu, truth, fix, battery)


def encode_actuators(codec: Codec, time_usec: int, controls: list[float], armed: bool) -> bytes:
    padded = list(controls) + [0.0] * (NUM_CONTROLS - len(controls))
    mode = mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
    return codec.wire_frame(HIL_ACTUATORS, HIL_ACTUATORS.struct.pack(time_usec, ACTUATOR_FLAG_LOCKSTEP, *padded, mode))


class BatchError(ValueError):
    """A sensor batch that does not hold the entries it announces; the message says where."""


_ENTRY = struct.Struct("<BH")  # system id, datagram length


def encode_batch(datagrams: Iterable[tuple[int, bytes]]) -> bytes:
    """One host's step: (system id, sensor datagram) per Cobot, in one message."""
    return b"".join(_ENTRY.pack(sysid, len(data)) + data for sysid, data in datagrams)


def decode_batch(payload: bytes) -> list[tuple[int, bytes]]:
    """The (system id, sensor datagram) entries of a batch; BatchError if it is cut or overruns."""
    entries, at, end = [], 0, len(payload)
    while at < end:
        if end - at < _ENTRY.size:
            raise BatchError(f"{end - at} stray bytes at offset {at}, shorter than an entry header")
        sysid, length = _ENTRY.unpack_from(payload, at)
        at += _ENTRY.size
        if at + length > end:
            raise BatchError(f"entry of system {sysid} at offset {at - _ENTRY.size} claims {length} bytes, {end - at} left")
        entries.append((sysid, payload[at:at + length]))
        at += length
    return entries


def actuator_answers(data: bytes) -> tuple[list[tuple[int, int, list[float], bool]], int]:
    """(system id, time_usec, controls, armed) of every HIL_ACTUATOR_CONTROLS in a host's answer,
    and how many frames of it were dropped (bad CRC, unknown, not a frame)."""
    frames, dropped, at = split_frames(data)
    dropped += at < len(data)
    answers = []
    for frame in frames:
        if frame.msg_id != HIL_ACTUATORS.id:
            continue
        a = HIL_ACTUATORS.values(frame.payload)
        controls = _A["controls"]
        answers.append((frame.system, a[_A["time_usec"]], list(a[controls:controls + NUM_CONTROLS]),
                        bool(a[_A["mode"]] & mav.MAV_MODE_FLAG_SAFETY_ARMED)))
    return answers, dropped


def _clamp_i16(v: float) -> int:
    return max(-32768, min(32767, int(round(v))))


def _clamp_u16(v: float) -> int:
    return max(0, min(65534, int(round(v))))
