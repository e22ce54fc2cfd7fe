"""Radio layer: mesh header, link table, faults, bandwidth queue, receiver channel, mesh routing,
and a small simulated air stepping simulation time across several nodes."""

import random
from collections import deque

import pytest

from fsw.core.faults import (
    BANDWIDTH, BLACKOUT, CORRUPTION, DUPLICATION, LATENCY, LOSS, PARTITION, Fault, FaultTable, decode_table,
    encode_table,
)
from fsw.core.mavlink import Codec, DatagramParser, mav
from fsw.core.radio import (
    BEACON, BROADCAST, CONTENTION_WINDOW_US, DATA, LINK_TIMEOUT_US, Beacon, BeaconCache, HEADER, LinkStats, MAGIC, NOMINAL_BANDWIDTH, LinkFaults, LinkStateDb, LinkTable, MeshNode,
    NeighbourTable, Packet, RadioError, RadioRx, RadioTx, Router, SeenSet, channel_rate, decode_beacon, decode_packet,
    decode_packets, encode_beacon, encode_link_stats, encode_packet, flip_bits, next_hop_of, select_relays,
)

HB = 200  # the homebase's radio node


def entry(a, b, loss=0.0, bandwidth=NOMINAL_BANDWIDTH):
    """A link-table tuple in `Link` order: a, b, loss, bandwidth, range, distance, los, environment."""
    return (a, b, loss, bandwidth, 60.0, 20.0, 1, mav.SS_RADIO_ENV_OPEN)


def link_table(*entries, now=0):
    table = LinkTable()
    table.update(entries, now)
    return table


def link_faults(*faults):
    table = FaultTable()
    for fault in faults:
        table.add(fault)
    return LinkFaults(table)


def data(tx=1, src=None, dst=2, next_hop=None, seq=0, ttl=8, payload=b"\x55" * 289, kind=DATA):
    src = tx if src is None else src
    next_hop = dst if next_hop is None else next_hop
    return encode_packet(Packet(kind, src, dst, tx, next_hop, seq, ttl, payload))


def heartbeat(codec):
    return codec.encode(codec.mav.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 0))


# --- mesh header -----------------------------------------------------------------------------------

def test_header_round_trip():
    p = Packet(DATA, 7, HB, 3, 5, 0xBEEF, 9, b"frames")
    raw = encode_packet(p)
    assert len(raw) == HEADER.size + 6 == 17
    assert decode_packet(raw) == p
    assert next_hop_of(raw) == 5


def test_header_layout():
    raw = encode_packet(Packet(BEACON, 1, 255, 2, 255, 0x0102, 3, b"\x00"))
    assert raw == bytes([MAGIC, BEACON, 1, 255, 2, 255, 0x02, 0x01, 3, 1, 0, 0])


@pytest.mark.parametrize("raw, problem", [
    (b"", "short"),
    (bytes([MAGIC, DATA, 1, 2, 1, 2, 0, 0, 8, 0]), "short"),
    (bytes([0xFD, DATA, 1, 2, 1, 2, 0, 0, 8, 0, 0]), "magic"),
    (bytes([MAGIC, 9, 1, 2, 1, 2, 0, 0, 8, 0, 0]), "kind"),
    (bytes([MAGIC, DATA, 1, 2, 1, 2, 0, 0, 8, 2, 0, 0x41]), "payload bytes"),
    (bytes([MAGIC, DATA, 1, 2, 1, 2, 0, 0, 8, 0, 0, 0x41]), "payload bytes"),
])
def test_malformed_packets(raw, problem):
    with pytest.raises(RadioError, match=problem):
        decode_packet(raw)


def test_a_step_of_packets_back_to_back_splits_by_their_headers():
    packets = [Packet(DATA, 1, 2, 1, 2, 0, 8, b"one"), Packet(BEACON, 3, 255, 3, 255, 1, 1, b"\x00"),
               Packet(DATA, 4, 2, 4, 2, 7, 8, b"")]
    assert decode_packets(b"".join(map(encode_packet, packets))) == (packets, None)
    assert decode_packets(b"") == ([], None)


@pytest.mark.parametrize("tail, problem", [
    (b"\xa1\x01\x01", "stray bytes at offset 14"),
    (data(payload=b"long")[:-1], "claims 15 bytes, 14 left"),
    (bytes([0xFD, DATA, 1, 2, 1, 2, 0, 0, 8, 0, 0]) + data(), "offset 14: bad magic"),  # nothing after it is found
])
def test_a_bad_packet_ends_the_split_and_keeps_what_came_before(tail, problem):
    first = Packet(DATA, 1, 2, 1, 2, 0, 8, b"one")
    packets, error = decode_packets(encode_packet(first) + tail)
    assert packets == [first]
    assert isinstance(error, RadioError) and problem in str(error)


@pytest.mark.parametrize("packet", [
    Packet(DATA, 256, 1, 1, 1, 0, 1, b""),
    Packet(DATA, 1, 1, 1, 1, 0x10000, 1, b""),
    Packet(DATA, 1, 1, 1, 1, 0, -1, b""),
    Packet(DATA, 1, 1, 1, 1, 0, 1, bytes(0x10000)),
])
def test_encode_rejects_out_of_range_fields(packet):
    with pytest.raises(RadioError):
        encode_packet(packet)


def test_malformed_packet_is_counted_never_raised():
    rx = RadioRx(2, seed=1)
    table = link_table(entry(1, 2))
    for junk in (b"", b"\xfd\x09garbage", data()[:-1]):
        assert rx.receive(junk, 0, table, LinkFaults()) == []
    assert rx.malformed == 3
    assert rx.stats(0) == []


def test_beacon_round_trip():
    ratios = {3: 1.0, 1: 0.5, 200: 1 / 255}
    decoded = decode_beacon(encode_beacon(ratios, relays=[3, 1]))
    assert list(decoded.ratios) == [1, 3, 200]
    assert decoded.ratios == pytest.approx(ratios, abs=0.5 / 255)
    assert decoded.relays == {1, 3}
    assert decode_beacon(encode_beacon({})) == ({}, frozenset())


@pytest.mark.parametrize("payload", [b"", b"\x00", b"\x02\x01\xff\x00", b"\x01\x01\x00\x00", b"\x00\x02\x01"])
def test_malformed_beacons(payload):
    with pytest.raises(RadioError):
        decode_beacon(payload)
    cache = BeaconCache()
    for _ in range(2):  # not kept: every node that takes it counts it
        with pytest.raises(RadioError):
            cache.decode(payload)


