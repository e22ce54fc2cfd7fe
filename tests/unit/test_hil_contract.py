"""HIL contract: sensor step and actuator frames round trip within wire quantization."""


import pytest

from fsw.core.mavlink import Codec, DatagramParser, mav
from fsw.core.rotation import q_from_euler
from hil.contract import (
    G_EARTH, NUM_CONTROLS, PEM_CHANNEL, BatteryReading, DockSense, ImuSample, NavFix, SensorStep, TruthState, BatchError,
    actuator_answers, decode_batch, decode_step, encode_actuators, encode_batch, encode_step,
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
    return msgs, decode_step(data)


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
    sensor, truth = (bytes(m.get_msgbuf()) for m in parser.parse(encode_step(codec, make_step(fix=False, battery=False))))
    assert decode_step(sensor + truth) is not None
    assert decode_step(sensor) is None
    assert decode_step(truth) is None
    assert decode_step(b"") is None
    _, other_truth = (bytes(m.get_msgbuf()) for m in parser.parse(encode_step(codec, make_step(fix=False, battery=False, t=1))))
    assert decode_step(sensor + other_truth) is None


def test_decode_skips_a_frame_with_a_bad_crc():
    data = bytearray(encode_step(Codec(250, 0), make_step(fix=False, battery=False)))
    data[-1] ^= 0xFF  # the ground truth's CRC
    assert decode_step(bytes(data)) is None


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
    ((sysid, t, back, armed_back),), dropped = actuator_answers(data)
    assert dropped == 0
    assert (sysid, t) == (3, 987_654_321)
    assert armed_back is armed
    assert len(back) == NUM_CONTROLS
    assert back[:4] == f32(controls)
    assert back[4:] == [0.0] * (NUM_CONTROLS - 4)


def test_actuators_lockstep_flag():
    codec = Codec(3, 1)
    msg = DatagramParser().parse(encode_actuators(codec, 1, [0.0] * 4, False))[0]
    assert msg.flags & mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP


def test_host_answer_is_each_cobots_frame_by_its_system_id():
    """A host's answer concatenates its Cobots' frames; other messages in it are not answers."""
    codecs = {sysid: Codec(sysid, 1) for sysid in (4, 5, 9)}
    hb = codecs[5].encode(codecs[5].mav.heartbeat_encode(2, 12, 0, 0, 0))
    data = b"".join(encode_actuators(codecs[s], 40_000, [0.1 * s], s == 5) for s in (4, 5, 9)) + hb
    answers, dropped = actuator_answers(data)
    assert [(s, t, armed) for s, t, _, armed in answers] == [(4, 40_000, False), (5, 40_000, True), (9, 40_000, False)]
    assert [c[0] for *_, c, _ in answers] == f32([0.4, 0.5, 0.9])
    assert dropped == 0
    assert actuator_answers(b"") == ([], 0)


def test_host_answer_drops_and_counts_bad_frames():
    codec = Codec(4, 1)
    good = encode_actuators(codec, 8, [0.2], False)
    bad = bytearray(encode_actuators(codec, 8, [0.3], False))
    bad[12] ^= 0x01
    answers, dropped = actuator_answers(bytes(bad) + good + b"\x01\x02garbage")
    assert [(s, t) for s, t, *_ in answers] == [(4, 8)]
    assert dropped == 2  # the bad CRC, and the garbage after the frames


def test_sensor_batch_carries_each_datagram_unchanged():
    codec = Codec(250, 0)
    steps = [(1, encode_step(codec, make_step())), (2, encode_step(codec, make_step(fix=False, battery=False))),
             (200, b"")]
    batch = encode_batch(steps)
    assert decode_batch(batch) == steps
    assert decode_batch(b"") == []
    assert decode_step(decode_batch(batch)[1][1]).fix is None


@pytest.mark.parametrize("cut", [1, 2, 10, 21])
def test_cut_sensor_batch_is_refused(cut):
    batch = encode_batch([(1, b"x" * 20), (2, b"y" * 20)])
    with pytest.raises(BatchError, match="offset"):
        decode_batch(batch[:-cut])


def test_overrunning_sensor_batch_is_refused():
    with pytest.raises(BatchError, match="claims 500 bytes"):
        decode_batch(bytes([7, 0xF4, 0x01]) + b"z" * 10)


def test_the_docking_face_reading_travels_in_the_step():
    step = make_step()
    step.dock = DockSense(0.0123, 0.004, 0.02, 35.5, 7, True, 12)
    msgs, back = roundtrip(step)
    assert msgs[-1].get_msgId() == mav.MAVLINK_MSG_ID_SS_DOCK_SENSE
    d = back.dock
    assert (d.gap, d.lateral, d.angle, d.joint_force) == (f32(0.0123), f32(0.004), f32(0.02), f32(35.5))
    assert (d.partner, d.contact, d.latched) == (7, True, 12)


def test_no_face_in_reach_no_docking_frame():
    msgs, back = roundtrip(make_step())
    assert mav.MAVLINK_MSG_ID_SS_DOCK_SENSE not in [m.get_msgId() for m in msgs] and back.dock is None


def test_a_docking_reading_of_another_step_is_ignored():
    step = make_step()
    step.dock = DockSense(0.01, 0.0, 0.0, float("nan"), 2, False, 0)
    data = encode_step(Codec(250, 0), step)
    late = make_step(t=step.time_usec + 4000)
    other = encode_step(Codec(250, 0), late)
    dock_frame = data[len(encode_step(Codec(250, 0), make_step())):]
    assert decode_step(other + dock_frame).dock is None


def test_the_docking_magnets_power_rides_in_control_9():
    frame = encode_actuators(Codec(3, 1), 1000, [0.5] * 4, True, pem_powered=True)
    (sysid, t, controls, armed), = actuator_answers(frame)[0]
    assert controls[PEM_CHANNEL] == 1.0 and PEM_CHANNEL == 8 and controls[:4] == [0.5] * 4
    (_, _, controls, _), = actuator_answers(encode_actuators(Codec(3, 1), 1000, [0.5] * 4, True))[0]
    assert controls[PEM_CHANNEL] == 0.0
