"""HIL contract: sensor step and actuator frames round trip within wire quantization."""


import pytest

from fsw.core.mavlink import Codec, DatagramParser, mav
from fsw.core.rotation import q_from_euler
from hil.contract import (
    G_EARTH, NUM_CONTROLS, BatteryReading, ImuSample, NavFix, SensorStep, TruthState, decode_actuators,
    decode_step, encode_actuators, encode_step,
)


def make_step(fix=True, battery=True, t=123_456_789):
    imu = ImuSample((0.12, -0.34, -1.352), (0.01, -0.02, 0.003), (0.25, -0.05, 0.4), 1467.25, 12.5, -179.15)
    truth = TruthState(q_from_euler(0.1, -0.05, 1.2), (0.011, -0.022, 0.033), -14.4987654, -40.0012345,
                       12.345, (1.23, -0.45, 0.67), (0.5, -0.25, 1.352))
    nav = NavFix(-14.4987651, -40.0012349, 12.34, (1.2, -0.4, 0.6), 0.03, 0.05) if fix else None
    bat = BatteryReading(12.345, 3.21, 21.5) if battery else None
    return SensorStep(t, imu, truth, nav, bat)


def roundtrip(step):
    data = encode_step(Codec(250, 0), step)
    parser = DatagramParser()
    msgs = parser.parse(data)
    assert parser.dropped == 0
    return msgs, decode_step(msgs)


def f32(x):
    return pytest.approx(x, rel=1e-6, abs=1e-7)


def test_full_step_roundtrip():
    step = make_step()
    msgs, back = roundtrip(step)
    ids = [m.get_msgId() for m in msgs]
    assert ids == [mav.MAVLINK_MSG_ID_HIL_SENSOR, mav.MAVLINK_MSG_ID_HIL_STATE_QUATERNION,
                   mav.MAVLINK_MSG_ID_HIL_GPS, mav.MAVLINK_MSG_ID_BATTERY_STATUS]
    assert back.time_usec == step.time_usec
    # IMU: float32 fields
    for a, b in ((back.imu.accel, step.imu.accel), (back.imu.gyro, step.imu.gyro), (back.imu.mag, step.imu.mag)):
        assert a == f32(b)
    assert back.imu.abs_pressure_hpa == f32(step.imu.abs_pressure_hpa)
    assert back.imu.pressure_alt == f32(step.imu.pressure_alt)
    assert back.imu.temperature_c == f32(step.imu.temperature_c)
    # truth: float32 attitude and rates, 1e-7 deg, mm, cm/s, mG
    t, s = back.truth, step.truth
    assert t.q == f32(s.q)
    assert t.rates == f32(s.rates)
    assert t.lat_deg == pytest.approx(s.lat_deg, abs=0.5e-7 + 1e-12)
    assert t.lon_deg == pytest.approx(s.lon_deg, abs=0.5e-7 + 1e-12)
    assert t.alt_m == pytest.approx(s.alt_m, abs=0.5e-3)
    assert t.vel_ned == pytest.approx(s.vel_ned, abs=0.005 + 1e-9)
    assert t.accel_ned == pytest.approx(s.accel_ned, abs=G_EARTH / 1000 / 2 + 1e-9)
    # navigation fix
    f, sf = back.fix, step.fix
    assert f.lat_deg == pytest.approx(sf.lat_deg, abs=0.5e-7 + 1e-12)
    assert f.lon_deg == pytest.approx(sf.lon_deg, abs=0.5e-7 + 1e-12)
    assert f.alt_m == pytest.approx(sf.alt_m, abs=0.5e-3)
    assert f.vel_ned == pytest.approx(sf.vel_ned, abs=0.005 + 1e-9)
    assert f.eph_m == pytest.approx(sf.eph_m, abs=0.005) and f.epv_m == pytest.approx(sf.epv_m, abs=0.005)
    # battery: mV, cA, cdegC
    b, sb = back.battery, step.battery
    assert b.voltage_v == pytest.approx(sb.voltage_v, abs=0.5e-3)
    assert b.current_a == pytest.approx(sb.current_a, abs=0.005)
    assert b.temperature_c == pytest.approx(sb.temperature_c, abs=0.01)


def test_step_without_fix_and_battery():
    msgs, back = roundtrip(make_step(fix=False, battery=False))
    assert len(msgs) == 2
    assert back.fix is None and back.battery is None


def test_velocity_saturates_int16():
    step = make_step()
    step.truth.vel_ned = (400.0, -400.0, 0.0)  # beyond 327.67 m/s
    _, back = roundtrip(step)
    assert back.truth.vel_ned[0] == pytest.approx(327.67)
    assert back.truth.vel_ned[1] == pytest.approx(-327.68)


def test_gps_course_over_ground():
    step = make_step()
    step.fix.vel_ned = (0.0, 1.0, 0.0)  # due east
    msgs, _ = roundtrip(step)
    gps = next(m for m in msgs if m.get_msgId() == mav.MAVLINK_MSG_ID_HIL_GPS)
    assert gps.cog == 9000 and gps.vel == 100 and gps.fix_type == 3
    step.fix.vel_ned = (0.0, 0.0, 1.0)  # no ground speed: course unknown
    msgs, _ = roundtrip(step)
    assert next(m for m in msgs if m.get_msgId() == mav.MAVLINK_MSG_ID_HIL_GPS).cog == 65535


def test_decode_needs_sensor_and_truth_with_same_time():
    codec = Codec(250, 0)
    parser = DatagramParser()
    msgs = parser.parse(encode_step(codec, make_step(fix=False, battery=False)))
    assert decode_step(msgs[:1]) is None
    assert decode_step(msgs[1:]) is None
    assert decode_step([]) is None
    other = parser.parse(encode_step(codec, make_step(fix=False, battery=False, t=1)))
    assert decode_step([msgs[0], other[1]]) is None


def test_sensor_fields_updated_flags():
    msgs, _ = roundtrip(make_step())
    sensor = msgs[0]
    for bit in (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12):  # accel, gyro, mag, abs pressure, alt, temperature
        assert sensor.fields_updated & (1 << bit)


@pytest.mark.parametrize("armed", [True, False])
def test_actuators_roundtrip(armed):
    codec = Codec(3, 1)
    controls = [0.1, 0.25, 0.5, 0.999]
    data = encode_actuators(codec, 987_654_321, controls, armed)
    t, back, armed_back = decode_actuators(DatagramParser().parse(data))
    assert t == 987_654_321
    assert armed_back is armed
    assert len(back) == NUM_CONTROLS
    assert back[:4] == f32(controls)
    assert back[4:] == [0.0] * (NUM_CONTROLS - 4)


def test_actuators_lockstep_flag():
    codec = Codec(3, 1)
    msg = DatagramParser().parse(encode_actuators(codec, 1, [0.0] * 4, False))[0]
    assert msg.flags & mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP


def test_decode_actuators_none_without_message():
    codec = Codec(3, 1)
    hb = DatagramParser().parse(codec.encode(codec.mav.heartbeat_encode(2, 12, 0, 0, 0)))
    assert decode_actuators(hb) is None
    assert decode_actuators([]) is None