def test_a_beacon_is_decoded_once_for_every_node_of_a_process():
    cache = BeaconCache(capacity=2)
    payload = encode_beacon({3: 1.0, 1: 0.5}, relays=[3])
    first = cache.decode(payload)
    assert first == decode_beacon(payload)
    assert cache.decode(bytes(payload)) is first  # the same bytes, from another copy of the packet
    other, third = encode_beacon({2: 1.0}), encode_beacon({4: 1.0})
    assert cache.decode(other) == decode_beacon(other)
    assert cache.decode(third) == decode_beacon(third)  # full: what it held is forgotten
    assert cache.decode(payload) is not first and cache.decode(payload) == first


# --- link table ------------------------------------------------------------------------------------

def test_link_lookup_is_symmetric_and_missing_pairs_do_not_hear():
    table = link_table(entry(1, 2, loss=0.1), entry(3, 2))
    assert table.link(2, 1, 0).loss == pytest.approx(0.1)
    assert table.link(1, 2, 0) is table.link(2, 1, 0)
    assert table.link(1, 3, 0) is None
    assert sorted(peer for peer, _ in table.peers(2, 0)) == [1, 3]
    assert table.peers(9, 0) == []


def test_link_table_from_ss_radio_link_frames():
    codec = Codec(251, 1)
    raw = codec.encode(codec.mav.ss_radio_link_encode(5, 4, HB, 0, mav.SS_RADIO_ENV_CAVE, 35.0, 60.0, 0.25, 500_000))
    table = LinkTable()
    table.update(DatagramParser().parse(raw), now=5)
    link = table.link(HB, 4, 5)
    assert (link.bandwidth, link.los, link.environment) == (500_000, 0, mav.SS_RADIO_ENV_CAVE)
    assert (link.distance, link.range, link.loss) == pytest.approx((35.0, 60.0, 0.25))


def test_stale_table_means_no_link():
    table = link_table(entry(1, 2), now=1_000_000)
    assert table.link(1, 2, 3_000_000) is not None
    assert table.link(1, 2, 3_000_001) is None
    assert table.peers(1, 3_000_001) == []
    assert LinkTable().link(1, 2, 0) is None


def test_update_replaces_the_whole_table():
    table = link_table(entry(1, 2), entry(2, 3))
    table.update([entry(2, 3)], now=10)
    assert table.link(1, 2, 10) is None and table.link(2, 3, 10) is not None


# --- faults ----------------------------------------------------------------------------------------

def test_no_fault_no_effect():
    effect = LinkFaults().effect(1, 2, 0)
    assert not effect.cut and effect.loss == 0 and effect.bandwidth == float("inf")


def test_fault_scopes():
    faults = link_faults(Fault(LOSS, value1=10.0), Fault(LOSS, 3, value1=20.0), Fault(LOSS, 3, 4, value1=50.0))
    assert faults.effect(1, 2, 0).loss == pytest.approx(0.1)
    assert faults.effect(2, 3, 0).loss == pytest.approx(1 - 0.9 * 0.8)
    assert faults.effect(4, 3, 0).loss == pytest.approx(1 - 0.9 * 0.8 * 0.5)
    assert faults.effect(4, 5, 0).loss == pytest.approx(0.1)


def test_fault_values():
    faults = link_faults(Fault(LATENCY, value1=200.0, value2=50.0), Fault(LATENCY, 1, value1=10.0),
                         Fault(BANDWIDTH, 1, value1=9600.0), Fault(BANDWIDTH, value1=64000.0),
                         Fault(CORRUPTION, 1, 2, value1=1e-3), Fault(DUPLICATION, value1=25.0))
    e = faults.effect(2, 1, 0)
    assert (e.latency_usec, e.jitter_usec, e.bandwidth) == pytest.approx((210_000, 50_000, 9600))
    assert (e.ber, e.duplication) == pytest.approx((1e-3, 0.25))
    e = faults.effect(2, 3, 0)
    assert (e.latency_usec, e.bandwidth, e.ber) == pytest.approx((200_000, 64000, 0))
    assert faults.effect(1, 0, 0).bandwidth == pytest.approx(9600)


def test_partition_cuts_links_between_groups():
    faults = link_faults(Fault(PARTITION, groups=((HB, 1), (2, 3))))
    assert not faults.effect(HB, 1, 0).cut and not faults.effect(3, 2, 0).cut
    assert faults.effect(1, 2, 0).cut and faults.effect(3, HB, 0).cut
    assert faults.effect(4, HB, 0).cut and faults.effect(4, 2, 0).cut  # not listed: group 0
    assert not faults.effect(4, 5, 0).cut


def test_blackout_cuts_every_link_of_the_node():
    faults = link_faults(Fault(BLACKOUT, 2))
    assert faults.effect(1, 2, 0).cut and faults.effect(2, HB, 0).cut
    assert not faults.effect(1, HB, 0).cut


def test_fault_ends_at_until_usec():
    faults = link_faults(Fault(LOSS, value1=50.0, until_usec=1_000_000), Fault(BLACKOUT, 3))
    assert faults.effect(1, 2, 999_999).loss == pytest.approx(0.5)
    assert faults.effect(1, 2, 1_000_000).loss == 0
    assert faults.describe(1_000_000) == ["#2 blackout of cobot-3 until cleared"]


def test_describe_active_faults():
    faults = link_faults(Fault(LOSS, 1, HB, value1=30.0, until_usec=42_000_000), Fault(PARTITION, groups=((1,), (2,))))
    assert faults.describe(0) == ["#1 30% loss on cobot-1-homebase until t=42.0 s",
                                  "#2 partition cobot-1 | cobot-2 until cleared"]


def test_faults_from_ss_link_fault_frames():
    table = FaultTable()
    table.add(Fault(LOSS, 1, value1=40.0))
    table.add(Fault(PARTITION, groups=((1, 2), (3,))))
    codec = Codec(255, 190)
    faults = LinkFaults(decode_table(DatagramParser().parse(encode_table(codec, table))))
    assert faults.effect(1, 2, 0).loss == pytest.approx(0.4)
    assert faults.effect(2, 3, 0).cut and not faults.effect(1, 2, 0).cut
    faults.update(FaultTable())
    assert faults.effect(2, 3, 0) == LinkFaults().effect(2, 3, 0)


# --- sender: the bandwidth queue -------------------------------------------------------------------

def test_queue_releases_in_order_at_the_channel_rate():
    tx = RadioTx(queue_limit_bytes=10_000)
    packets = [bytes([i]) * 100 for i in range(5)]  # 100 bytes at 80 kbit/s: 10 ms each
    for p in packets:
        assert tx.enqueue(p, 0)
    assert tx.due(9_999, 80_000) == []
    assert tx.due(10_000, 80_000) == packets[:1]
    assert tx.due(35_000, 80_000) == packets[1:3]
    assert tx.queued == 2 and tx.queued_bytes == 200
    assert tx.due(1_000_000, 80_000) == packets[3:]
    assert tx.queued == 0


