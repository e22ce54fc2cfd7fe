"""MAVLink codec: datagram parsing, PX4 bytewise parameter encoding, custom_mode words."""

import random
import struct

import pytest

from fsw.core.mavlink import (
    Codec, DatagramParser, WireFormat, frame_target, mav, param_value_from_wire, param_value_to_wire,
    px4_custom_mode, px4_mode_parts, split_frames,
)
from fsw.cobot.topics import NavState


@pytest.fixture
def codec():
    return Codec(7, 1)


def heartbeat(codec):
    return codec.encode(codec.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0))


def command(codec, target=(3, 4)):
    return codec.encode(codec.mav.command_long_encode(*target, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))


# --- DatagramParser ----------------------------------------------------------------------------

def test_valid_frame(codec):
    p = DatagramParser()
    msgs = p.parse(heartbeat(codec))
    assert len(msgs) == 1
    m = msgs[0]
    assert m.get_msgId() == mav.MAVLINK_MSG_ID_HEARTBEAT
    assert m.get_srcSystem() == 7 and m.get_srcComponent() == 1
    assert m.type == mav.MAV_TYPE_QUADROTOR and m.autopilot == mav.MAV_AUTOPILOT_PX4
    assert (p.received, p.dropped) == (1, 0)


def test_concatenated_frames(codec):
    p = DatagramParser()
    msgs = p.parse(heartbeat(codec) + command(codec) + heartbeat(codec))
    assert [m.get_msgId() for m in msgs] == [mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_COMMAND_LONG,
                                   mav.MAVLINK_MSG_ID_HEARTBEAT]
    assert msgs[1].param1 == 1.0
    assert (p.received, p.dropped) == (3, 0)


def test_codec_encode_all_is_concatenation():
    a, b = Codec(1, 1), Codec(1, 1)
    msgs = [a.mav.heartbeat_encode(2, 12, 0, 0, 0), a.mav.heartbeat_encode(2, 12, 0, 0, 0)]
    assert a.encode_all(msgs) == b.encode(msgs[0]) + b.encode(msgs[1])


@pytest.mark.parametrize("index", [5, 12, -1, -2])
def test_bad_crc_dropped(codec, index):
    frame = bytearray(heartbeat(codec))
    frame[index] ^= 0x5A  # a payload or CRC byte
    p = DatagramParser()
    assert p.parse(bytes(frame)) == []
    assert p.received == 0 and p.dropped >= 1


@pytest.mark.parametrize("cut", [1, 3, 10, 20])
def test_truncated_frame_dropped_and_next_datagram_parses(codec, cut):
    frame = heartbeat(codec)
    p = DatagramParser()
    assert p.parse(frame[:-cut]) == []
    assert p.dropped == 1 and p.received == 0
    # a truncated frame never swallows the start of the next datagram
    msgs = p.parse(command(codec))
    assert [m.get_msgId() for m in msgs] == [mav.MAVLINK_MSG_ID_COMMAND_LONG]
    assert (p.received, p.dropped) == (1, 1)


def test_trailing_garbage_counted(codec):
    p = DatagramParser()
    msgs = p.parse(heartbeat(codec) + b"\x01\x02")
    assert len(msgs) == 1
    assert (p.received, p.dropped) == (1, 1)


def test_empty_datagram():
    p = DatagramParser()
    assert p.parse(b"") == []
    assert (p.received, p.dropped) == (0, 0)


def test_random_bytes_never_raise_and_are_counted(codec):
    rng = random.Random(1234)
    p = DatagramParser()
    for _ in range(300):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
        assert p.parse(data) == []
    assert p.received == 0
    assert p.dropped >= 300  # every datagram had something malformed in it
    # the parser is still healthy
    assert len(p.parse(heartbeat(codec))) == 1


def test_random_bytes_with_magic_prefix(codec):
    rng = random.Random(99)
    p = DatagramParser()
    for _ in range(200):
        data = bytes([0xFD]) + bytes(rng.randrange(256) for _ in range(rng.randrange(0, 60)))
        p.parse(data)
    assert p.received == 0
    assert len(p.parse(heartbeat(codec))) == 1


