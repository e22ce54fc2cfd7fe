"""The HIL contract PX4 uses with its simulators, as plain data and MAVLink frames.

One simulation step for one vehicle is a datagram of MAVLink frames: HIL_SENSOR (IMU, baro, mag),
HIL_STATE_QUATERNION (ground truth), HIL_GPS when a navigation fix is due, BATTERY_STATUS
(the power module's voltage and current), and the dialect's SS_DOCK_SENSE while another Cobot's
docking face is within the magnets' reach or docked (the funnels' contact switches, the magnets'
Hall sensors, the dock's load cell). The vehicle answers with HIL_ACTUATOR_CONTROLS carrying the
same `time_usec`, which is how the lockstep barrier matches answers to steps: controls 1-4 are
the motors (negative: spinning backwards, as a reversible ESC runs them), control 9 (index
PEM_CHANNEL) the docking magnets' power (1 powered: released; 0 holding), as PX4 drives a
gripper from an auxiliary output; control 10 the heater's duty cycle (0..1), control 11 the
sampler's power (1 while its motor or vacuum runs). While the sampler is powered the step also
carries SS_GROUND_SENSE, what its tip reads of the ground below.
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
from typing import Final, Iterable, cast

from fsw.core.mavlink import Codec, Frame, WireFormat, mav, split_frames

G_EARTH = 9.80665  # MAVLink's mG unit is defined on standard gravity

# HIL_SENSOR fields_updated: accel, gyro, mag, abs pressure, pressure alt, temperature.
_SENSOR_FIELDS: Final = 0b111 | 0b111000 | 0b111000000 | 0x200 | 0x800 | 0x1000
ACTUATOR_FLAG_LOCKSTEP: Final[int] = mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
NUM_CONTROLS: Final = 16
PEM_CHANNEL: Final = 8
HEATER_CHANNEL: Final = 9
SAMPLER_CHANNEL: Final = 10
_ARMED: Final[int] = mav.MAV_MODE_FLAG_SAFETY_ARMED
Vec3 = tuple[float, float, float]


# The dataclasses built every step spell out their __init__: compiled with mypyc, the one a dataclass
# generates runs interpreted (0.33 us a call, this 0.04).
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

    def __init__(self, accel: Vec3 | None, gyro: Vec3 | None, mag: Vec3 | None, abs_pressure_hpa: float | None,
                 pressure_alt: float | None, temperature_c: float) -> None:
        self.accel = accel
        self.gyro = gyro
        self.mag = mag
        self.abs_pressure_hpa = abs_pressure_hpa
        self.pressure_alt = pressure_alt
        self.temperature_c = temperature_c


@dataclass(slots=True)
class NavFix:
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned: tuple[float, float, float]
    eph_m: float
    epv_m: float

    def __init__(self, lat_deg: float, lon_deg: float, alt_m: float, vel_ned: Vec3, eph_m: float, epv_m: float) -> None:
        self.lat_deg = lat_deg
        self.lon_deg = lon_deg
        self.alt_m = alt_m
        self.vel_ned = vel_ned
        self.eph_m = eph_m
        self.epv_m = epv_m


@dataclass(slots=True)
class TruthState:
    q: tuple[float, float, float, float]  # FRD in NED
    rates: tuple[float, float, float]
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned: tuple[float, float, float]
    accel_ned: tuple[float, float, float]

    def __init__(self, q: tuple[float, float, float, float], rates: Vec3, lat_deg: float, lon_deg: float, alt_m: float,
                 vel_ned: Vec3, accel_ned: Vec3) -> None:
        self.q = q
        self.rates = rates
        self.lat_deg = lat_deg
        self.lon_deg = lon_deg
        self.alt_m = alt_m
        self.vel_ned = vel_ned
        self.accel_ned = accel_ned


@dataclass(slots=True)
class BatteryReading:
    voltage_v: float
    current_a: float
    temperature_c: float

    def __init__(self, voltage_v: float, current_a: float, temperature_c: float) -> None:
        self.voltage_v = voltage_v
        self.current_a = current_a
        self.temperature_c = temperature_c


@dataclass(slots=True)
class DockSense:
    """What the docking face's sensors read (SS_DOCK_SENSE)."""
    gap: float  # m to the nearest facing face
    lateral: float  # m
    angle: float  # rad
    joint_force: float  # N on the dock, positive pulling apart; NaN when not latched
    partner: int  # system id of the Cobot whose face it is
    contact: bool
    latched: int  # magnets holding a seated dock

    def __init__(self, gap: float, lateral: float, angle: float, joint_force: float, partner: int, contact: bool,
                 latched: int) -> None:
        self.gap = gap
        self.lateral = lateral
        self.angle = angle
        self.joint_force = joint_force
        self.partner = partner
        self.contact = contact
        self.latched = latched