def test_idle_channel_gives_no_burst_credit():
    tx = RadioTx(queue_limit_bytes=10_000)
    tx.enqueue(b"a" * 100, 0)
    assert len(tx.due(10_000, 80_000)) == 1
    tx.enqueue(b"b" * 100, 5_000_000)
    tx.enqueue(b"c" * 100, 5_000_000)
    assert tx.due(5_010_000, 80_000) == [b"b" * 100]
    assert tx.due(5_020_000, 80_000) == [b"c" * 100]


def test_full_queue_drops_and_counts():
    tx = RadioTx(queue_limit_bytes=250)
    assert tx.enqueue(b"x" * 100, 0) and tx.enqueue(b"y" * 100, 0)
    assert not tx.enqueue(b"z" * 100, 0)
    assert not tx.enqueue(b"w" * 251, 0)
    assert tx.enqueue(b"v" * 50, 0)
    assert (tx.dropped, tx.queued, tx.queued_bytes) == (2, 3, 250)
    assert tx.due(10**9, 80_000) == [b"x" * 100, b"y" * 100, b"v" * 50]


def test_control_packets_go_first():
    tx = RadioTx(queue_limit_bytes=1_000)
    tx.enqueue(b"d1", 0)
    tx.enqueue(b"d2", 0)
    tx.enqueue(b"beacon", 0, control=True)
    assert tx.due(10**6, 80_000) == [b"beacon", b"d1", b"d2"]


def test_throughput_never_exceeds_the_rate():
    tx = RadioTx(queue_limit_bytes=100_000)
    released = 0
    for step in range(1, 251):  # one second at 250 Hz, the queue kept full
        while tx.queued_bytes < 5_000:
            tx.enqueue(b"p" * 300, step * 4000)
        released += sum(map(len, tx.due(step * 4000, 100_000)))
    assert 0.95 * 12_500 < released <= 12_500


def test_channel_rate():
    links = link_table(entry(1, 2, bandwidth=500_000), entry(1, 3, bandwidth=300_000), entry(2, 3))
    assert channel_rate(1, links, LinkFaults(), 0) == 300_000
    assert channel_rate(9, links, LinkFaults(), 0) == NOMINAL_BANDWIDTH
    assert channel_rate(1, links, link_faults(Fault(BANDWIDTH, 1, 2, value1=9600.0)), 0) == pytest.approx(9600)
    assert channel_rate(9, links, link_faults(Fault(BANDWIDTH, 9, value1=1200.0)), 0) == pytest.approx(1200)
    assert channel_rate(2, links, link_faults(Fault(BANDWIDTH, 1, value1=1200.0)), 0) == pytest.approx(1200)


# --- receiver: the channel -------------------------------------------------------------------------

def received(rx, frames, now, links, faults):
    """How many of `frames` transmissions were received (deliveries, duplicates counted)."""
    return sum(len(rx.receive(data(seq=i), now, links, faults)) for i in range(frames))


def test_out_of_range_is_lost():
    rx = RadioRx(2, seed=1)
    assert received(rx, 10, 0, link_table(entry(1, 3)), LinkFaults()) == 0
    assert rx.stats(0)[0][:4] == (1, 0, 0, 10)


def test_own_transmission_is_not_heard():
    rx = RadioRx(1, seed=1)
    assert rx.receive(data(tx=1), 0, link_table(entry(1, 2)), LinkFaults()) == []
    assert rx.stats(0) == []


def test_link_loss_statistics():
    rx = RadioRx(2, seed=42)
    got = received(rx, 5000, 0, link_table(entry(1, 2, loss=0.3)), LinkFaults())
    assert abs(1 - got / 5000 - 0.3) < 0.03
    stats = rx.stats(0)[0]
    assert (stats.delivered, stats.lost) == (got, 5000 - got)


def test_link_and_fault_loss_combine():
    rx = RadioRx(2, seed=7)
    got = received(rx, 5000, 0, link_table(entry(1, 2, loss=0.2)), link_faults(Fault(LOSS, value1=25.0)))
    assert abs(1 - got / 5000 - (1 - 0.8 * 0.75)) < 0.03


def test_same_seed_same_losses():
    links = link_table(entry(1, 2, loss=0.5))
    a, b, c = RadioRx(2, seed=3), RadioRx(2, seed=3), RadioRx(2, seed=4)
    pattern = [[len(rx.receive(data(seq=i), 0, links, LinkFaults())) for i in range(200)] for rx in (a, b, c)]
    assert pattern[0] == pattern[1] != pattern[2]


@pytest.mark.parametrize("fault", [Fault(PARTITION, groups=((1,), (2,))), Fault(BLACKOUT, 1), Fault(BLACKOUT, 2)])
def test_partition_and_blackout_cut(fault):
    rx = RadioRx(2, seed=1)
    assert received(rx, 20, 0, link_table(entry(1, 2)), link_faults(fault)) == 0
    assert rx.stats(0)[0].lost == 20


def test_blackout_of_another_node_does_not_cut():
    rx = RadioRx(2, seed=1)
    assert received(rx, 20, 0, link_table(entry(1, 2)), link_faults(Fault(BLACKOUT, 3))) == 20


def test_latency_delays_delivery_in_order():
    rx = RadioRx(2, seed=1, base_latency_usec=1_000)
    links, faults = link_table(entry(1, 2)), link_faults(Fault(LATENCY, value1=100.0))
    for i in range(10):
        rx.receive(data(seq=i), 0, links, faults)
    assert rx.pending_due(100_999) == []
    assert [p.seq for p in rx.pending_due(101_000)] == list(range(10))
    assert rx.pending_due(10**9) == []


def test_jitter_spreads_and_reorders_by_due_time():
    rx = RadioRx(2, seed=5, base_latency_usec=0)
    links, faults = link_table(entry(1, 2)), link_faults(Fault(LATENCY, value1=100.0, value2=50.0))
    due = {d.packet.seq: d.due_usec for i in range(200) for d in rx.receive(data(seq=i), 0, links, faults)}
    assert 50_000 <= min(due.values()) < 55_000 and 145_000 < max(due.values()) <= 150_000
    order = [p.seq for p in rx.pending_due(75_000)] + [p.seq for p in rx.pending_due(10**6)]
    assert order == sorted(due, key=due.get)
    assert order != sorted(order)


