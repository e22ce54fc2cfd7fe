"""Bundle agents on a simulated network of contacts (seeded loss, no radio): custody hop by hop,
epidemic and spray-and-wait, duplicates, the quota, expiry, status reports, bad input, restart."""

from __future__ import annotations

import random

import pytest

from fsw.dtn import cbor
from fsw.dtn.agent import ACK, BUNDLE, EVERY_CONTACT, MAX_RTO_MS, Agent, RetransmitTimer, decode_frame, encode_frame
from fsw.dtn.bundle import (
    BlockFlag, BundleFlag, CanonicalBlock, CreationTimestamp, ReasonCode, Status, decode_bundle, decode_status_report,
    encode_bundle, endpoint, forwarded, make_bundle,
)
from fsw.dtn.routing import EPIDEMIC, SPRAY
from fsw.dtn.store import BundleStore

T0 = 800_000_000_000  # DTN time, ms
STEP_MS = 100
HOUR = 3_600_000


class Net:
    """Agents and the contacts between them, stepped on DTN time; each frame is lost with `loss`."""

    def __init__(self, names, mode=EPIDEMIC, loss=0.0, seed=1, quota=10_000_000, stores=None):
        self.now = T0
        self.loss = loss
        self.rng = random.Random(seed)
        self.links: set[frozenset[str]] = set()
        self.delivered: dict[str, list] = {n: [] for n in names}
        self.queue: list[tuple[str, str, bytes]] = []
        self.agents = {n: self._agent(n, mode, (stores or {}).get(n) or BundleStore(":memory:", quota)) for n in names}

    def _agent(self, name, mode, store):
        return Agent(name, store, lambda peer, frame, me=name: self.queue.append((me, peer, frame)),
                     self.delivered[name].append, mode=mode)

    def link(self, a, b, up=True):
        pair = frozenset((a, b))
        if up:
            self.links.add(pair)
        else:
            self.links.discard(pair)
            for x, y in ((a, b), (b, a)):
                self.agents[x].contact_lost(y)

    def run(self, seconds: float) -> None:
        for _ in range(int(seconds * 1000 / STEP_MS)):
            for name, agent in self.agents.items():
                agent.contacts = {next(iter(p - {name})) for p in self.links if name in p}
                agent.tick(self.now)
            queue, self.queue = self.queue, []
            for src, dst, frame in queue:
                for to in ([n for n in self.agents if frozenset((src, n)) in self.links] if dst == EVERY_CONTACT else [dst]):
                    if frozenset((src, to)) in self.links and self.rng.random() >= self.loss:
                        self.agents[to].on_frame(src, frame, self.now)
            self.now += STEP_MS

    def payloads(self, name):
        return [b.payload for b in self.delivered[name] if not b.primary.flags & BundleFlag.ADMIN_RECORD]

    def reports(self, name):
        return [decode_status_report(b.payload) for b in self.delivered[name] if b.primary.flags & BundleFlag.ADMIN_RECORD]


def submit(net, src, dst, n, lifetime=HOUR, flags=0):
    for i in range(n):
        net.agents[src].submit("science", endpoint(dst, "science"), f"{src}-{i}".encode(), net.now + i, lifetime, flags=flags)


def chain(mode=EPIDEMIC, loss=0.0):
    net = Net(["cobot-1", "cobot-2", "homebase"], mode, loss)
    net.link("cobot-1", "cobot-2")
    net.link("cobot-2", "homebase")
    return net


def test_bundles_cross_a_chain_of_contacts_and_each_arrives_once():
    net = chain()
    submit(net, "cobot-1", "homebase", 20)
    net.run(20)
    assert sorted(net.payloads("homebase")) == sorted(f"cobot-1-{i}".encode() for i in range(20))
    a = net.agents["cobot-1"].counters
    assert a.forwarded == 20 and net.agents["homebase"].counters.delivered == 20


def test_thirty_percent_loss_costs_retransmissions_not_bundles():
    net = chain(loss=0.3)
    submit(net, "cobot-1", "homebase", 30)
    net.run(60)
    assert sorted(net.payloads("homebase")) == sorted(f"cobot-1-{i}".encode() for i in range(30))  # exactly once
    sender = net.agents["cobot-1"].counters
    assert sender.sent > sender.forwarded  # lost bundles and acknowledgements were sent again
    assert net.agents["cobot-2"].counters.duplicates > 0  # a resent bundle whose ack was lost