@dataclass(slots=True)
class GroundSense:
    """What the sampler's tip reads (SS_GROUND_SENSE): the ground below and how far it is."""
    distance: float  # m from the stowed tube's tip
    ground: int  # SS_GROUND

    def __init__(self, distance: float, ground: int) -> None:
        self.distance = distance
        self.ground = ground


@dataclass(slots=True)
class SensorStep:
    time_usec: int
    imu: ImuSample
    truth: TruthState
    fix: NavFix | None
    battery: BatteryReading | None
    dock: DockSense | None
    ground: GroundSense | None

    def __init__(self, time_usec: int, imu: ImuSample, truth: TruthState, fix: NavFix | None,
                 battery: BatteryReading | None, dock: DockSense | None = None,
                 ground: GroundSense | None = None) -> None:
        self.time_usec = time_usec
        self.imu = imu
        self.truth = truth
        self.fix = fix
        self.battery = battery
        self.dock = dock
        self.ground = ground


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
DOCK_SENSE = WireFormat(mav.MAVLink_ss_dock_sense_message).require_order(
    "time_usec", "gap", "lateral", "angle", "joint_force", "partner", "contact", "latched")
GROUND_SENSE = WireFormat(mav.MAVLink_ss_ground_sense_message).require_order("time_usec", "distance", "ground")
# The wire tuples as the code reads them, in the order checked above: typed, they unpack into
# native floats and ints (compiled, a lookup of a field's index by name costs more than the field).
_SensorWire = tuple[int, float, float, float, float, float, float, float, float, float, float, float, float, float,
                    int, int]
_StateWire = tuple[int, float, float, float, float, float, float, float, int, int, int, int, int, int, int, int,
                   int, int, int]
_GpsWire = tuple[int, int, int, int, int, int, int, int, int, int, int, int, int, int, int]
_DockWire = tuple[int, float, float, float, float, int, int, int]
_SENSOR_ID: Final = HIL_SENSOR.id
_STATE_ID: Final = HIL_STATE.id
_GPS_ID: Final = HIL_GPS.id
_BATTERY_ID: Final = BATTERY.id
_ACTUATORS_ID: Final = HIL_ACTUATORS.id
_DOCK_ID: Final = DOCK_SENSE.id
_GROUND_ID: Final = GROUND_SENSE.id
_BATTERY_VOLTAGE: Final = BATTERY.at["voltages"]  # of the first cell field: the pack's voltage
_BATTERY_CURRENT: Final = BATTERY.at["current_battery"]
_BATTERY_TEMPERATURE: Final = BATTERY.at["temperature"]
_UNUSED_CELLS: Final = (65535,) * 9  # BATTERY_STATUS voltages of cells 2..10: not present
_NO_EXT_CELLS: Final = (0,) * 4
_MG: Final = G_EARTH / 1000  # m/s^2 per mG