def test_frame_target(codec):
    p = DatagramParser()
    cmd, hb = p.parse(command(codec, (3, 4)) + heartbeat(codec))
    assert frame_target(cmd) == (3, 4)
    assert frame_target(hb) == (0, 0)  # no target fields: broadcast
    only_system = p.parse(codec.encode(codec.mav.set_mode_encode(9, 1, 0)))[0]
    assert frame_target(only_system) == (9, 0)


# --- parameter wire encoding -------------------------------------------------------------------

@pytest.mark.parametrize("value", [0, 1, 2, 3, 250, 4001, 9999999, 2**31 - 1, -1, -2, -100, -4001,
                                   -8388608, -2**31])
def test_int_param_bytewise_roundtrip(value):
    wire = param_value_to_wire(value, mav.MAV_PARAM_TYPE_INT32)
    assert isinstance(wire, float)
    # the float's bytes are the int's bytes (PX4's bytewise encoding) ...
    assert struct.pack("<f", wire) == struct.pack("<i", value)
    # ... and they come back as the same int
    back = param_value_from_wire(wire, mav.MAV_PARAM_TYPE_INT32)
    assert back == value and type(back) is int


def test_int_param_wire_through_a_frame(codec):
    # the value survives the PARAM_VALUE frame (float32 field) end to end
    p = DatagramParser()
    for value in (4001, -1, 1, -100):
        wire = param_value_to_wire(value, mav.MAV_PARAM_TYPE_INT32)
        frame = codec.encode(codec.mav.param_value_encode(b"SYS_AUTOSTART", wire, mav.MAV_PARAM_TYPE_INT32, 10, 3))
        msg = p.parse(frame)[0]
        assert param_value_from_wire(msg.param_value, msg.param_type) == value


def test_small_int_is_not_its_float_value():
    # bytewise, 4001 is a denormal, not 4001.0: the encoding must not be a plain cast
    assert param_value_to_wire(4001, mav.MAV_PARAM_TYPE_INT32) != 4001.0
    assert param_value_to_wire(4001, mav.MAV_PARAM_TYPE_INT32) < 1e-30


@pytest.mark.parametrize("value", [0.0, 0.95, -3.5, 1e-6, 6.5, 2200.0])
def test_real32_param_is_plain_float(value):
    wire = param_value_to_wire(value, mav.MAV_PARAM_TYPE_REAL32)
    assert wire == value
    assert param_value_from_wire(wire, mav.MAV_PARAM_TYPE_REAL32) == value
    assert type(param_value_from_wire(wire, mav.MAV_PARAM_TYPE_REAL32)) is float


# --- PX4 custom mode ---------------------------------------------------------------------------

PX4_MODES = {
    NavState.MANUAL: (1, 0), NavState.ALTCTL: (2, 0), NavState.POSCTL: (3, 0),
    NavState.AUTO_READY: (4, 1), NavState.AUTO_TAKEOFF: (4, 2), NavState.AUTO_LOITER: (4, 3),
    NavState.AUTO_MISSION: (4, 4), NavState.AUTO_RTL: (4, 5), NavState.AUTO_LAND: (4, 6),
    NavState.DESCEND: (4, 6), NavState.ACRO: (5, 0), NavState.OFFBOARD: (6, 0), NavState.STABILIZED: (7, 0),
    NavState.ROLL: (16, 1), NavState.PAIR_FOLLOW: (16, 2),  # the dialect's main mode, beyond PX4's
}


def test_nav_states_match_px4_numbers():
    assert {s: s.px4_mode for s in NavState} == PX4_MODES


@pytest.mark.parametrize("state", list(NavState), ids=lambda s: s.name)
def test_custom_mode_roundtrip(state):
    main, sub = PX4_MODES[state]
    word = px4_custom_mode(main, sub)
    assert word == (main << 16) | (sub << 24)
    assert word & 0xFFFF == 0
    assert px4_mode_parts(word) == (main, sub)