def test_corruption_flips_bits_and_the_crc_catches_it():
    codec = Codec(1, 1)
    frame = heartbeat(codec)
    rx = RadioRx(2, seed=11)
    links, faults = link_table(entry(1, 2)), link_faults(Fault(CORRUPTION, value1=0.005))
    for i in range(200):
        rx.receive(data(seq=i, payload=frame), 0, links, faults)
    payloads = [p.payload for p in rx.pending_due(10**6)]
    corrupted = [p for p in payloads if p != frame]
    assert len(payloads) == 200 and 50 < len(corrupted) < 150  # 1 - 0.995^(8*21) = 57 %
    parser = DatagramParser()
    assert all(parser.parse(p) == [] for p in corrupted)
    assert parser.dropped >= len(corrupted)
    assert all(len(parser.parse(p)) == 1 for p in payloads if p == frame)


def test_flip_bits_rate():
    rng = random.Random(1)
    data_in = bytes(10_000)
    out, flips = flip_bits(data_in, 0.01, rng)
    assert sum(bin(b).count("1") for b in out) == flips
    assert abs(flips - 800) < 4 * 800 ** 0.5
    assert flip_bits(data_in, 1.0, rng) == (b"\xff" * 10_000, 80_000)


def test_corrupted_beacon_is_lost():
    rx = RadioRx(2, seed=1)
    beacon = data(kind=BEACON, dst=BROADCAST, payload=encode_beacon({1: 1.0, 3: 0.5}))
    assert rx.receive(beacon, 0, link_table(entry(1, 2)), link_faults(Fault(CORRUPTION, value1=0.5))) == []
    assert rx.stats(0)[0].lost == 1


def test_duplication():
    links = link_table(entry(1, 2))
    assert received(RadioRx(2, seed=1), 100, 0, links, link_faults(Fault(DUPLICATION, value1=100.0))) == 200
    got = received(RadioRx(2, seed=2), 5000, 0, links, link_faults(Fault(DUPLICATION, value1=30.0)))
    assert abs(got / 5000 - 1.3) < 0.03


def test_receive_rate_and_ss_link_stats():
    rx = RadioRx(2, seed=1)
    links = link_table(entry(1, 2))
    for i in range(10):
        rx.receive(data(seq=i), i * 100_000, links, LinkFaults())
    row = rx.stats(950_000)[0]
    assert row.rx_rate == pytest.approx(10 * 300)
    assert rx.stats(1_450_000)[0].rx_rate == pytest.approx(5 * 300)  # 500 ms .. 900 ms still in the window
    codec = Codec(2, 1)
    msg, = DatagramParser().parse(encode_link_stats(codec, 950_000, [row._replace(queued=70_000)]))
    assert msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_LINK_STATS
    assert (msg.node, msg.peer, msg.delivered, msg.lost, msg.queued) == (2, 1, 10, 0, 0xFFFF)
    assert msg.rx_rate == pytest.approx(3000)



def test_ss_link_stats_frames_are_the_bytes_the_dialect_writes():
    rows = [LinkStats(1, 7, 5, 2, 3, 0, 1234.5, 987.25), LinkStats(200, 2**32 - 1, 0, 0, 70_000, 9, 0.0, 0.5)]
    fast, reference = Codec(2, 1), Codec(2, 1)
    fast.mav.seq = reference.mav.seq = 255
    assert encode_link_stats(fast, 950_000, rows) == reference.encode_all(
        reference.mav.ss_link_stats_encode(950_000, 2, r.peer, r.sent, r.delivered, r.lost, min(r.queued, 0xFFFF),
                                           r.queue_dropped, r.tx_rate, r.rx_rate) for r in rows)

# --- mesh: duplicate suppression, hop limit, neighbours ---------------------------------------------

def mesh(node, *entries, faults=None, **kwargs):
    return MeshNode(node, node, link_table(*entries), faults or LinkFaults(), base_latency_usec=0, **kwargs)


def transmitted(node, now):
    """What `node` puts on the air by `now`, decoded, without its beacons."""
    return [p for p in map(decode_packet, node.tick(now)) if p.kind == DATA]


def beacon_of(node, ratios, relays=(), seq=0):
    return encode_packet(Packet(BEACON, node, BROADCAST, node, BROADCAST, seq, 8, encode_beacon(ratios, relays)))


def test_flood_is_delivered_and_relayed_once():
    m = mesh(2, entry(1, 2), entry(2, 3))
    m.on_air(beacon_of(1, {2: 1.0}, relays=[2]), 0)  # 1 chose 2 to relay its floods
    flood = data(tx=1, dst=BROADCAST, seq=7, ttl=3, payload=b"hello")
    assert m.on_air(flood, 0) == [b"hello"]
    assert m.on_air(flood, 10) == []
    assert m.counters.duplicates == 1
    relayed, = transmitted(m, 100_000)
    assert (relayed.src, relayed.tx, relayed.next_hop, relayed.ttl) == (1, 2, BROADCAST, 2)
    assert m.on_air(data(tx=3, src=1, dst=BROADCAST, seq=8, ttl=2, payload=b"next"), 20) == [b"next"]


def test_a_flood_is_relayed_only_by_the_relays_its_transmitter_chose():
    m = mesh(2, entry(1, 2), entry(2, 3))
    assert m.on_air(data(tx=1, dst=BROADCAST, seq=1, payload=b"a"), 0) == [b"a"]  # 1 chose nobody yet
    m.on_air(beacon_of(1, {2: 1.0}, relays=[3]), 10)
    assert m.on_air(data(tx=1, dst=BROADCAST, seq=2, payload=b"b"), 20) == [b"b"]
    assert transmitted(m, 100_000) == []


def test_flood_at_ttl_zero_is_delivered_not_relayed():
    m = mesh(2, entry(1, 2), entry(2, 3))
    m.on_air(beacon_of(1, {2: 1.0}, relays=[2]), 0)
    assert m.on_air(data(tx=1, dst=BROADCAST, ttl=0, payload=b"last"), 0) == [b"last"]
    assert transmitted(m, 100_000) == []


def test_own_packet_relayed_back_is_ignored():
    m = mesh(2, entry(1, 2))
    assert m.on_air(data(tx=1, src=2, dst=BROADCAST), 0) == []
    assert m.counters.duplicates == 0


def test_seen_set_is_bounded_in_size_and_age():
    seen = SeenSet(capacity=3, window_usec=1000)
    assert all(seen.first((DATA, 1, s), 0) for s in range(4))
    assert seen.first((DATA, 1, 0), 1)  # evicted by size
    assert not seen.first((DATA, 1, 3), 999)
    assert seen.first((DATA, 1, 3), 1001)  # too old to suppress


