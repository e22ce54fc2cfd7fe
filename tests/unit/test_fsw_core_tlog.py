"""Telemetry logs: the .tlog record format, read back by pymavlink (as mavlogdump does) and by us."""

import logging
import os
import struct

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from fsw.core.dialect import shapeshifter  # noqa: E402
from fsw.core.mavlink import Codec, mav  # noqa: E402
from fsw.core.tlog import FLUSH_INTERVAL_USEC, TlogError, TlogWriter, read_tlog  # noqa: E402

EPOCH_USEC = 1_760_000_000_000_000  # 2025-10-09, a plausible wall clock at the start of a run


def _frames(codec: Codec) -> list[bytes]:
    """MAVLink2 frames of common messages and of our dialect's own (SS_NODE_STATUS, id 53000)."""
    m = codec.mav
    return [
        codec.encode(m.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, mav.MAV_STATE_STANDBY)),
        codec.encode(m.attitude_encode(4, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0)),
        codec.encode(m.ss_node_status_encode(8000, 0, 1, 0, 0, 1.5, 90, 0, 0)),
        codec.encode(m.local_position_ned_encode(12, 1.0, 2.0, -3.0, 0.0, 0.0, 0.0)),
    ]


def _write_log(path, frames, step_usec=4000):
    writer = TlogWriter(path, EPOCH_USEC)
    for k, frame in enumerate(frames):
        writer.write(k * step_usec, frame)
    writer.close()
    return [EPOCH_USEC + k * step_usec for k in range(len(frames))]


def _pymavlink_messages(path):
    conn = mavutil.mavlink_connection(str(path))
    msgs = []
    while (msg := conn.recv_match()) is not None:
        msgs.append(msg)
    conn.close()
    return msgs


def test_a_record_is_a_big_endian_stamp_then_one_frame(tmp_path):
    frames = _frames(Codec(1, 1))[:2]
    stamps = _write_log(tmp_path / "a.tlog", frames)
    data = (tmp_path / "a.tlog").read_bytes()
    expected = b"".join(struct.pack(">Q", s) + f for s, f in zip(stamps, frames))
    assert data == expected


def test_pymavlink_reads_every_record_with_our_stamp(tmp_path):
    path = tmp_path / "cobot-1.tlog"
    stamps = _write_log(path, _frames(Codec(1, 1)))
    msgs = _pymavlink_messages(path)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT", "ATTITUDE", "UNKNOWN_53000", "LOCAL_POSITION_NED"]
    assert [m._timestamp for m in msgs] == [s * 1.0e-6 for s in stamps]  # pymavlink's own arithmetic
    assert msgs[3].x == 1.0 and msgs[0].get_srcSystem() == 1


def test_pymavlink_told_our_dialect_decodes_its_messages(tmp_path, monkeypatch):
    path = tmp_path / "cobot-1.tlog"
    stamps = _write_log(path, _frames(Codec(1, 1)))
    monkeypatch.setattr(mavutil, "mavlink", shapeshifter)
    node = mavutil.mavlink_connection(str(path)).recv_match(type="SS_NODE_STATUS")
    assert node.battery_remaining == 90 and node.altitude == 1.5
    assert node._timestamp == stamps[2] * 1.0e-6


def test_our_reader_round_trips_frames_and_stamps(tmp_path):
    path = tmp_path / "cobot-1.tlog"
    codec = Codec(1, 1)
    v1 = codec.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0).pack(codec.mav, force_mavlink1=True)
    signer = Codec(2, 1)
    signer.mav.signing.secret_key = bytes(range(32))
    signer.mav.signing.sign_outgoing = True
    signed = signer.encode(signer.mav.system_time_encode(0, 1234))
    stamps = _write_log(path, _frames(codec) + [v1, signed])
    tlog = read_tlog(path)
    assert not tlog.truncated and tlog.dropped == 0
    assert [r.stamp_usec for r in tlog.records] == stamps
    assert [r.msg.get_type() for r in tlog.records] == [
        "HEARTBEAT", "ATTITUDE", "SS_NODE_STATUS", "LOCAL_POSITION_NED", "HEARTBEAT", "SYSTEM_TIME"]
    assert tlog.records[5].msg.time_boot_ms == 1234


def test_unknown_ids_and_bad_checksums_are_dropped_not_fatal(tmp_path):
    path = tmp_path / "cobot-1.tlog"
    good = _frames(Codec(1, 1))[0]
    unknown = bytearray(good)
    unknown[7:10] = (60000).to_bytes(3, "little")  # an id outside the dialect (its checksum is wrong too)
    _write_log(path, [bytes(unknown), good])
    tlog = read_tlog(path)
    assert [r.msg.get_type() for r in tlog.records] == ["HEARTBEAT"]
    assert tlog.dropped == 1


def test_a_truncated_last_record_is_tolerated(tmp_path):
    path = tmp_path / "cobot-1.tlog"
    frames = _frames(Codec(1, 1))
    _write_log(path, frames)
    data = path.read_bytes()
    last = 8 + len(frames[-1])
    for cut in (2, last - 10, last - 3):  # in the checksum, in the header, in the stamp of the last record
        path.write_bytes(data[:-cut])
        tlog = read_tlog(path)
        assert tlog.truncated
        assert [r.msg.get_type() for r in tlog.records] == ["HEARTBEAT", "ATTITUDE", "SS_NODE_STATUS"]


def test_a_file_that_is_not_a_tlog_is_an_error(tmp_path):
    path = tmp_path / "cobot-1.tlog"
    path.write_bytes(b"\x00" * 8 + b"this is not MAVLink")
    with pytest.raises(TlogError, match="not a MAVLink telemetry log"):
        read_tlog(path)
    with pytest.raises(TlogError, match="missing.tlog"):
        read_tlog(tmp_path / "missing.tlog")


def test_writes_are_buffered_and_flushed_every_second_of_sim_time(tmp_path):
    path = tmp_path / "cobot-1.tlog"
    frame = _frames(Codec(1, 1))[0]
    writer = TlogWriter(path, EPOCH_USEC)
    writer.write(0, frame)
    writer.write(FLUSH_INTERVAL_USEC - 1, frame)
    assert path.read_bytes() == b""
    writer.write(FLUSH_INTERVAL_USEC, frame)
    assert len(read_tlog(path).records) == 3
    writer.write(FLUSH_INTERVAL_USEC + 1, frame)
    writer.close()
    assert len(read_tlog(path).records) == 4
    writer.write(FLUSH_INTERVAL_USEC + 2, frame)  # after close: ignored
    writer.close()
    assert len(read_tlog(path).records) == 4


def test_a_log_that_cannot_be_opened_is_disabled_with_one_warning(tmp_path, caplog):
    (tmp_path / "logs").write_text("a file where the folder should be")
    with caplog.at_level(logging.WARNING, logger="tlog"):
        writer = TlogWriter(tmp_path / "logs" / "cobot-1.tlog", EPOCH_USEC)
        writer.write(0, b"\xfd")
        writer.close()
    assert not writer.enabled
    assert len(caplog.records) == 1


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_write_error_is_logged_once_and_disables_the_log(caplog):
    frame = _frames(Codec(1, 1))[0]
    with caplog.at_level(logging.WARNING, logger="tlog"):
        writer = TlogWriter("/dev/full", EPOCH_USEC)
        assert writer.enabled
        for k in range(5):
            writer.write(k * FLUSH_INTERVAL_USEC, frame)  # each write is due for a flush
        writer.close()
    assert not writer.enabled
    assert len(caplog.records) == 1 and "disabled" in caplog.records[0].getMessage()