def test_a_partitioned_node_keeps_its_bundles_until_a_contact_returns():
    net = chain()
    net.link("cobot-1", "cobot-2", up=False)
    submit(net, "cobot-1", "homebase", 5)
    net.run(30)
    assert net.payloads("homebase") == [] and len(net.agents["cobot-1"].held()) == 5
    net.link("cobot-1", "cobot-2")
    net.run(10)
    assert len(net.payloads("homebase")) == 5


def test_with_a_summary_vector_a_contact_is_not_sent_what_it_has():
    net = chain()
    submit(net, "cobot-1", "homebase", 10)
    net.run(20)
    sent = net.agents["cobot-1"].counters.sent
    net.run(20)
    assert net.agents["cobot-1"].counters.sent == sent == 10


def test_spray_and_wait_halves_the_copies_and_the_last_copy_waits_for_the_destination():
    net = Net(["cobot-1", "cobot-2", "cobot-3", "homebase"], mode=SPRAY)
    submit(net, "cobot-1", "homebase", 1)
    net.link("cobot-1", "cobot-2")
    net.run(5)
    assert [h.copies for h in net.agents["cobot-1"].held()] == [4]
    assert [h.copies for h in net.agents["cobot-2"].held()] == [4]
    net.link("cobot-1", "cobot-2", up=False)
    net.link("cobot-2", "cobot-3")
    net.run(5)
    assert [h.copies for h in net.agents["cobot-3"].held()] == [2]
    net.link("cobot-2", "cobot-3", up=False)
    net.link("cobot-3", "homebase")
    net.run(5)
    assert len(net.payloads("homebase")) == 1 and net.agents["cobot-3"].held() == []  # delivered: released


def test_a_full_quota_refuses_the_bundle_and_says_so_the_sender_keeps_it():
    net = Net(["cobot-1", "cobot-2"], quota=10_000_000)
    net.agents["cobot-2"].store = BundleStore(":memory:", quota_bytes=400)  # a report fits, 1 kB of science not
    net.agents["cobot-1"].submit("science", endpoint("homebase", "science"), bytes(1000), net.now, HOUR,
                                 flags=BundleFlag.REPORT_DELETION)
    net.link("cobot-1", "cobot-2")
    net.run(5)
    assert net.agents["cobot-2"].counters.refused >= 1 and len(net.agents["cobot-1"].held()) == 1
    (report,) = {(r.reason, r.asserts(Status.DELETED)) for r in net.reports("cobot-1")}
    assert report == (ReasonCode.DEPLETED_STORAGE, True)  # the report came back to its source


def test_an_expired_bundle_is_deleted_with_a_report():
    net = Net(["cobot-1"])
    submit(net, "cobot-1", "homebase", 1, lifetime=2000, flags=BundleFlag.REPORT_DELETION | BundleFlag.STATUS_TIME)
    net.run(3)
    assert net.agents["cobot-1"].held() == [] and net.agents["cobot-1"].counters.expired == 1
    (report,) = net.reports("cobot-1")
    assert report.reason == ReasonCode.LIFETIME_EXPIRED and report.items[Status.DELETED].time is not None


def test_delivery_and_reception_are_reported_when_asked():
    net = chain()
    submit(net, "cobot-1", "homebase", 1, flags=BundleFlag.REPORT_DELIVERY | BundleFlag.REPORT_RECEPTION)
    net.run(20)
    statuses = sorted(s.name for r in net.reports("cobot-1") for s in Status if r.asserts(s))
    assert statuses == ["DELIVERED", "RECEIVED", "RECEIVED"]  # each node that received it says so, then delivery


def reports_held(agent):
    """The status reports an agent has made and holds to send."""
    return [decode_status_report(decode_bundle(agent.store.data(h.key)).payload) for h in agent.held()
            if decode_bundle(agent.store.data(h.key)).primary.flags & BundleFlag.ADMIN_RECORD]


def frame_of(bundle):
    return encode_frame(BUNDLE, encode_bundle(bundle), 1)