def test_unicast_relay_decrements_ttl():
    m = mesh(2, entry(1, 2), entry(2, 3))
    assert m.on_air(data(tx=1, dst=3, next_hop=2, ttl=1), 0) == []
    relayed, = transmitted(m, 100_000)
    assert (relayed.tx, relayed.ttl, relayed.dst) == (2, 0, 3)
    assert relayed.next_hop == BROADCAST and m.counters.flooded == 1  # no route known yet


def test_hop_limit_drops_and_counts():
    m = mesh(2, entry(1, 2), entry(2, 3))
    assert m.on_air(data(tx=1, dst=3, next_hop=2, ttl=0), 0) == []
    assert m.counters.hop_limit == 1
    assert transmitted(m, 100_000) == []


def test_unicast_for_another_relay_is_overheard_only():
    m = mesh(2, entry(1, 2), entry(2, 3))
    assert m.on_air(data(tx=1, dst=3, next_hop=4), 0) == []
    assert transmitted(m, 100_000) == []


def test_unicast_is_not_deduplicated():
    m = mesh(2, entry(1, 2), faults=link_faults(Fault(DUPLICATION, value1=100.0)))
    assert m.on_air(data(tx=1, dst=2, payload=b"twice"), 0) == [b"twice", b"twice"]


def test_send_without_route_floods():
    m = mesh(1, entry(1, 2))
    assert m.send(b"frames", 4, 0)
    packet, = transmitted(m, 100_000)
    assert (packet.src, packet.dst, packet.next_hop, packet.payload) == (1, 4, BROADCAST, b"frames")
    assert m.counters.flooded == 1


def test_neighbour_ratio_from_beacon_gaps():
    table = NeighbourTable(timeout_usec=4_000_000)
    table.heard(5, 0, 0)
    assert table.ratios() == {5: 1.0}
    for seq in (2, 3, 3, 1):  # 1 lost; a duplicate of 3; 1 arriving late
        table.heard(5, seq, 0)
    assert table.ratios() == {5: 0.75}
    table.heard(5, 40, 0)
    assert table.ratios() == {5: 1 / 16}
    table.heard(6, 0xFFFF, 0)
    table.heard(6, 0, 0)  # the sequence wraps
    assert table.ratios()[6] == 1.0


def test_neighbours_and_link_states_expire():
    table, lsdb = NeighbourTable(timeout_usec=1000), LinkStateDb(timeout_usec=1000)
    table.heard(5, 0, 0)
    lsdb.update(5, 0, Beacon({1: 1.0}, frozenset()), 0)
    lsdb.update(5, 0xFFFF, Beacon({1: 0.5}, frozenset()), 10)  # older than 0: ignored
    assert lsdb.reported(5) == {1: 1.0}
    versions = table.version, lsdb.version
    table.prune(1000)
    lsdb.prune(1000)
    assert table.ratios() == {} and lsdb.reported(5) == {}
    assert (table.version, lsdb.version) != versions


def test_router_prefers_the_lower_etx_and_needs_both_directions():
    neighbours, lsdb = NeighbourTable(10**9), LinkStateDb(10**9)
    for seq in range(16):
        neighbours.heard(2, seq, 0)
        if seq % 2:
            neighbours.heard(3, seq, 0)  # half of 3's beacons arrive
    lsdb.update(2, 0, Beacon({1: 1.0, 3: 1.0, 4: 1.0}, frozenset()), 0)
    lsdb.update(3, 0, Beacon({1: 0.5, 2: 1.0}, frozenset()), 0)
    lsdb.update(4, 0, Beacon({3: 1.0}, frozenset()), 0)  # 2 hears 4, but 4 does not hear 2
    router = Router(1, neighbours, lsdb)
    assert router.next_hop(3) == 2  # ETX 2 through 2, about 1 / (0.5 * 0.5) direct
    assert router.next_hop(4) is None
    lsdb.update(4, 1, Beacon({2: 1.0, 3: 1.0}, frozenset()), 0)
    assert router.next_hop(4) == 2
    lsdb.update(2, 1, Beacon({1: 1.0, 3: 1.0}, frozenset()), 0)
    assert router.next_hop(4) is None  # recomputed when a link state changed


def test_asked_with_the_time_routes_follow_the_link_state_at_most_every_interval():
    neighbours, lsdb = NeighbourTable(10**9), LinkStateDb(10**9)
    neighbours.heard(2, 0, 0)
    lsdb.update(2, 0, Beacon({1: 1.0, 3: 1.0}, frozenset()), 0)
    lsdb.update(3, 0, Beacon({2: 1.0}, frozenset()), 0)
    router = Router(1, neighbours, lsdb, min_interval_usec=500_000)
    assert router.next_hop(3, 0) == 2
    lsdb.update(2, 1, Beacon({1: 1.0}, frozenset()), 0)  # 2 no longer hears 3
    assert router.next_hop(3, 100_000) == 2  # within the interval: the last routes stand
    assert router.next_hop(3, 500_000) is None  # then they follow the link state
    lsdb.update(2, 2, Beacon({1: 1.0, 3: 1.0}, frozenset()), 0)
    assert router.next_hop(3, 510_000) == 2  # no route to it: looked for at once


def test_a_neighbour_on_a_good_link_is_its_own_next_hop_without_a_search():
    neighbours, lsdb = NeighbourTable(10**9), LinkStateDb(10**9)
    neighbours.heard(2, 0, 0)
    lsdb.update(2, 0, Beacon({1: 0.5}, frozenset()), 0)  # ETX 2: no path of two hops is shorter
    router = Router(1, neighbours, lsdb)
    assert router.next_hop(2, 0) == 2
    assert router.searches == 0
    lsdb.update(2, 1, Beacon({1: 0.4, 3: 1.0}, frozenset()), 0)
    lsdb.update(3, 0, Beacon({1: 1.0, 2: 1.0}, frozenset()), 0)
    neighbours.heard(3, 0, 0)
    assert router.next_hop(2, 0) == 3  # ETX 2.5 direct: searched, 2 through 3


def test_without_a_route_a_node_heard_directly_gets_unicast_not_a_flood():
    m = mesh(1, entry(1, HB))
    m.on_air(encode_packet(Packet(BEACON, HB, BROADCAST, HB, BROADCAST, 0, 8, encode_beacon({}))), 0)
    assert m.router.next_hop(HB) is None  # HB's beacon does not list 1 yet: no route both ways
    assert m.send(b"frames", HB, 0)
    sent, = transmitted(m, 100_000)
    assert (sent.dst, sent.next_hop) == (HB, HB) and m.counters.flooded == 0
    assert m.send(b"frames", 7, 100_000)  # a node it has never heard: flooded
    sent, = transmitted(m, 200_000)
    assert (sent.dst, sent.next_hop) == (7, BROADCAST) and m.counters.flooded == 1


