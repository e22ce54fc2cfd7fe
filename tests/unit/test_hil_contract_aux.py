"""HIL contract, the auxiliary outputs and the sampler's reading: the heater's duty and the
sampler's power in HIL_ACTUATOR_CONTROLS, SS_GROUND_SENSE in a step's datagram."""

import math

import pytest

from fsw.core.mavlink import Codec, mav
from fsw.core.rotation import q_from_euler
from tests.unit.test_hil_contract import roundtrip
from hil.contract import (
    HEATER_CHANNEL, NUM_CONTROLS, PEM_CHANNEL, SAMPLER_CHANNEL, BatteryReading, DockSense, GroundSense, ImuSample,
    NavFix, SensorStep, TruthState, actuator_answers, decode_step, encode_actuators, encode_step,
)


def f32(x):
    return pytest.approx(x, rel=1e-6, abs=1e-7)


def answer(**kwargs):
    frame = encode_actuators(Codec(7, 1), 4000, [0.1, 0.2, 0.3, 0.4], True, **kwargs)
    (answers, dropped) = actuator_answers(frame)
    assert dropped == 0 and len(answers) == 1
    sysid, t, controls, armed = answers[0]
    assert (sysid, t, armed) == (7, 4000, True) and len(controls) == NUM_CONTROLS
    assert controls[:4] == f32([0.1, 0.2, 0.3, 0.4])
    return controls


def test_the_auxiliary_channels_are_controls_9_10_and_11():
    assert (PEM_CHANNEL, HEATER_CHANNEL, SAMPLER_CHANNEL) == (8, 9, 10)


def test_by_default_the_heater_and_the_sampler_are_off():
    controls = answer()
    assert controls[HEATER_CHANNEL] == 0.0 and controls[SAMPLER_CHANNEL] == 0.0 and controls[PEM_CHANNEL] == 0.0
    assert controls[4:] == [0.0] * (NUM_CONTROLS - 4)


@pytest.mark.parametrize("duty,wire", [(0.0, 0.0), (0.37, 0.37), (1.0, 1.0), (1.7, 1.0), (-0.3, 0.0),
                                       (math.inf, 0.0), (-math.inf, 0.0), (math.nan, 0.0)])
def test_the_heaters_duty_rides_on_its_channel_clamped(duty, wire):
    controls = answer(heater=duty)
    assert controls[HEATER_CHANNEL] == f32(wire)
    assert controls[SAMPLER_CHANNEL] == 0.0 and controls[PEM_CHANNEL] == 0.0


def test_the_sampler_flag_rides_on_its_channel():
    assert answer(sampler=True)[SAMPLER_CHANNEL] == 1.0
    assert answer(sampler=False)[SAMPLER_CHANNEL] == 0.0


def test_all_three_auxiliary_outputs_together_leave_the_others_alone():
    controls = answer(pem_powered=True, heater=0.5, sampler=True)
    assert controls[PEM_CHANNEL] == 1.0 and controls[HEATER_CHANNEL] == 0.5 and controls[SAMPLER_CHANNEL] == 1.0
    others = [c for i, c in enumerate(controls[4:], 4) if i not in (PEM_CHANNEL, HEATER_CHANNEL, SAMPLER_CHANNEL)]
    assert others == [0.0] * len(others)


def make_step(t=123_456_789, ground=None, dock=None):
    imu = ImuSample((0.12, -0.34, -1.352), (0.01, -0.02, 0.003), (0.25, -0.05, 0.4), 1467.25, 12.5, 3.25)
    truth = TruthState(q_from_euler(0.1, -0.05, 1.2), (0.011, -0.022, 0.033), -14.4987654, -40.0012345,
                       12.345, (1.23, -0.45, 0.67), (0.5, -0.25, 1.352))
    nav = NavFix(-14.4987651, -40.0012349, 12.34, (1.2, -0.4, 0.6), 0.03, 0.05)
    return SensorStep(t, imu, truth, nav, BatteryReading(12.345, -2.2, 1.5), dock, ground)


@pytest.mark.parametrize("kind", [mav.SS_GROUND_PAD, mav.SS_GROUND_THOLIN_SAND, mav.SS_GROUND_WATER_ICE,
                                  mav.SS_GROUND_HYDROCARBON_MUD, mav.SS_GROUND_CRYOLAVA])
def test_the_samplers_reading_travels_in_the_step(kind):
    msgs, back = roundtrip(make_step(ground=GroundSense(0.0123, kind)))
    assert msgs[-1].get_msgId() == mav.MAVLINK_MSG_ID_SS_GROUND_SENSE
    assert msgs[-1].time_usec == 123_456_789
    assert back.ground is not None
    assert back.ground.distance == f32(0.0123) and back.ground.ground == kind
    assert back.battery.temperature_c == pytest.approx(1.5, abs=0.01) and back.imu.temperature_c == f32(3.25)


def test_the_samplers_reading_travels_beside_the_docking_faces():
    dock = DockSense(0.004, 0.001, 0.01, 12.0, 241, True, 12)
    msgs, back = roundtrip(make_step(ground=GroundSense(0.03, mav.SS_GROUND_PAD), dock=dock))
    ids = [m.get_msgId() for m in msgs]
    assert mav.MAVLINK_MSG_ID_SS_DOCK_SENSE in ids and mav.MAVLINK_MSG_ID_SS_GROUND_SENSE in ids
    assert back.dock.partner == 241 and back.ground.ground == mav.SS_GROUND_PAD


def test_an_endless_fall_reads_as_no_ground_within_reach():
    _, back = roundtrip(make_step(ground=GroundSense(math.inf, mav.SS_GROUND_WATER_ICE)))
    assert back.ground.distance == math.inf


def test_a_step_without_the_samplers_reading_decodes_with_none():
    msgs, back = roundtrip(make_step())
    assert mav.MAVLINK_MSG_ID_SS_GROUND_SENSE not in [m.get_msgId() for m in msgs]
    assert back is not None and back.ground is None


def test_a_samplers_reading_of_another_step_is_ignored():
    step = make_step(ground=GroundSense(0.02, mav.SS_GROUND_CRYOLAVA))
    data = encode_step(Codec(250, 0), step)
    ground_frame = data[len(encode_step(Codec(250, 0), make_step())):]
    late = encode_step(Codec(250, 0), make_step(t=step.time_usec + 4000))
    assert decode_step(late + ground_frame).ground is None
    assert decode_step(data).ground.ground == mav.SS_GROUND_CRYOLAVA