def test_bad_input_is_counted_and_dropped_and_the_agent_goes_on():
    net = chain()
    hub = net.agents["cobot-2"]
    good = make_bundle(endpoint("cobot-1", "science"), endpoint("homebase", "science"), b"x", CreationTimestamp(T0, 0), HOUR)
    wire = bytearray(encode_bundle(good))
    wire[-3] ^= 0xFF  # the payload block's CRC no longer matches
    for junk in (b"", b"\xff\x00", cbor.encode([9, 1]), cbor.encode([BUNDLE, b"abc", 1]), encode_frame(BUNDLE, bytes(wire), 1),
                 cbor.encode([ACK, 5]), cbor.encode([BUNDLE, encode_bundle(good)])):
        hub.on_frame("cobot-1", junk, T0)
    assert hub.counters.malformed == 7 and net.queue == []  # no acknowledgement for what did not decode
    hub.on_frame("cobot-1", frame_of(good), T0)
    assert decode_frame(net.queue[-1][2]) == [ACK, hub.held()[0].key]


@pytest.mark.parametrize("flags,deleted", [(BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE, True),
                                           (BlockFlag.DISCARD_IF_UNPROCESSABLE, False), (0, False)])
def test_an_unknown_block_is_handled_as_its_flags_say(flags, deleted):
    net = chain()
    hub = net.agents["cobot-2"]
    unknown = CanonicalBlock(192, 2, b"\x01", flags=flags)
    b = make_bundle(endpoint("cobot-1", "science"), endpoint("homebase", "science"), b"x", CreationTimestamp(T0, 0), HOUR,
                    extensions=[unknown], flags=BundleFlag.REPORT_DELETION, report_to=endpoint("cobot-1"))
    hub.on_frame("cobot-1", frame_of(b), T0)
    assert decode_frame(net.queue[0][2])[0] == ACK  # taken, or deleted as the RFC asks: not to be sent again
    to_homebase = [h for h in hub.held() if h.destination == endpoint("homebase", "science").uri]
    assert (hub.counters.deleted == 1) is deleted and (to_homebase == []) is deleted
    assert [r.reason for r in reports_held(hub)] == ([ReasonCode.BLOCK_UNSUPPORTED] if deleted else [])


def test_a_hop_limit_reached_deletes_the_bundle():
    net = chain()
    hub = net.agents["cobot-2"]
    b = make_bundle(endpoint("cobot-1", "science"), endpoint("homebase", "science"), b"x", CreationTimestamp(T0, 0), HOUR,
                    hop_limit=1)
    once = forwarded(b, endpoint("cobot-1"), 0)
    hub.on_frame("cobot-1", frame_of(once), T0)
    assert hub.counters.deleted == 0  # one hop of one: still within it
    hub.on_frame("cobot-1", frame_of(forwarded(once, endpoint("cobot-1"), 0)), T0)
    assert hub.counters.deleted == 1


def test_a_node_restarted_on_its_store_forwards_what_it_held(tmp_path):
    path = tmp_path / "cobot-1.sqlite"
    net = chain()
    net.agents["cobot-1"] = net._agent("cobot-1", EPIDEMIC, BundleStore(path, 10_000_000))
    net.link("cobot-1", "cobot-2", up=False)
    submit(net, "cobot-1", "homebase", 5)
    net.run(1)
    net.agents["cobot-1"] = net._agent("cobot-1", EPIDEMIC, BundleStore(path, 10_000_000))  # killed, started again
    net.link("cobot-1", "cobot-2")
    net.run(10)
    assert len(net.payloads("homebase")) == 5


def test_a_bad_routing_mode_is_refused():
    with pytest.raises(ValueError, match="routing mode"):
        Agent("cobot-1", BundleStore(":memory:", 100), lambda p, f: None, lambda b: None, mode="flood")


def test_a_relay_does_not_send_a_bundle_back_to_the_contact_it_came_from():
    net = chain()
    submit(net, "cobot-1", "homebase", 10)
    net.run(20)
    assert net.agents["cobot-2"].counters.sent == 10  # to the homebase only, never back to cobot-1
    assert net.agents["cobot-1"].counters.duplicates == 0


def test_a_bundle_larger_than_a_contact_carries_crosses_in_fragments_and_is_delivered_whole_once():
    net = chain()
    for agent in net.agents.values():
        agent.max_bundle_bytes = 1000
    payload = bytes(range(256)) * 20  # 5 kB
    net.agents["cobot-1"].submit("science", endpoint("homebase", "science"), payload, net.now, HOUR,
                                 flags=BundleFlag.REPORT_DELIVERY)
    net.run(20)
    assert net.payloads("homebase") == [payload]
    assert net.agents["cobot-1"].counters.fragmented == 1
    # the fragments are released once the bundle is whole (what it holds is its report, an epidemic copy)
    assert [h.destination for h in net.agents["homebase"].held()] == ["dtn://cobot-1/"]
    (report,) = net.reports("cobot-1")
    assert report.subject.fragment_offset is None  # the report names the whole bundle