def test_the_channel_rate_follows_a_new_link_table_and_a_fault():
    m = mesh(1, entry(1, 2, bandwidth=300_000))
    assert m._channel_rate(0) == 300_000
    m.links.update([entry(1, 2, bandwidth=100_000)], 10)
    assert m._channel_rate(10) == 100_000
    table = FaultTable()
    table.add(Fault(BANDWIDTH, 1, value1=9600.0, until_usec=1_000))
    m.faults.update(table)
    assert m._channel_rate(20) == pytest.approx(9600)
    assert m._channel_rate(1_000) == 100_000  # the fault ended
    assert m._channel_rate(3_000_000) == NOMINAL_BANDWIDTH  # the table went stale: nobody in range


# --- a simulated air -------------------------------------------------------------------------------

LINK_PERIOD_US = 250_000  # how often the simulator republishes the link table


class Air:
    """A small shared medium stepping simulation time: what a node transmits in a step is heard by
    every other node in the same step (on the swarm's Zenoh air only the next hop takes a unicast
    in; the mesh ignores it elsewhere either way)."""

    def __init__(self, nodes, entries, step_usec=4000, **kwargs):
        self.links = LinkTable()
        self.faults = LinkFaults()
        self.entries = list(entries)
        self.step_usec = step_usec
        self.now = 0
        self.nodes = {n: MeshNode(n, n, self.links, self.faults, **kwargs) for n in nodes}
        self.air = {n: deque() for n in nodes}
        self.inbox = {n: [] for n in nodes}  # (time, payload) delivered
        self.transmissions = []  # (time, Packet) of everything put on the air

    def step(self):
        if self.now % LINK_PERIOD_US == 0:
            self.links.update(self.entries, self.now)
        for n, node in self.nodes.items():
            sent = node.tick(self.now)
            self.air[n].extend(sent)
            self.transmissions += [(self.now, decode_packet(packet)) for packet in sent]
        for n, node in self.nodes.items():
            got = node.arrivals(self.now)
            for tx, packets in self.air.items():
                if tx != n:
                    for packet in packets:
                        got += node.on_air(packet, self.now)
            self.inbox[n] += [(self.now, p) for p in got]
        for packets in self.air.values():
            packets.clear()
        self.now += self.step_usec

    def run(self, seconds):
        for _ in range(round(seconds * 1e6 / self.step_usec)):
            self.step()

    def payloads(self, node):
        return [p for _, p in self.inbox[node]]


CHAIN = [entry(HB, 1), entry(1, 2), entry(2, 3), entry(3, 4)]


def test_chain_routes_through_neighbours_and_back():
    air = Air([HB, 1, 2, 3, 4], CHAIN)
    air.run(4.0)
    hops = {n: air.nodes[n].router.next_hop(4) for n in (HB, 1, 2, 3)}
    assert hops == {HB: 1, 1: 2, 2: 3, 3: 4}
    assert [air.nodes[n].router.next_hop(HB) for n in (4, 3, 2, 1)] == [3, 2, 1, HB]
    assert air.nodes[HB].send(b"ping", 4, air.now)
    air.run(0.1)
    assert air.payloads(4) == [b"ping"] and all(air.payloads(n) == [] for n in (HB, 1, 2, 3))
    air.nodes[4].send(b"pong", HB, air.now)
    air.run(0.1)
    assert air.payloads(HB) == [b"pong"]
    assert all(node.counters.flooded == 0 for node in air.nodes.values())


def test_broadcast_reaches_every_node_once():
    air = Air([HB, 1, 2, 3, 4], CHAIN)
    air.run(3.0)  # beacons have named the relays
    air.nodes[HB].send(b"to all", BROADCAST, air.now)
    air.run(0.5)
    assert all(air.payloads(n) == [b"to all"] for n in (1, 2, 3, 4))
    assert air.payloads(HB) == []


def full_mesh(nodes, loss=None):
    """Every pair in range; `loss` maps some pairs to their link loss."""
    loss = loss or {}
    return [entry(a, b, loss.get((a, b), 0.0)) for i, a in enumerate(nodes) for b in nodes[i + 1:]]


def test_where_all_hear_all_a_flood_is_sent_once():
    nodes = [1, 2, 3, 4, 5, HB]
    air = Air(nodes, full_mesh(nodes))
    air.run(3.0)  # neighbours and link states known
    air.nodes[HB].send(b"to all", BROADCAST, air.now)
    air.run(0.2)
    assert all(air.payloads(n) == [b"to all"] for n in nodes if n != HB)
    assert [p.tx for _, p in air.transmissions if p.payload == b"to all"] == [HB]  # nobody relayed it


def test_along_a_chain_every_relay_relays():
    air = Air([HB, 1, 2, 3, 4], CHAIN)
    air.run(3.0)
    air.nodes[HB].send(b"to all", BROADCAST, air.now)
    air.run(0.2)
    assert air.payloads(4) == [b"to all"]
    assert [p.tx for _, p in air.transmissions if p.payload == b"to all"] == [HB, 1, 2, 3]  # 4 ends the chain


def test_beacon_floods_cost_about_one_transmission_per_node():
    nodes = [1, 2, 3, 4, 5, 6, 7, HB]
    air = Air(nodes, full_mesh(nodes))
    air.run(3.0)
    start = air.now
    air.run(4.0)
    beacons = sum(1 for t, p in air.transmissions if t >= start and p.kind == BEACON)
    assert 4 * len(nodes) <= beacons < 4 * len(nodes) * 1.5  # flooding all by all: 4 * len(nodes) ** 2
    for n in nodes:  # every node still knows every other's links: routes are direct
        assert all(air.nodes[n].router.next_hop(m) == m for m in nodes if m != n)


def test_a_neighbour_heard_poorly_by_the_sender_gets_the_flood_relayed():
    nodes = [1, 2, HB]
    air = Air(nodes, full_mesh(nodes, loss={(2, HB): 0.5}))
    air.run(6.0)
    for _ in range(20):  # until HB's beacons report node 2 below 0.9 (near 0.5, seeded draws)
        if air.nodes[HB].neighbours.ratios().get(2, 1.0) < 0.9:
            break
        air.run(1.0)
    assert air.nodes[HB].neighbours.ratios()[2] < 0.9
    for i in range(100):
        air.nodes[HB].send(bytes([i]), BROADCAST, air.now)
        air.run(0.02)
    assert len(air.payloads(2)) >= 97  # half direct, the rest relayed by node 1 (1 % of that lost)
    assert len(set(air.payloads(2))) == len(air.payloads(2))  # each once


