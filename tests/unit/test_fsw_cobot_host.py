"""The Cobot host: isolated Cobots in one process, one batched step in and one answer out, and a
Cobot that raises stopped alone."""

import pytest

from fsw.cobot.host import CobotHost
from fsw.cobot.node import CobotNode
from fsw.core.mavlink import Codec, DatagramParser, mav
from hil.contract import actuator_answers, encode_batch, encode_step
from tests.unit.test_hil_contract import make_step

SIM = Codec(251, 0)
STEP_US = 4000


def batch(sysids, t):
    return encode_batch((sysid, encode_step(SIM, make_step(t=t))) for sysid in sysids)


def answered(answer):
    answers, dropped = actuator_answers(answer)
    assert dropped == 0
    return [(sysid, t) for sysid, t, *_ in answers]


class RaisingCobot(CobotNode):
    """Cobot 2's flight software raises from its third step on (in `step` or in `after_step`)."""
    where = "step"

    def step(self, datagram):
        frame = super().step(datagram)
        if self.sysid == 2 and self.where == "step" and self._time_usec >= 2 * STEP_US:
            raise ZeroDivisionError("injected")
        return frame

    def after_step(self):
        if self.sysid == 2 and self.where == "after" and self._time_usec >= 2 * STEP_US:
            raise ZeroDivisionError("injected")
        return super().after_step()


@pytest.fixture
def host(tmp_path):
    h = CobotHost([1, 2, 3], tmp_path)
    yield h
    h.close()


def test_each_hosted_cobot_answers_its_own_step(host):
    assert host.name == "host-1"
    assert answered(host.step(batch([1, 2, 3], 0))) == [(1, 0), (2, 0), (3, 0)]
    assert answered(host.step(batch([3, 1], STEP_US))) == [(3, STEP_US), (1, STEP_US)]


def test_hosted_cobots_share_no_state(host, tmp_path):
    one, two = host.cobots[1], host.cobots[2]
    assert one.fsw.p is not two.fsw.p and one.endpoint.codec is not two.endpoint.codec
    one.fsw.p.set("MPC_XY_CRUISE", 1.5)
    assert two.fsw.p["MPC_XY_CRUISE"] != 1.5
    assert (one.fsw.p["MAV_SYS_ID"], two.fsw.p["MAV_SYS_ID"]) == (1, 2)
    assert (tmp_path / "state" / "cobot-1.params.json").exists() and (tmp_path / "state" / "cobot-2.params.json").exists()
    assert one.radio is not two.radio and one.radio.mesh.rx.rng.random() != two.radio.mesh.rx.rng.random()
    host.step(batch([1, 2], 0))
    host.after_step()
    seq_two = two.endpoint.codec.mav.seq
    frame = one.endpoint.codec.encode(one.endpoint.codec.mav.heartbeat_encode(2, 12, 0, 0, 0))
    assert DatagramParser().parse(frame)[0].get_srcSystem() == 1
    assert two.endpoint.codec.mav.seq == seq_two  # each Cobot counts its own MAVLink sequence
    host.close()
    assert (tmp_path / "logs" / "cobot-1.tlog").stat().st_size > 0
    assert (tmp_path / "logs" / "cobot-2.tlog").stat().st_size > 0


@pytest.mark.parametrize("where", ["step", "after"])
def test_a_cobot_that_raises_stops_alone(tmp_path, where):
    RaisingCobot.where = where
    host = CobotHost([1, 2, 3], tmp_path, RaisingCobot)
    stopped = []
    host.on_failure = stopped.append
    try:
        for k in range(2):
            assert answered(host.step(batch([1, 2, 3], k * STEP_US))) == [(1, k * STEP_US), (2, k * STEP_US), (3, k * STEP_US)]
            host.after_step()
        answer = host.step(batch([1, 2, 3], 2 * STEP_US))
        host.after_step()
        expected = [(1, 2 * STEP_US), (3, 2 * STEP_US)] if where == "step" else [(1, 2 * STEP_US), (2, 2 * STEP_US), (3, 2 * STEP_US)]
        assert answered(answer) == expected
        assert stopped == [2] and sorted(host.cobots) == [1, 3]
        assert host.failed == {2: "ZeroDivisionError: injected"}
        # later steps: cobot 2 is not stepped any more, the others are
        assert answered(host.step(batch([1, 2, 3], 3 * STEP_US))) == [(1, 3 * STEP_US), (3, 3 * STEP_US)]
        assert host.strays == 1
    finally:
        host.close()


def test_a_bad_batch_is_counted_and_answered_with_nothing(host):
    assert host.step(batch([1], 0)[:-5]) == b""
    assert host.bad_batches == 1
    assert answered(host.step(batch([1], STEP_US))) == [(1, STEP_US)]


def test_a_datagram_that_is_not_a_step_is_counted_by_its_cobot(host):
    assert answered(host.step(encode_batch([(1, b"\x00" * 20), (2, encode_step(SIM, make_step(t=0)))]))) == [(2, 0)]
    assert host.cobots[1].bad_steps == 1


def test_status_once_per_simulated_second(host):
    seen = []
    for k in range(0, 600):
        host.step(batch([1, 2], k * STEP_US))
        seen += [(cobot.sysid, k * STEP_US) for cobot, _ in host.after_step()]
    assert seen == [(1, 0), (2, 0), (1, 1_000_000), (2, 1_000_000), (1, 2_000_000), (2, 2_000_000)]


def test_a_host_needs_distinct_cobots(tmp_path):
    with pytest.raises(ValueError, match="distinct"):
        CobotHost([1, 1], tmp_path)
    with pytest.raises(ValueError, match="distinct"):
        CobotHost([], tmp_path)


def test_status_frames_name_their_cobot(host):
    host.step(batch([2], 0))
    ((cobot, frames),) = host.after_step()
    status = [m for m in DatagramParser().parse(frames) if m.get_msgId() == mav.MAVLINK_MSG_ID_SS_NODE_STATUS]
    assert cobot.sysid == 2 and status[0].sysid == 2


def test_each_hosted_cobot_runs_a_bundle_agent_on_its_radio_with_its_own_store(host, tmp_path):
    one, two = host.cobots[1], host.cobots[2]
    assert one.dtn.agent.store is not two.dtn.agent.store and one.dtn.mesh is one.radio.mesh
    assert (tmp_path / "dtn" / "cobot-1.sqlite").exists() and (tmp_path / "dtn" / "cobot-2.sqlite").exists()
    assert one.dtn.agent.store.quota == one.fsw.p["SS_DTN_QUOTA"] * 1024
    host.step(batch([1, 2, 3], 0))
    status = one.endpoint.telemetry.builders[mav.MAVLINK_MSG_ID_SS_DTN_STATUS]()
    assert (status.stored, status.quota, status.malformed) == (0, one.dtn.agent.store.quota, 0)
    assert mav.MAVLINK_MSG_ID_SS_DTN_STATUS in one.endpoint.telemetry.intervals  # streamed to ground control