def encode_step(codec: Codec, step: SensorStep) -> bytes:
    imu, truth, t = step.imu, step.truth, step.time_usec
    accel, gyro, mag = imu.accel, imu.gyro, imu.mag
    assert accel is not None and gyro is not None and mag is not None, "the simulator fills every IMU field"
    assert imu.abs_pressure_hpa is not None and imu.pressure_alt is not None, "the simulator fills every IMU field"
    q, rates, vel, acc = truth.q, truth.rates, truth.vel_ned, truth.accel_ned
    frames = codec.wire_frame(HIL_SENSOR, HIL_SENSOR.struct.pack(
        t, accel[0], accel[1], accel[2], gyro[0], gyro[1], gyro[2], mag[0], mag[1], mag[2], imu.abs_pressure_hpa, 0.0,
        imu.pressure_alt, imu.temperature_c, _SENSOR_FIELDS, 0))
    frames += codec.wire_frame(HIL_STATE, HIL_STATE.struct.pack(
        t, q[0], q[1], q[2], q[3], rates[0], rates[1], rates[2], round(truth.lat_deg * 1e7), round(truth.lon_deg * 1e7),
        round(truth.alt_m * 1000), _clamp_i16(vel[0] * 100), _clamp_i16(vel[1] * 100), _clamp_i16(vel[2] * 100), 0, 0,
        _clamp_i16(acc[0] / _MG), _clamp_i16(acc[1] / _MG), _clamp_i16(acc[2] / _MG)))
    fix = step.fix
    if fix is not None:
        vn, ve, vd = fix.vel_ned
        ground = math.hypot(vn, ve)
        cog = round(math.degrees(math.atan2(ve, vn)) % 360 * 100) if ground > 0.05 else 65535
        frames += codec.wire_frame(HIL_GPS, HIL_GPS.struct.pack(
            t, round(fix.lat_deg * 1e7), round(fix.lon_deg * 1e7), round(fix.alt_m * 1000),
            _clamp_u16(fix.eph_m * 100), _clamp_u16(fix.epv_m * 100), _clamp_u16(ground * 100),
            _clamp_i16(vn * 100), _clamp_i16(ve * 100), _clamp_i16(vd * 100), cog, 3, 10, 0, 0))
    bat = step.battery
    if bat is not None:
        frames += codec.wire_frame(BATTERY, BATTERY.struct.pack(
            -1, -1, _clamp_i16(bat.temperature_c * 100), _clamp_u16(bat.voltage_v * 1000), *_UNUSED_CELLS,
            _clamp_i16(bat.current_a * 100), 0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LION, -1, 0, 0,
            *_NO_EXT_CELLS, 0, 0))
    dock = step.dock
    if dock is not None:
        frames += codec.wire_frame(DOCK_SENSE, DOCK_SENSE.struct.pack(
            t, dock.gap, dock.lateral, dock.angle, dock.joint_force, dock.partner, int(dock.contact), dock.latched))
    tip = step.ground
    if tip is not None:
        frames += codec.wire_frame(GROUND_SENSE, GROUND_SENSE.struct.pack(t, tip.distance, tip.ground))
    return frames


def step_frames(datagram: bytes) -> dict[int, Frame]:
    """The valid frames of a step datagram by message id (the last of each id)."""
    return {frame.msg_id: frame for frame in split_frames(datagram)[0]}