def test_fragments_held_for_a_node_survive_its_restart(tmp_path):
    path = tmp_path / "homebase.sqlite"
    net = chain()
    for agent in net.agents.values():
        agent.max_bundle_bytes = 1000
    net.agents["homebase"] = net._agent("homebase", EPIDEMIC, BundleStore(path, 10_000_000))
    net.agents["cobot-1"].submit("science", endpoint("homebase", "science"), bytes(5000), net.now, HOUR)
    for _ in range(100):  # until some fragments are at the homebase, not all
        net.run(0.1)
        if net.agents["homebase"].held():
            break
    assert net.payloads("homebase") == []
    net.agents["homebase"] = net._agent("homebase", EPIDEMIC, BundleStore(path, 10_000_000))  # killed, started again
    net.run(20)
    assert net.payloads("homebase") == [bytes(5000)]


def test_a_bundle_that_must_not_be_fragmented_waits_for_a_contact_that_carries_it():
    net = chain()
    net.agents["cobot-1"].max_bundle_bytes = 1000
    net.agents["cobot-1"].submit("science", endpoint("homebase", "science"), bytes(5000), net.now, HOUR,
                                 flags=BundleFlag.MUST_NOT_FRAGMENT)
    net.run(10)
    assert net.payloads("homebase") == [] and len(net.agents["cobot-1"].held()) == 1
    net.agents["cobot-1"].max_bundle_bytes = None
    net.run(10)
    assert net.payloads("homebase") == [bytes(5000)]


def test_a_summary_larger_than_a_radio_frame_goes_in_several():
    frames = []
    agent = Agent("cobot-1", BundleStore(":memory:", 100_000_000), lambda peer, frame: frames.append(frame), lambda b: None)
    for i in range(5000):
        agent.store.remember(f"dtn://cobot-9/x {T0} {i}  ", T0 + HOUR)
    agent.contacts.add("cobot-2")
    agent.tick(T0)
    summaries = [decode_frame(f) for f in frames]
    assert [len(s[1]) // 8 for s in summaries] == [4096, 904]
    other = Agent("cobot-2", BundleStore(":memory:", 1000), lambda peer, frame: None, lambda b: None)
    for f in frames:
        other.on_frame("cobot-1", f, T0)
    assert len(other._peer_has["cobot-1"]) == 5000  # each adds to what cobot-1 is known to have


def test_the_retransmission_time_out_follows_the_measured_round_trip_never_below_its_floor():
    timer = RetransmitTimer(2000)
    assert timer.rto_ms == 2000
    timer.sample(100)
    assert timer.rto_ms == 2000  # 100 + 4 x 50: the floor holds
    for _ in range(20):
        timer.sample(3000)
    assert 3000 < timer.rto_ms < 5000  # a slow link: waited for, not sent copies
    timer.sample(10**9)
    assert timer.rto_ms == MAX_RTO_MS


def test_a_bundle_queued_behind_others_is_timed_from_when_it_leaves():
    frames = []
    agent = Agent("cobot-1", BundleStore(":memory:", 1_000_000), lambda peer, frame: frames.append(frame), lambda b: None)
    agent.contacts.add("cobot-2")
    agent.submit("science", endpoint("homebase", "science"), b"x", T0, HOUR)
    agent.send_delay_ms = 5000  # the radio's queue takes 5 s to drain
    agent.tick(T0)
    sent = agent.counters.sent
    agent.tick(T0 + 3000)  # past retransmit_ms after it was handed over, before it left the queue
    assert agent.counters.sent == sent
    agent.tick(T0 + 7100)
    assert agent.counters.sent == sent + 1


def test_a_bundle_fragmented_for_one_contact_is_not_fragmented_again_for_the_next_in_the_same_tick():
    net = Net(["cobot-1", "cobot-2", "cobot-3", "homebase"])
    for a, b in (("cobot-1", "cobot-2"), ("cobot-1", "cobot-3"), ("cobot-2", "homebase")):
        net.link(a, b)
    net.agents["cobot-1"].max_bundle_bytes = 1000
    net.agents["cobot-1"].submit("logs", endpoint("homebase", "logs"), bytes(5000), net.now, HOUR)
    net.run(20)
    assert net.payloads("homebase") == [bytes(5000)] and net.agents["cobot-1"].counters.fragmented == 1