def test_no_relays_where_every_node_hears_every_other_well():
    heard = {2: 1.0, 3: 0.9, 4: 1.0}
    reports = {2: {1: 1.0, 3: 1.0, 4: 1.0}, 3: {1: 1.0, 2: 1.0, 4: 0.8}, 4: {1: 1.0, 2: 1.0, 3: 1.0}}
    assert select_relays(1, heard, lambda n: reports.get(n, {})) == frozenset()


def test_relays_reach_every_two_hop_neighbour_with_as_few_as_possible():
    heard = {2: 1.0, 3: 1.0, 4: 1.0}
    reports = {2: {1: 1.0, 5: 1.0}, 3: {1: 1.0, 5: 1.0, 6: 1.0, 7: 1.0}, 4: {1: 1.0, 8: 0.3},
               5: {2: 1.0, 3: 1.0}}
    # 4 alone reaches 8 (however poorly); 3 then reaches 5, 6 and 7, so 2 is not needed
    assert select_relays(1, heard, lambda n: reports.get(n, {})) == {3, 4}


def test_a_neighbour_on_a_poor_link_gets_a_relay_that_hears_it_well():
    heard = {2: 1.0, 3: 0.5, 4: 1.0}
    reports = {2: {1: 1.0, 3: 0.6, 4: 1.0}, 3: {1: 0.5, 2: 0.6, 4: 1.0}, 4: {1: 1.0, 2: 1.0, 3: 1.0}}
    assert select_relays(1, heard, lambda n: reports.get(n, {})) == {4}  # 2 hears 3 poorly too


def test_a_neighbour_that_does_not_report_this_node_is_no_relay_but_is_covered():
    heard = {2: 1.0, 3: 1.0}
    reports = {2: {1: 1.0, 3: 1.0}, 3: {2: 1.0}}  # 3's beacons do not list 1 (yet)
    assert select_relays(1, heard, lambda n: reports.get(n, {})) == {2}


def test_route_changes_when_a_relay_moves_away():
    detour = [entry(1, 5), entry(5, 6), entry(6, 3)]
    air = Air([HB, 1, 2, 3, 4, 5, 6], CHAIN + detour)
    air.run(4.0)
    assert air.nodes[1].router.next_hop(4) == 2  # ETX 3 through 2, 4 through 5 and 6
    air.entries = [entry(HB, 1), entry(3, 4)] + detour  # node 2 flies out of range
    air.run(6.0)
    assert air.nodes[1].router.next_hop(4) == 5
    assert air.nodes[4].router.next_hop(HB) == 3 and air.nodes[3].router.next_hop(HB) == 6
    air.nodes[HB].send(b"around", 4, air.now)
    air.run(0.1)
    assert air.payloads(4) == [b"around"]


def test_partition_stops_traffic_until_cleared():
    air = Air([HB, 1, 2, 3, 4], CHAIN)
    air.run(4.0)
    partition = FaultTable()
    partition.add(Fault(PARTITION, groups=((HB, 1), (2, 3, 4))))
    air.faults.update(partition)
    air.nodes[HB].send(b"cut", 4, air.now)
    air.run(0.5)
    air.faults.update(FaultTable())
    air.nodes[HB].send(b"healed", 4, air.now)
    air.run(0.5)
    assert air.payloads(4) == [b"healed"]
    assert air.nodes[2].stats(air.now)[0].lost > 0  # row of peer 1


SLOW = 100_000  # bit/s: a 300-byte packet takes 24 ms of air, several steps


def slow(entries):
    return [e[:3] + (SLOW,) + e[4:] for e in entries]


def carried(air, flows, seconds, offered=None):
    """Payload bit/s each (src, dst) flow delivers over `seconds`: each source sends 289-byte frames
    at `offered` times the channel rate, or keeps 4 in its queue (saturated) with None."""
    start, period = air.now, None if offered is None else 300 * 8e6 / (offered * SLOW)
    next_send = dict.fromkeys(flows, float(start))
    while air.now < start + seconds * 1e6:
        for src, dst in flows:
            node = air.nodes[src]
            while (node.tx.queued < 4) if period is None else (next_send[src, dst] <= air.now):
                node.send(b"\xaa" * 289, dst, air.now)
                next_send[src, dst] += period or 0
        air.step()
    return [8 * sum(len(p) for t, p in air.inbox[dst] if t >= start) / seconds for _, dst in flows]


def test_a_four_hop_chain_carries_a_third_of_the_channel_as_relays_share_the_air():
    air = Air([HB, 1, 2, 3, 4], slow(CHAIN))
    air.run(3.0)
    [light] = carried(air, [(HB, 4)], 5.0, offered=0.25)
    assert light == pytest.approx(0.25 * SLOW * 289 / 300, rel=0.05)  # all of it: below the chain's rate
    assert all(air.nodes[n].tx.dropped == 0 for n in (1, 2, 3))
    [full] = carried(air, [(HB, 4)], 5.0)
    # a relay hears both its neighbours: each frame takes the air three times where it passes
    assert 0.27 * SLOW < full < SLOW / 3
    assert air.nodes[1].tx.queued > 10 > air.nodes[2].tx.queued  # the surplus waits at the first relay
    toward = {row.peer: row for row in air.nodes[2].stats(air.now)}
    assert toward[3].tx_rate == pytest.approx(full / 8, rel=0.15)
    assert toward[4].tx_rate == 0 and toward[4].lost > 0  # out of range


def test_senders_that_hear_each_other_share_the_air_fairly():
    nodes = [1, 2, 3, 4]
    air = Air(nodes, slow(full_mesh(nodes)))
    air.run(3.0)
    a, b = carried(air, [(1, 2), (3, 4)], 6.0)
    assert a + b < SLOW  # one channel between them
    assert a == pytest.approx(b, rel=0.1) and a > 0.4 * SLOW


def test_senders_out_of_range_of_each_other_each_have_the_whole_air():
    air = Air([1, 2, 3, 4], slow([entry(1, 2), entry(3, 4)]))
    air.run(3.0)
    assert all(rate > 0.9 * SLOW for rate in carried(air, [(1, 2), (3, 4)], 4.0))


def test_senders_cut_apart_by_a_partition_do_not_share_the_air():
    nodes = [1, 2, 3, 4]
    air = Air(nodes, slow(full_mesh(nodes)))
    air.run(3.0)
    partition = FaultTable()
    partition.add(Fault(PARTITION, groups=((1, 2), (3, 4))))
    air.faults.update(partition)
    assert all(rate > 0.9 * SLOW for rate in carried(air, [(1, 2), (3, 4)], 4.0))


