"""The HIL contract PX4 uses with its simulators, as plain data and MAVLink frames.

One simulation step for one vehicle is a datagram of MAVLink frames: HIL_SENSOR (IMU, baro, mag),
HIL_STATE_QUATERNION (ground truth), HIL_GPS when a navigation fix is due, and BATTERY_STATUS
(the power module's voltage and current). The vehicle answers with HIL_ACTUATOR_CONTROLS
carrying the same `time_usec`, which is how the lockstep barrier matches answers to steps.
Units follow MAVLink on the wire and SI (NED/FRD) in the dataclasses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.mavlink import Codec, MAVLinkMessage, mav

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


def encode_step(codec: Codec, step: SensorStep) -> bytes:
    m = codec.mav
    imu, truth = step.imu, step.truth
    msgs: list[MAVLinkMessage] = [
        m.hil_sensor_encode(
            step.time_usec, *imu.accel, *imu.gyro, *imu.mag, imu.abs_pressure_hpa, 0.0,
            imu.pressure_alt, imu.temperature_c, _SENSOR_FIELDS,
        ),
        m.hil_state_quaternion_encode(
            step.time_usec, truth.q, *truth.rates,
            int(round(truth.lat_deg * 1e7)), int(round(truth.lon_deg * 1e7)), int(round(truth.alt_m * 1000)),
            *(_clamp_i16(v * 100) for v in truth.vel_ned), 0, 0,
            *(_clamp_i16(a / G_EARTH * 1000) for a in truth.accel_ned),
        ),
    ]
    fix = step.fix
    if fix is not None:
        vn, ve, vd = fix.vel_ned
        ground = math.hypot(vn, ve)
        cog = int(round(math.degrees(math.atan2(ve, vn)) % 360 * 100)) if ground > 0.05 else 65535
        msgs.append(
            m.hil_gps_encode(
                step.time_usec, 3, int(round(fix.lat_deg * 1e7)), int(round(fix.lon_deg * 1e7)),
                int(round(fix.alt_m * 1000)), _clamp_u16(fix.eph_m * 100), _clamp_u16(fix.epv_m * 100),
                _clamp_u16(ground * 100), *(_clamp_i16(v * 100) for v in fix.vel_ned), cog, 10,
            )
        )
    bat = step.battery
    if bat is not None:
        msgs.append(
            m.battery_status_encode(
                0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LION, int(bat.temperature_c * 100),
                [_clamp_u16(bat.voltage_v * 1000)] + [65535] * 9, _clamp_i16(bat.current_a * 100), -1, -1, -1,
            )
        )
    return codec.encode_all(msgs)


def decode_step(msgs: list[MAVLinkMessage]) -> SensorStep | None:
    """The step carried by one datagram, or None when it lacks HIL_SENSOR or ground truth."""
    sensor = state = gps = bat = None
    for msg in msgs:
        mid = msg.get_msgId()
        if mid == mav.MAVLINK_MSG_ID_HIL_SENSOR:
            sensor = msg
        elif mid == mav.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
            state = msg
        elif mid == mav.MAVLINK_MSG_ID_HIL_GPS:
            gps = msg
        elif mid == mav.MAVLINK_MSG_ID_BATTERY_STATUS:
            bat = msg
    if sensor is None or state is None or sensor.time_usec != state.time_usec:
        return None
    imu = ImuSample(
        (sensor.xacc, sensor.yacc, sensor.zacc), (sensor.xgyro, sensor.ygyro, sensor.zgyro),
        (sensor.xmag, sensor.ymag, sensor.zmag), sensor.abs_pressure, sensor.pressure_alt, sensor.temperature,
    )
    truth = TruthState(
        tuple(state.attitude_quaternion), (state.rollspeed, state.pitchspeed, state.yawspeed),
        state.lat * 1e-7, state.lon * 1e-7, state.alt * 1e-3,
        (state.vx * 0.01, state.vy * 0.01, state.vz * 0.01),
        (state.xacc * G_EARTH / 1000, state.yacc * G_EARTH / 1000, state.zacc * G_EARTH / 1000),
    )
    fix = None
    if gps is not None and gps.fix_type >= 3:
        fix = NavFix(
            gps.lat * 1e-7, gps.lon * 1e-7, gps.alt * 1e-3, (gps.vn * 0.01, gps.ve * 0.01, gps.vd * 0.01),
            gps.eph * 0.01, gps.epv * 0.01,
        )
    battery = None
    if bat is not None:
        battery = BatteryReading(bat.voltages[0] * 1e-3, bat.current_battery * 0.01, bat.temperature * 0.01)
    return SensorStep(sensor.time_usec, imu, truth, fix, battery)


def encode_actuators(codec: Codec, time_usec: int, controls: list[float], armed: bool) -> bytes:
    padded = list(controls) + [0.0] * (NUM_CONTROLS - len(controls))
    mode = mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
    return codec.encode(codec.mav.hil_actuator_controls_encode(time_usec, padded, mode, ACTUATOR_FLAG_LOCKSTEP))


def decode_actuators(msgs: list[MAVLinkMessage]) -> tuple[int, list[float], bool] | None:
    """(time_usec, controls, armed) of the HIL_ACTUATOR_CONTROLS in a datagram, or None."""
    for msg in msgs:
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS:
            armed = bool(msg.mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
            return msg.time_usec, list(msg.controls), armed
    return None


def _clamp_i16(v: float) -> int:
    return max(-32768, min(32767, int(round(v))))


def _clamp_u16(v: float) -> int:
    return max(0, min(65534, int(round(v))))
