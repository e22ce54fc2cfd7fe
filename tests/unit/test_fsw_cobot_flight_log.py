"""Each flight's telemetry log, from arming to disarming, sent once when the Cobot disarms."""

from fsw.cobot.flight_log import FlightLogs
from fsw.core.mavlink import Codec
from fsw.core.tlog import TlogWriter, read_tlog

CODEC = Codec(1, 1)


def frame(seq: int) -> bytes:
    return CODEC.encode(CODEC.mav.statustext_encode(6, f"record {seq}".encode()))


def test_a_flight_s_records_go_when_the_cobot_disarms_and_only_those(tmp_path):
    tlog = TlogWriter(tmp_path / "cobot-1.tlog", 0)
    sent = []
    logs = FlightLogs(tlog, sent.append)
    for t in range(10):
        logs.update(armed=3 <= t < 7)
        tlog.write(t * 100_000, frame(t))
    assert len(sent) == 1
    flight = tmp_path / "flight.tlog"
    flight.write_bytes(sent[0])
    assert [r.msg.text for r in read_tlog(flight).records] == [f"record {t}" for t in range(3, 7)]


def test_no_log_no_flight_log(tmp_path):
    sent = []
    logs = FlightLogs(None, sent.append)
    logs.update(True)
    logs.update(False)
    assert sent == []