def decode_step(datagram: bytes) -> SensorStep | None:
    """The step carried by one datagram, or None when it lacks HIL_SENSOR or ground truth (or they
    disagree on the time). The last frame of each message counts."""
    sensor = state = gps = bat = dock_frame = ground_frame = None
    for frame in split_frames(datagram)[0]:
        msg_id = frame.msg_id
        if msg_id == _SENSOR_ID:
            sensor = frame
        elif msg_id == _STATE_ID:
            state = frame
        elif msg_id == _GPS_ID:
            gps = frame
        elif msg_id == _BATTERY_ID:
            bat = frame
        elif msg_id == _DOCK_ID:
            dock_frame = frame
        elif msg_id == _GROUND_ID:
            ground_frame = frame
    if sensor is None or state is None:
        return None
    s: _SensorWire = cast(_SensorWire, HIL_SENSOR.values(sensor.payload))
    q: _StateWire = cast(_StateWire, HIL_STATE.values(state.payload))
    time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, pressure, _, pressure_alt, temperature, _, _ = s
    t, qw, qx, qy, qz, roll, pitch, yaw, lat, lon, alt, vx, vy, vz, _, _, xacc, yacc, zacc = q
    if time_usec != t:
        return None
    imu = ImuSample((ax, ay, az), (gx, gy, gz), (mx, my, mz), pressure, pressure_alt, temperature)
    truth = TruthState((qw, qx, qy, qz), (roll, pitch, yaw), lat * 1e-7, lon * 1e-7, alt * 1e-3,
                       (vx * 0.01, vy * 0.01, vz * 0.01), (xacc * _MG, yacc * _MG, zacc * _MG))
    fix = None
    if gps is not None:
        g: _GpsWire = cast(_GpsWire, HIL_GPS.values(gps.payload))
        _, glat, glon, galt, eph, epv, _, vn, ve, vd, _, fix_type, _, _, _ = g
        if fix_type >= 3:
            fix = NavFix(glat * 1e-7, glon * 1e-7, galt * 1e-3, (vn * 0.01, ve * 0.01, vd * 0.01), eph * 0.01, epv * 0.01)
    battery = None
    if bat is not None:
        b = BATTERY.values(bat.payload)
        battery = BatteryReading(b[_BATTERY_VOLTAGE] * 1e-3, b[_BATTERY_CURRENT] * 0.01, b[_BATTERY_TEMPERATURE] * 0.01)
    dock = None
    if dock_frame is not None:
        d: _DockWire = cast(_DockWire, DOCK_SENSE.values(dock_frame.payload))
        if d[0] == time_usec:
            dock = DockSense(d[1], d[2], d[3], d[4], d[5], bool(d[6]), d[7])
    tip = None
    if ground_frame is not None:
        g_time, distance, kind = GROUND_SENSE.values(ground_frame.payload)
        if g_time == time_usec:
            tip = GroundSense(distance, kind)
    return SensorStep(time_usec, imu, truth, fix, battery, dock, tip)


def actuator_channels(controls: list[float], pem_powered: bool = False, heater: float = 0.0,
                      sampler: bool = False) -> list[float]:
    """The NUM_CONTROLS channels of an answer: the motors, then the auxiliary outputs (magnets,
    heater duty, sampler)."""
    padded = list(controls) + [0.0] * (NUM_CONTROLS - len(controls))
    if pem_powered:
        padded[PEM_CHANNEL] = 1.0
    padded[HEATER_CHANNEL] = min(max(heater, 0.0), 1.0) if math.isfinite(heater) else 0.0
    if sampler:
        padded[SAMPLER_CHANNEL] = 1.0
    return padded


def encode_actuators(codec: Codec, time_usec: int, controls: list[float], armed: bool, pem_powered: bool = False,
                     heater: float = 0.0, sampler: bool = False) -> bytes:
    """The answer to a step (HIL_ACTUATOR_CONTROLS)."""
    padded = actuator_channels(controls, pem_powered, heater, sampler)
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
        if frame.msg_id != _ACTUATORS_ID:
            continue
        a = HIL_ACTUATORS.values(frame.payload)  # time_usec, flags, 16 controls, mode
        answers.append((frame.system, a[0], list(a[2:2 + NUM_CONTROLS]), bool(a[2 + NUM_CONTROLS] & _ARMED)))
    return answers, dropped


def _clamp_i16(v: float) -> int:
    return max(-32768, min(32767, round(v)))


def _clamp_u16(v: float) -> int:
    return max(0, min(65534, round(v)))