@pytest.mark.parametrize("main,sub,word", [
    (4, 3, 0x03040000), (4, 2, 0x02040000), (4, 6, 0x06040000), (4, 5, 0x05040000),
    (4, 4, 0x04040000), (4, 1, 0x01040000), (1, 0, 0x00010000), (2, 0, 0x00020000),
    (3, 0, 0x00030000), (5, 0, 0x00050000), (6, 0, 0x00060000), (7, 0, 0x00070000),
])
def test_custom_mode_known_words(main, sub, word):
    assert px4_custom_mode(main, sub) == word
    assert px4_mode_parts(word) == (main, sub)


def test_custom_mode_default_sub_and_low_bytes_ignored():
    assert px4_custom_mode(3) == 0x00030000
    assert px4_mode_parts(0x03040000 | 0xBEEF) == (4, 3)


def test_custom_mode_fits_heartbeat_field(codec):
    word = px4_custom_mode(4, 6)
    frame = codec.encode(codec.mav.heartbeat_encode(2, 12, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, word, 4))
    msg = DatagramParser().parse(frame)[0]
    assert px4_mode_parts(msg.custom_mode) == (4, 6)


def _varied_messages(codec):
    """Messages with arrays, strings, extensions and trailing zeros that MAVLink 2 cuts off."""
    m = codec.mav
    return [m.heartbeat_encode(2, 12, 81, 65536, 4), m.statustext_encode(4, b"hello there", 3, 1),
            m.param_value_encode(b"MPC_XY_P", 0.95, 9, 200, 13), m.hil_actuator_controls_encode(123, [0.1] * 16, 128, 1),
            m.battery_status_encode(0, 0, 1, 2500, [12000] + [65535] * 9, 300, -1, -1, 80),
            m.command_long_encode(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0), m.param_set_encode(1, 1, b"SYS_FAILURE_EN", 1.0, 6),
            m.mission_item_int_encode(1, 1, 3, 6, 16, 0, 1, 0, 0, 0, float("nan"), -144987654, -400012345, 12.5, 0),
            m.hil_state_quaternion_encode(5, [1, 0, 0, 0], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)]


def test_parser_gives_what_the_dialects_own_parser_gives():
    codec = Codec(7, 1)
    data = codec.encode_all(_varied_messages(codec))
    reference = mav.MAVLink(None, 0, 0)
    expected = reference.parse_buffer(data)
    got = DatagramParser().parse(data)
    assert [m.get_type() for m in got] == [m.get_type() for m in expected]
    for a, b in zip(got, expected):
        assert str(a.to_dict()) == str(b.to_dict())  # str: NaN equals NaN
        assert (a.get_msgbuf(), a.get_payload(), a.get_crc()) == (b.get_msgbuf(), b.get_payload(), b.get_crc())
        assert (a.get_srcSystem(), a.get_srcComponent(), a.get_seq()) == (b.get_srcSystem(), b.get_srcComponent(), b.get_seq())


def test_wire_frame_is_the_same_bytes_as_a_message_frame():
    """`Codec.frame` (the lockstep's hot path) writes exactly what `Codec.encode` writes."""
    a, b = Codec(9, 3), Codec(9, 3)
    for msg in _varied_messages(a):
        fields = {name: getattr(msg, name) for name in msg.get_fieldnames()}
        fmt = WireFormat(type(msg))
        assert b.frame(fmt, **fields) == a.encode(msg), msg.get_type()


def test_wire_values_of_a_cut_payload():
    codec = Codec(9, 3)
    fmt = WireFormat(mav.MAVLink_hil_actuator_controls_message)
    frames, bad, end = split_frames(codec.frame(fmt, time_usec=77, controls=[0.5] + [0.0] * 15))
    assert (len(frames), bad) == (1, 0) and len(frames[0].payload) < fmt.size  # zeros cut on the wire
    values = fmt.values(frames[0].payload)
    assert values[fmt.at["time_usec"]] == 77 and values[fmt.at["controls"]] == 0.5 and values[fmt.at["mode"]] == 0


def test_split_stops_at_what_is_not_an_unsigned_v2_frame(codec):
    frame = codec.encode(codec.mav.heartbeat_encode(2, 12, 0, 0, 0))
    frames, bad, end = split_frames(frame + b"\xfe\x09junk" + frame)
    assert (len(frames), bad, end) == (1, 0, len(frame))
    frames, bad, end = split_frames(frame[:-1])
    assert (frames, bad, end) == ([], 0, 0)