def test_a_radio_defers_to_what_it_hears_unless_below_its_fair_share():
    tx = RadioTx(10_000)
    tx.defer(1_000_000, 7, 2_000)  # idle: the air was busy until now, no credit before
    tx.enqueue(bytes(250), 1_000_000)
    assert tx.due(1_000_000, SLOW) == [] and len(tx.due(1_020_000, SLOW)) == 1  # 20 ms of air
    hog = RadioTx(10_000)
    for _ in range(10):
        hog.enqueue(bytes(250), 0)
    assert len(hog.due(200_000, SLOW)) == 10  # 200 of the last 250 ms on the air
    hog.enqueue(bytes(250), 200_000)
    hog.defer(200_000, 7, 10_000)  # more than its share: it waits for 7's 10 ms
    assert hog.due(225_000, SLOW) == [] and len(hog.due(230_000, SLOW)) == 1
    busy = RadioTx(10_000)
    busy.enqueue(bytes(250), 0)
    for k in range(20):  # 7 takes the air for 200 ms; this radio has sent nothing yet
        busy.defer(10_000 * k, 7, 10_000)
    assert len(busy.due(20_000, SLOW)) == 1  # below half: it takes its turn


def test_a_new_contender_in_the_same_step_can_end_a_radios_turn():
    tx = RadioTx(10_000)
    for _ in range(6):
        tx.enqueue(bytes(250), 0)
    assert len(tx.due(100_000, SLOW)) == 5  # 100 of the last 250 ms on the air: 0.4 of it
    tx.defer(100_000, 7, 10_000)  # one contender, a share of 1/2: below it, its turn
    tx.defer(100_000, 8, 10_000)  # two, 1/3: above it, it waits for 8's 10 ms
    assert tx.due(125_000, SLOW) == [] and len(tx.due(130_000, SLOW)) == 1


def test_what_a_radio_sends_counts_against_its_share_in_the_same_step():
    tx = RadioTx(10_000)
    for _ in range(8):
        tx.enqueue(bytes(250), 0)
    assert len(tx.due(100_000, SLOW)) == 5
    tx.defer(140_000, 7, 10_000)  # 0.4 of the air against a share of 1/2: its turn
    assert len(tx.due(140_000, SLOW)) == 2  # now 0.56
    tx.defer(140_000, 7, 10_000)  # above its share: it waits
    assert tx.due(165_000, SLOW) == [] and len(tx.due(170_000, SLOW)) == 1


def test_airtime_follows_the_link_table_and_the_faults():
    rx = RadioRx(2, seed=1)
    packet = decode_packet(data(tx=1, dst=3))  # not for this node: it only occupies its air
    links = link_table(entry(1, 2, bandwidth=1_000_000))
    faults = LinkFaults()
    bits = (HEADER.size + len(packet.payload)) * 8
    assert rx.airtime_usec(packet, 0, links, faults) == pytest.approx(bits)  # 1 us a bit at 1 Mbit/s
    links.update([entry(1, 2, bandwidth=500_000)], 0)
    assert rx.airtime_usec(packet, 0, links, faults) == pytest.approx(2 * bits)
    capped = FaultTable()
    capped.add(Fault(BANDWIDTH, 1, 2, value1=100_000.0, until_usec=1_000_000))
    faults.update(capped)
    assert rx.airtime_usec(packet, 0, links, faults) == pytest.approx(10 * bits)
    assert rx.airtime_usec(packet, 1_000_000, links, faults) == pytest.approx(2 * bits)  # the cap ended
    cut = FaultTable()
    cut.add(Fault(BLACKOUT, 2))
    faults.update(cut)
    assert rx.airtime_usec(packet, 1_000_000, links, faults) == 0.0  # cut off: not on its air
    assert rx.airtime_usec(packet, 1_000_000 + LINK_TIMEOUT_US + 1, links, LinkFaults()) == 0.0  # stale table


def test_a_transmitter_new_to_the_window_counts_as_a_contender_in_the_same_step():
    tx = RadioTx(10_000)
    tx.enqueue(bytes(250), 0)
    tx.defer(10_000, 7, 1_000)
    assert tx._contenders(10_000) == 1
    tx.defer(10_000, 8, 1_000)  # heard in the same step, after the count
    tx.defer(10_000, 7, 1_000)  # heard again: still one contender
    assert tx._contenders(10_000) == 2
    assert tx._contenders(10_000 + CONTENTION_WINDOW_US) == 0  # both silent for a window


# --- DTN bundle frames: one hop, the lowest priority -------------------------------------------------

def test_a_bundle_frame_reaches_its_neighbour_only_and_is_never_relayed():
    air = Air([HB, 1, 2, 3, 4], CHAIN)
    air.run(4.0)
    assert air.nodes[2].contacts() == [1, 3]  # heard directly: a DTN agent's contacts
    assert air.nodes[2].send_bundle_frame(b"frame", 3, air.now)
    assert air.nodes[2].send_bundle_frame(b"far", 4, air.now)  # not a neighbour: nobody takes it in
    air.run(0.5)
    assert air.nodes[3].bundle_frames == [(2, b"frame")]
    assert all(air.nodes[n].bundle_frames == [] for n in (HB, 1, 2, 4))
    assert all(air.payloads(n) == [] for n in air.nodes)  # not MAVLink: never handed on as frames


def test_mavlink_goes_before_bundles_on_a_busy_radio():
    tx = RadioTx(queue_limit_bytes=10_000)
    tx.enqueue(b"b" * 100, 0, bulk=True)
    tx.enqueue(b"d" * 100, 0)
    tx.enqueue(b"c" * 10, 0, control=True)
    assert [p[:1] for p in tx.due(10**6, 8000.0)] == [b"c", b"d", b"b"]
    assert tx.queued == 0 and tx.queued_bytes == 0
    for _ in range(100):  # bundles fill their own queue, never MAVLink's
        tx.enqueue(b"b" * 1000, 0, bulk=True)
    assert tx.enqueue(b"d" * 1000, 0) and not tx.enqueue(b"b" * 1000, 0, bulk=True)


def test_a_bundle_frame_for_every_node_reaches_each_neighbour_once_and_goes_no_further():
    air = Air([HB, 1, 2, 3, 4], CHAIN)
    air.run(4.0)
    assert air.nodes[2].send_bundle_frame(b"summary", BROADCAST, air.now)
    air.run(0.5)
    assert [n for n in air.nodes if air.nodes[n].bundle_frames] == [1, 3]
    assert air.nodes[1].bundle_frames == [(2, b"summary")] == air.nodes[3].bundle_frames
