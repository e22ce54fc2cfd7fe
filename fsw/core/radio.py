"""The radio layer of a flight-software node: what a real mesh radio lets through, and relaying.

Every node puts its transmissions on the air (its own Zenoh keys, `fsw.core.radio_port`) and
hears the other nodes' floods and their unicast for it; this module decides what a node actually
receives, and relays for the others. It is pure
logic on simulation time (µs, passed in by the caller) with randomness from a seeded
`random.Random`, so a run repeats exactly and tests need no process or network:

- the mesh header in front of each payload (`encode_packet`, `decode_packet`, `HEADER`);
- the simulator's propagation table (`LinkTable`, SS_RADIO_LINK) and what the injected faults
  (`fsw.core.faults`, SS_LINK_FAULT) do to each link (`LinkFaults`);
- the sender's queue at the channel rate (`RadioTx`) and the receiver's channel (`RadioRx`:
  range, loss, partition, blackout, corruption, duplication, latency), with per-peer statistics
  (`LinkStatsBook`, SS_LINK_STATS);
- neighbour beacons, link-state flooding and ETX routes (`NeighbourTable`, `LinkStateDb`,
  `Router`), tied together for the node wiring by `MeshNode`.

Radio nodes are numbered by MAVLink system id (Cobot K is K, the homebase 200).
"""

from __future__ import annotations

import heapq
import itertools
import math
import random
import struct
from collections import OrderedDict, deque
from dataclasses import dataclass
from typing import Final, Iterable, NamedTuple

from fsw.core.faults import (
    BANDWIDTH, BLACKOUT, CORRUPTION, DUPLICATION, LATENCY, LOSS, PARTITION, Fault, FaultTable, describe,
)
from fsw.core.mavlink import Codec, WireFormat, mav

# --- the mesh header -------------------------------------------------------------------------------

MAGIC = 0xA1  # high nibble 0xA: a mesh packet; low nibble: header version 1
DATA = 1  # payload: one or more raw MAVLink frames
BEACON = 2  # payload: the sender's neighbours and how well it hears them (`encode_beacon`)
BUNDLES = 3  # payload: one DTN convergence-layer frame (fsw/dtn/agent.py), for a neighbour only
KINDS = (DATA, BEACON, BUNDLES)
BROADCAST = 255  # as dst: every node; as next_hop: flood (every node relays once)
SEQ_MASK = 0xFFFF

# magic, kind, src, dst, tx, next_hop, seq, ttl, payload length (little-endian, 11 bytes)
HEADER = struct.Struct("<BBBBBBHBH")
_NEXT_HOP_AT = 5  # byte offset of next_hop


class RadioError(ValueError):
    """Bytes that are not a valid mesh packet; the message says what is wrong."""


class Packet(NamedTuple):
    """One mesh packet; `tx`, `next_hop` and `ttl` change at every hop, the rest never."""

    kind: int
    src: int  # the node that originated it
    dst: int  # the node it is for, BROADCAST for every node
    tx: int  # the node that transmitted this hop
    next_hop: int  # the node that must relay it (unicast), BROADCAST to flood
    seq: int  # per origin and kind: duplicate suppression and beacon loss
    ttl: int  # hops it may still be relayed
    payload: bytes


def encode_packet(packet: Packet) -> bytes:
    try:
        header = HEADER.pack(MAGIC, *packet[:7], len(packet.payload))
    except struct.error as exc:
        raise RadioError(f"cannot encode {packet[:7]} with {len(packet.payload)} payload bytes: {exc}") from None
    return header + packet.payload


def decode_packet(data: bytes) -> Packet:
    if len(data) < HEADER.size:
        raise RadioError(f"short packet: {len(data)} bytes, the header alone is {HEADER.size}")
    magic, kind, src, dst, tx, next_hop, seq, ttl, length = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise RadioError(f"bad magic/version byte 0x{magic:02x} (expected 0x{MAGIC:02x})")
    if kind not in KINDS:
        raise RadioError(f"unknown packet kind {kind}")
    if length != len(data) - HEADER.size:
        raise RadioError(f"header says {length} payload bytes, {len(data) - HEADER.size} present")
    return Packet(kind, src, dst, tx, next_hop, seq, ttl, bytes(data[HEADER.size:]))


def decode_packets(data: bytes) -> tuple[list[Packet], RadioError | None]:
    """The packets of one process's transmissions in a step, sent back to back (each header says
    its length), and the error that ended the split early: nothing after a bad header can be
    found, so the rest of the batch is lost with it."""
    packets: list[Packet] = []
    at, end = 0, len(data)
    while at < end:
        if end - at < HEADER.size:
            return packets, RadioError(f"{end - at} stray bytes at offset {at}, shorter than a header")
        stop = at + HEADER.size + HEADER.unpack_from(data, at)[-1]
        if stop > end:
            return packets, RadioError(f"packet at offset {at} claims {stop - at} bytes, {end - at} left")
        try:
            packets.append(decode_packet(data[at:stop]))
        except RadioError as exc:
            return packets, RadioError(f"packet at offset {at}: {exc}")
        at = stop
    return packets, None


def next_hop_of(packet: bytes) -> int:
    """The next_hop of an encoded packet, read without decoding it (what the air needs to know)."""
    return packet[_NEXT_HOP_AT]


class Beacon(NamedTuple):
    """What a beacon says: how well its sender hears each neighbour, and the neighbours it chose
    to relay its floods (its multipoint relays, `select_relays`)."""

    ratios: dict[int, float]
    relays: frozenset[int]


def encode_beacon(ratios: dict[int, float], relays: Iterable[int] = ()) -> bytes:
    """Count, then (peer, delivery ratio in 1/255) per neighbour, sorted by peer; then count and
    the relays, sorted."""
    peers = sorted(ratios)[:255]
    chosen = sorted(relays)[:255]
    return bytes([len(peers), *(x for p in peers for x in (p, max(1, min(255, round(ratios[p] * 255))))),
                  len(chosen), *chosen])


def decode_beacon(payload: bytes) -> Beacon:
    n = payload[0] if payload else 0
    end = 1 + 2 * n
    if len(payload) <= end or len(payload) != end + 1 + payload[end]:
        raise RadioError(f"beacon of {len(payload)} bytes does not hold the neighbour and relay counts it gives")
    ratios = {payload[i]: payload[i + 1] / 255 for i in range(1, end, 2)}
    if 0 in ratios.values():
        raise RadioError("beacon with a neighbour heard with ratio 0")
    return Beacon(ratios, frozenset(payload[end + 1:]))


class BeaconCache:
    """Beacons decoded once for all the radio nodes of one process: each node in range takes the
    same packet, so one decode serves them all (where 100 nodes hear each other, every beacon was
    decoded 100 times). The payload is the key: a bytes object keeps its hash. A Beacon is never
    changed once decoded; a payload that is no beacon is not kept, so each node counts it."""

    def __init__(self, capacity: int = 1024):
        self.capacity = capacity
        self._beacons: dict[bytes, Beacon] = {}

    def decode(self, payload: bytes) -> Beacon:
        beacon = self._beacons.get(payload)
        if beacon is None:
            beacon = decode_beacon(payload)
            if len(self._beacons) >= self.capacity:
                self._beacons.clear()
            self._beacons[payload] = beacon
        return beacon


# --- the propagation table -------------------------------------------------------------------------

NOMINAL_BANDWIDTH = 2_200_000  # bit/s of the channel: SIM_RADIO_BW, which the report's mesh experiment fixes (DESIGN.md section 6)
LINK_TIMEOUT_US = 2_000_000  # a table this old means the simulator stopped telling: no link then


class Link(NamedTuple):
    """One SS_RADIO_LINK entry (field names as in the dialect)."""

    node_a: int
    node_b: int
    loss: float
    bandwidth: int
    range: float
    distance: float
    los: int
    environment: int


# SS_RADIO_LINK in its wire order: the simulator packs the propagation table from it, every node
# reads its share with it.
RADIO_LINK: Final = WireFormat(mav.MAVLink_ss_radio_link_message).require_order(
    "time_usec", "distance", "range", "loss", "bandwidth", "node_a", "node_b", "los", "environment")


def _pair(a: int, b: int) -> tuple[int, int]:
    return (a, b) if a < b else (b, a)


class LinkTable:
    """The simulator's latest propagation table: who hears whom and how well, both ways alike.

    Each `update` replaces the whole table (a pair missing from it cannot hear each other)."""

    def __init__(self, timeout_usec: int = LINK_TIMEOUT_US):
        self.timeout_usec = timeout_usec
        self._links: dict[tuple[int, int], Link] = {}
        self._peers: dict[int, list[tuple[int, Link]]] = {}
        self._time: int | None = None
        self.version = 0  # changes with every update

    def update(self, entries: Iterable, now: int) -> None:
        """`entries`: SS_RADIO_LINK messages or `Link`-ordered tuples."""
        links: dict[tuple[int, int], Link] = {}
        for entry in entries:
            link = Link(*entry) if isinstance(entry, tuple) else Link(*(getattr(entry, f) for f in Link._fields))
            links[_pair(link.node_a, link.node_b)] = link
        peers: dict[int, list[tuple[int, Link]]] = {}
        for (a, b), link in links.items():
            peers.setdefault(a, []).append((b, link))
            peers.setdefault(b, []).append((a, link))
        self._links, self._peers, self._time = links, peers, now
        self.version += 1

    def fresh(self, now: int) -> bool:
        return self._time is not None and now - self._time <= self.timeout_usec

    def link(self, a: int, b: int, now: int) -> Link | None:
        return self._links.get(_pair(a, b)) if self.fresh(now) else None

    def peers(self, node: int, now: int) -> list[tuple[int, Link]]:
        """(peer, link) of every node in range of `node`."""
        return self._peers.get(node, []) if self.fresh(now) else []


# --- what the injected faults do to a link ---------------------------------------------------------

class LinkEffect(NamedTuple):
    """The faults acting on one link (or, asked with peer 0, on every link of a node)."""

    cut: bool = False  # partition or blackout
    loss: float = 0.0  # probability, on top of the link's own
    latency_usec: float = 0.0
    jitter_usec: float = 0.0  # uniform +-
    bandwidth: float = math.inf  # bit/s cap
    ber: float = 0.0  # probability per bit
    duplication: float = 0.0  # probability that a frame arrives twice


NO_EFFECT = LinkEffect()


def _applies(fault: Fault, a: int, b: int) -> bool:
    """Scope of `fsw.core.faults`: 0/0 every link, N/0 every link of N, A/B the link A-B."""
    if not fault.node_a:
        return True
    if not fault.node_b:
        return fault.node_a in (a, b)
    return _pair(fault.node_a, fault.node_b) == _pair(a, b)


class LinkFaults:
    """The latest fault table (`ctl/faults`) as queries on links at a simulation time.

    A fault whose `until_usec` has come no longer applies, whether or not the keeper has removed
    it yet. Effects are cached per link until the table changes or a fault ends: with no fault a
    query costs one comparison."""

    def __init__(self, table: FaultTable | None = None):
        self.version = 0  # changes whenever the faults in force do
        self.update(table if table is not None else FaultTable())

    def update(self, table: FaultTable) -> None:
        self._set(list(table))

    def _set(self, faults: list[tuple[int, Fault]]) -> None:
        self.version += 1
        self._faults = faults
        self._partitions = [{node: number for number, group in enumerate(f.groups, start=1) for node in group}
                            for _, f in faults if f.kind == PARTITION]
        self._next_end = min((f.until_usec for _, f in faults if f.until_usec), default=math.inf)
        self._cache: dict[tuple[int, int], LinkEffect] = {}

    def version_at(self, now: int) -> int:
        """A number that changes whenever the faults in force do (a new table, or one ending by `now`)."""
        self._active(now)
        return self.version

    def _active(self, now: int) -> list[tuple[int, Fault]]:
        if now >= self._next_end:
            self._set([(i, f) for i, f in self._faults if not f.until_usec or now < f.until_usec])
        return self._faults

    def effect(self, a: int, b: int, now: int) -> LinkEffect:
        if not self._active(now):
            return NO_EFFECT
        key = _pair(a, b)
        effect = self._cache.get(key)
        if effect is None:
            effect = self._cache[key] = self._compute(a, b)
        return effect

    def _compute(self, a: int, b: int) -> LinkEffect:
        """Independent faults combine: losses as 1 - prod(1 - p), delays add, the lowest cap wins."""
        keep = keep_bits = single = 1.0
        latency = jitter = 0.0
        bandwidth = math.inf
        cut = bool(b) and any(groups.get(a, 0) != groups.get(b, 0) for groups in self._partitions)
        for _, f in self._faults:
            if f.kind == PARTITION or not _applies(f, a, b):
                continue
            if f.kind == LOSS:
                keep *= 1.0 - f.value1 / 100.0
            elif f.kind == LATENCY:
                latency += f.value1 * 1000.0
                jitter += f.value2 * 1000.0
            elif f.kind == BANDWIDTH:
                bandwidth = min(bandwidth, f.value1)
            elif f.kind == BLACKOUT:
                cut = True
            elif f.kind == CORRUPTION:
                keep_bits *= 1.0 - f.value1
            elif f.kind == DUPLICATION:
                single *= 1.0 - f.value1 / 100.0
        return LinkEffect(cut, 1.0 - keep, latency, jitter, bandwidth, 1.0 - keep_bits, 1.0 - single)

    def describe(self, now: int) -> list[str]:
        """"#3 30% loss on ... until cleared" per active fault, for logs and the status table."""
        return [f"#{fault_id} {describe(fault)}" for fault_id, fault in self._active(now)]


# --- sending ---------------------------------------------------------------------------------------

def link_state(links: LinkTable, faults: LinkFaults, now: int) -> tuple[int, bool, int]:
    """What changes whenever a link's rate or the faults on it may have: results worked out from
    the table and the faults hold while this stays the same."""
    return links.version, links.fresh(now), faults.version_at(now)


def channel_rate(node: int, links: LinkTable, faults: LinkFaults, now: int) -> float:
    """Bit/s the node's channel carries: the slowest link to a node in range (a broadcast must reach
    them all), the nominal rate with none in range, and never above a bandwidth fault."""
    rates = [min(link.bandwidth, faults.effect(node, peer, now).bandwidth) for peer, link in links.peers(node, now)]
    return min(rates) if rates else min(NOMINAL_BANDWIDTH, faults.effect(node, 0, now).bandwidth)


CONTENTION_WINDOW_US = 250_000  # a radio's own share of the air, and who contends for it, over this


class RadioTx:
    """The send queues of one radio in simulation time.

    Packets leave one after another, each when its airtime (bytes at the channel rate) has passed
    after the previous one, so no more than the rate ever leaves. The air is shared: what the
    neighbours in range transmit occupies it too (`defer`, carrier sense), so nodes that hear each
    other divide one channel's airtime between them, and contention is fair as a CSMA MAC's
    random backoff makes it: a radio with something to send that has had less than an equal share
    of the air among the transmitters it hears takes its turn instead of deferring. Control
    packets (beacons) go before data, so routing survives a saturated channel, and bulk (DTN
    bundles) after it, so MAVLink keeps priority. A packet that would overfill its queue is
    dropped and counted, as a radio's buffer does; each class has a queue of its own."""

    def __init__(self, queue_limit_bytes: int, window_usec: int = CONTENTION_WINDOW_US):
        self.queue_limit_bytes = queue_limit_bytes
        self._queues: tuple[deque[bytes], deque[bytes], deque[bytes]] = (deque(), deque(), deque())  # control, data, bulk
        self._bytes = [0, 0, 0]
        self._free_at = -math.inf  # when the channel finishes what it sent last
        self._window_usec = window_usec
        self._own = RateWindow(window_usec)  # its own airtime (µs) over the window
        self._heard: dict[int, int] = {}  # transmitter in range -> when last heard
        self._counted_at = -1  # when the contenders were last counted
        self._counted = 0
        self._share_at = -1  # when `_below_share` was worked out, with `_share_contenders` contenders
        self._share_contenders = 0
        self._below_share = False
        self.dropped = 0

    def enqueue(self, packet: bytes, now: int, control: bool = False, bulk: bool = False) -> bool:
        """Queue a packet; False (and counted) when its queue has no room for it."""
        i = 0 if control else 2 if bulk else 1
        if self._bytes[i] + len(packet) > self.queue_limit_bytes:
            self.dropped += 1
            return False
        if not self.queued:
            self._free_at = max(self._free_at, now)  # an idle channel starts now, with no credit
        self._queues[i].append(packet)
        self._bytes[i] += len(packet)
        return True

    def defer(self, now: int, tx: int, airtime_usec: float) -> None:
        """Carrier sense: a transmission of `airtime_usec` by the neighbour `tx`, heard ending by
        `now`, kept the air busy. A backlog is pushed back by that much (the air carried one
        transmission at a time), unless this radio is below its fair share; an idle radio waits
        until it ended."""
        before = self._heard.get(tx)
        self._heard[tx] = now
        if self._counted_at == now and (before is None or before <= now - self._window_usec):
            self._counted += 1  # a contender new to the window, after this step's count
        if self.queued and self._below_fair_share(now):
            return
        self._free_at = max(self._free_at, now - airtime_usec) + airtime_usec

    def _below_fair_share(self, now: int) -> bool:
        """Worked out once per simulation time and count of contenders (a backlogged radio asks at
        every transmission it hears; its own airtime changes only when it sends, in `due`)."""
        contenders = self._contenders(now)
        if now != self._share_at or contenders != self._share_contenders:
            self._share_at, self._share_contenders = now, contenders
            self._below_share = self._own.rate(now) / 1e6 < 1.0 / (1 + contenders)
        return self._below_share

    def _contenders(self, now: int) -> int:
        """Transmitters heard within the window, counted once per simulation time (a step brings
        the transmissions of every node in range)."""
        if now != self._counted_at:
            horizon = now - self._window_usec
            self._counted_at = now
            self._counted = sum(1 for t in self._heard.values() if t > horizon)
            if len(self._heard) > 2 * self._counted + 8:  # neighbours long silent, or gone
                self._heard = {n: t for n, t in self._heard.items() if t > horizon}
        return self._counted

    def due(self, now: int, rate_bps: float) -> list[bytes]:
        """The packets whose transmission has ended by `now`, in order."""
        out: list[bytes] = []
        while rate_bps > 0:
            i = 0 if self._queues[0] else 1 if self._queues[1] else 2
            queue = self._queues[i]
            if not queue:
                break
            airtime = len(queue[0]) * 8e6 / rate_bps
            end = self._free_at + airtime
            if end > now:
                break
            self._free_at = end
            self._own.add(now, airtime)
            self._share_at = -1
            packet = queue.popleft()
            self._bytes[i] -= len(packet)
            out.append(packet)
        return out

    @property
    def queued(self) -> int:
        return len(self._queues[0]) + len(self._queues[1]) + len(self._queues[2])

    @property
    def queued_bytes(self) -> int:
        return self._bytes[0] + self._bytes[1] + self._bytes[2]


# --- statistics ------------------------------------------------------------------------------------

STATS_WINDOW_US = 1_000_000


class RateWindow:
    """A quantity (bytes, µs of airtime) per second over the last `window_usec` of simulation time."""

    __slots__ = ("window_usec", "_events", "_bytes")

    def __init__(self, window_usec: int):
        self.window_usec = window_usec
        self._events: deque[tuple[int, float]] = deque()
        self._bytes = 0.0

    def add(self, now: int, count: float) -> None:
        self._events.append((now, count))
        self._bytes += count
        self._trim(now)

    def rate(self, now: int) -> float:
        self._trim(now)
        return self._bytes * 1e6 / self.window_usec

    def _trim(self, now: int) -> None:
        events, horizon = self._events, now - self.window_usec
        while events and events[0][0] <= horizon:
            self._bytes -= events.popleft()[1]


class PeerStats:
    """Counters of one peer as this node sees it."""

    __slots__ = ("sent", "delivered", "lost", "tx", "rx")

    def __init__(self, window_usec: int):
        self.sent = self.delivered = self.lost = 0
        self.tx = RateWindow(window_usec)
        self.rx = RateWindow(window_usec)


class LinkStats(NamedTuple):
    """One SS_LINK_STATS row. The send queue is the node's, shared by all peers (one channel)."""

    peer: int
    sent: int
    delivered: int
    lost: int
    queued: int
    queue_dropped: int
    tx_rate: float  # bytes/s
    rx_rate: float  # bytes/s


class LinkStatsBook:
    """Per-peer counters of one radio, shared by its receiver and its sender."""

    def __init__(self, window_usec: int = STATS_WINDOW_US):
        self.window_usec = window_usec
        self._peers: dict[int, PeerStats] = {}

    def peer(self, peer: int) -> PeerStats:
        stats = self._peers.get(peer)
        if stats is None:
            stats = self._peers[peer] = PeerStats(self.window_usec)
        return stats

    def rows(self, now: int, queued: int = 0, queue_dropped: int = 0) -> list[LinkStats]:
        return [LinkStats(peer, s.sent, s.delivered, s.lost, queued, queue_dropped, s.tx.rate(now), s.rx.rate(now))
                for peer, s in sorted(self._peers.items())]


_LINK_STATS: Final = WireFormat(mav.MAVLink_ss_link_stats_message).require_order(
    "time_usec", "sent", "delivered", "lost", "queue_dropped", "tx_rate", "rx_rate", "queued", "node", "peer")


def encode_link_stats(codec: Codec, now: int, rows: Iterable[LinkStats]) -> bytes:
    """SS_LINK_STATS frames of the node `codec.sysid`, one per peer, packed straight from the wire
    order: a node has a row for every peer it hears, every second (the dialect's message objects
    cost 6.5 us a frame)."""
    pack, sysid = _LINK_STATS.struct.pack, codec.sysid
    return b"".join(codec.wire_frame(_LINK_STATS, pack(now, r.sent, r.delivered, r.lost, r.queue_dropped, r.tx_rate,
                                                       r.rx_rate, min(r.queued, 0xFFFF), sysid, r.peer))
                    for r in rows)


# --- receiving -------------------------------------------------------------------------------------

BASE_LATENCY_US = 1_000  # a radio's own per-hop delay (MAC and processing), on top of the airtime
_MAX_BER = 1.0 - 1e-9  # log1p(-1) is undefined; this flips every bit all the same


def flip_bits(data: bytes, ber: float, rng: random.Random) -> tuple[bytes, int]:
    """`data` with each bit flipped with probability `ber`, and how many were flipped.

    The gap to the next flipped bit is drawn geometrically: one draw per flip, not per bit."""
    log_keep = math.log1p(-min(ber, _MAX_BER))
    buf, bits, flips, pos = bytearray(data), len(data) * 8, 0, -1
    while True:
        pos += 1 + int(math.log(1.0 - rng.random()) / log_keep)
        if pos >= bits:
            return (bytes(buf) if flips else data), flips
        buf[pos >> 3] ^= 1 << (pos & 7)
        flips += 1


class Delivery(NamedTuple):
    due_usec: float
    packet: Packet


class RadioRx:
    """The receiving end of one radio: per transmission heard on the air, whether and when it is
    received, from the link table and the faults; and the per-peer statistics of what it heard."""

    def __init__(self, node: int, seed: int, book: LinkStatsBook | None = None,
                 base_latency_usec: float = BASE_LATENCY_US):
        self.node = node
        self.rng = random.Random(seed)
        self.book = book if book is not None else LinkStatsBook()
        self.base_latency_usec = base_latency_usec
        self.malformed = 0
        self._pending: list[tuple[float, int, Packet]] = []  # heap by due time, then arrival order
        self._order = itertools.count()
        self._airtime_key: tuple[int, bool, int] | None = None  # the link table and faults it holds for
        self._checked_at = -1  # the time, table version and faults version `_airtime_key` was last checked at
        self._checked_links = -1
        self._checked_faults = -1
        self._usec_per_byte: dict[int, float] = {}  # transmitter -> airtime of a byte from it here

    def receive(self, data: bytes, now: int, links: LinkTable, faults: LinkFaults) -> list[Delivery]:
        """Schedule what this node receives of one transmission (none, one, or a duplicate too)."""
        try:
            packet = decode_packet(data)
        except RadioError:
            self.malformed += 1
            return []
        return self.hear(packet, now, links, faults)

    def airtime_usec(self, packet: Packet, now: int, links: LinkTable, faults: LinkFaults) -> float:
        """How long a transmission kept this receiver's air busy: its length at the rate of the link
        it came over, whether it is received or not (a frame lost to fading, or not addressed to
        this node, occupied the air all the same); 0 from a transmitter out of range or cut off by
        a partition or blackout (they do not share the air). Every node hears every transmission
        in range, so the time per byte from each transmitter is kept until the link table or the
        faults change (looked at once per simulation time unless either is replaced meanwhile)."""
        tx = packet.tx
        if tx == self.node:
            return 0.0
        if now != self._checked_at or links.version != self._checked_links or faults.version != self._checked_faults:
            key = link_state(links, faults, now)
            self._checked_at, self._checked_links, self._checked_faults = now, links.version, faults.version
            if key != self._airtime_key:
                self._airtime_key = key
                self._usec_per_byte.clear()
        per_byte = self._usec_per_byte.get(tx)
        if per_byte is None:
            per_byte = self._usec_per_byte[tx] = self._link_usec_per_byte(tx, now, links, faults)
        return (HEADER.size + len(packet.payload)) * per_byte

    def _link_usec_per_byte(self, tx: int, now: int, links: LinkTable, faults: LinkFaults) -> float:
        link = links.link(tx, self.node, now)
        if link is None:
            return 0.0
        effect = faults.effect(tx, self.node, now)
        if effect.cut:
            return 0.0
        return 8e6 / min(link.bandwidth, effect.bandwidth)

    def hear(self, packet: Packet, now: int, links: LinkTable, faults: LinkFaults) -> list[Delivery]:
        """`receive` of a transmission decoded already (once for every receiver of a process)."""
        tx = packet.tx
        if tx == self.node:
            return []  # our own transmission
        peer = self.book.peer(tx)
        link = links.link(tx, self.node, now)
        effect = faults.effect(tx, self.node, now)
        rng = self.rng
        if link is None or effect.cut or rng.random() >= (1.0 - link.loss) * (1.0 - effect.loss):
            peer.lost += 1
            return []
        if effect.ber:
            payload, flips = flip_bits(packet.payload, effect.ber, rng)
            if flips and packet.kind == BEACON:
                peer.lost += 1  # a beacon carries no CRC of its own: a radio drops it whole
                return []
            packet = packet._replace(payload=payload)
        peer.delivered += 1
        peer.rx.add(now, HEADER.size + len(packet.payload))
        copies = 2 if effect.duplication and rng.random() < effect.duplication else 1
        deliveries = []
        for _ in range(copies):
            delay = effect.latency_usec
            if effect.jitter_usec:
                delay += rng.uniform(-effect.jitter_usec, effect.jitter_usec)
            due = now + self.base_latency_usec + max(0.0, delay)
            heapq.heappush(self._pending, (due, next(self._order), packet))
            deliveries.append(Delivery(due, packet))
        return deliveries

    def pending_due(self, now: int) -> list[Packet]:
        """The received packets whose delivery time has come, by due time."""
        pending, out = self._pending, []
        while pending and pending[0][0] <= now:
            out.append(heapq.heappop(pending)[2])
        return out

    def stats(self, now: int) -> list[LinkStats]:
        return self.book.rows(now)


# --- routing ---------------------------------------------------------------------------------------

BEACON_WINDOW = 16  # beacons over which a neighbour's delivery ratio is measured
_WINDOW_MASK = (1 << BEACON_WINDOW) - 1


def _newer(seq: int, than: int) -> bool:
    """Sequence-number order with wrap-around (RFC 1982 style, 16 bits)."""
    return 0 < (seq - than) & SEQ_MASK < 0x8000


def _prune(entries: dict, horizon: float) -> bool:
    """Drop the entries last refreshed at or before `horizon`; True if any was."""
    gone = [key for key, entry in entries.items() if entry.time <= horizon]
    for key in gone:
        del entries[key]
    return bool(gone)


class SeenSet:
    """(kind, origin, seq) of flooded packets seen lately, so each is handled once.

    Bounded in size and in age: a restarted node reuses its numbers, and they count as new again
    after `window_usec`, which must outlast any delay in the mesh."""

    def __init__(self, capacity: int = 8192, window_usec: int = 10_000_000):
        self.capacity = capacity
        self.window_usec = window_usec
        self._seen: OrderedDict[tuple[int, int, int], int] = OrderedDict()

    def first(self, key: tuple[int, int, int], now: int) -> bool:
        """True the first time `key` is seen within the window (and remember it)."""
        seen = self._seen
        then = seen.get(key)
        if then is not None and now - then < self.window_usec:
            return False
        seen[key] = now
        seen.move_to_end(key)
        horizon = now - self.window_usec
        while len(seen) > self.capacity or next(iter(seen.values())) <= horizon:
            seen.popitem(last=False)
        return True


class _Heard:
    __slots__ = ("seq", "mask", "span", "time")

    def __init__(self, seq: int, time: int):
        self.seq, self.mask, self.span, self.time = seq, 1, 1, time

    def ratio(self) -> float:
        return self.mask.bit_count() / self.span


class NeighbourTable:
    """Nodes this one hears directly, each with the share of its last beacons that arrived: the
    measured link quality that ETX needs. A neighbour silent for `timeout_usec` is gone."""

    def __init__(self, timeout_usec: int):
        self.timeout_usec = timeout_usec
        self._heard: dict[int, _Heard] = {}
        self.version = 0  # changes whenever a ratio or the set of neighbours does

    def heard(self, peer: int, seq: int, now: int) -> None:
        """A beacon of `peer` (number `seq`) arrived straight from it."""
        h = self._heard.get(peer)
        if h is None:
            self._heard[peer] = _Heard(seq, now)
            self.version += 1
            return
        if not _newer(seq, h.seq):
            return  # a duplicate, or an old beacon delayed past a newer one
        gap = (seq - h.seq) & SEQ_MASK
        before = h.ratio()
        h.mask = ((h.mask << min(gap, BEACON_WINDOW)) | 1) & _WINDOW_MASK
        h.span = min(BEACON_WINDOW, h.span + gap)
        h.seq, h.time = seq, now
        if h.ratio() != before:
            self.version += 1

    def prune(self, now: int) -> None:
        if _prune(self._heard, now - self.timeout_usec):
            self.version += 1

    def ratios(self) -> dict[int, float]:
        return {peer: h.ratio() for peer, h in self._heard.items()}

    def ratio(self, peer: int) -> float:
        h = self._heard.get(peer)
        return h.ratio() if h is not None else 0.0

    def peers(self) -> Iterable[int]:
        return self._heard.keys()


class _LinkState:
    __slots__ = ("seq", "ratios", "relays", "time")

    def __init__(self, seq: int, beacon: Beacon, time: int):
        self.seq, self.ratios, self.relays, self.time = seq, beacon.ratios, beacon.relays, time


class LinkStateDb:
    """The latest beacon of every other node (its neighbour list and its chosen relays), forgotten
    after `timeout_usec` without a refresh (the node is gone or out of reach)."""

    def __init__(self, timeout_usec: int):
        self.timeout_usec = timeout_usec
        self._states: dict[int, _LinkState] = {}
        self.version = 0  # changes whenever the neighbours some node reports do

    def update(self, origin: int, seq: int, beacon: Beacon, now: int) -> None:
        old = self._states.get(origin)
        if old is not None and not _newer(seq, old.seq):
            return
        self._states[origin] = _LinkState(seq, beacon, now)
        if old is None or old.ratios != beacon.ratios:
            self.version += 1

    def reported(self, origin: int) -> dict[int, float]:
        state = self._states.get(origin)
        return state.ratios if state is not None else {}

    def relays(self, origin: int) -> frozenset[int]:
        state = self._states.get(origin)
        return state.relays if state is not None else frozenset()

    def prune(self, now: int) -> None:
        if _prune(self._states, now - self.timeout_usec):
            self.version += 1


def _poor(ratio: float) -> bool:
    """Below RELAY_RATIO, allowing for the 1/255 steps a beacon carries ratios in."""
    return ratio < RELAY_RATIO - 0.5 / 255


def select_relays(node: int, heard: dict[int, float], reported) -> frozenset[int]:
    """The neighbours that must relay `node`'s floods (multipoint relays, RFC 3626 section 8.3.1,
    with lossy links): together they reach every two-hop neighbour, and, heard at least at
    RELAY_RATIO, every neighbour whose link with `node` is poor either way (it may miss a flood).

    `heard`: how well `node` hears each neighbour; `reported(n)`: n's beacon ratios. Candidates
    are the neighbours that report hearing `node`. Those that alone reach some target are taken
    first, then, greedily, the one reaching most targets still missed (ties: the better link,
    then the lower number), as OLSR does. Where every node hears every other well, no relay."""
    candidates = {n: reported(n) for n in heard if reported(n).get(node)}
    targets: set[int] = set()
    for n, ratio in heard.items():
        back = reported(n).get(node, 0.0)
        if not back or _poor(min(ratio, back)):
            targets.add(n)
    # two-hop neighbours, by set operations on the reported keys (where all hear all, N^2 of them)
    targets.update(set().union(*candidates.values()).difference(heard, (node,)))
    reach = {c: {t for t in targets if t != c and t in ratios and (t not in heard or not _poor(ratios[t]))}
             for c, ratios in candidates.items()}
    missed = set().union(*reach.values()) if reach else set()
    chosen: set[int] = set()
    for t in sorted(missed):
        covering = [c for c, r in reach.items() if t in r]
        if len(covering) == 1:
            chosen.add(covering[0])
    for c in chosen:
        missed -= reach[c]

    def quality(c: int) -> float:
        return min(heard[c], candidates[c][node])

    while missed:
        best = max(reach, key=lambda c: (len(reach[c] & missed), quality(c), -c))
        chosen.add(best)
        missed -= reach[best]
    return frozenset(chosen)


class Router:
    """Next hops by Dijkstra over the link-state graph, cost ETX = 1 / (d_f d_r) per link.

    A link is an edge only when each end reports hearing the other (no acknowledgements travel,
    but a route must work both ways). Routes are recomputed only after a table changed, and, asked
    with the time, at most once per `min_interval_usec` while a route to the destination exists:
    among 48 nodes some ratio changes with nearly every beacon, and each Dijkstra costs O(N^2).
    A neighbour on a link of ETX <= 2 is its own next hop without a search: every path of two
    hops or more costs at least 2."""

    def __init__(self, node: int, neighbours: NeighbourTable, lsdb: LinkStateDb, min_interval_usec: int = 0):
        self.node = node
        self.neighbours = neighbours
        self.lsdb = lsdb
        self.min_interval_usec = min_interval_usec
        self._versions: tuple[int, int] | None = None
        self._next: dict[int, int] = {}
        self._computed_at = -math.inf
        self.searches = 0  # Dijkstra runs

    def next_hop(self, dst: int, now: int | None = None) -> int | None:
        if self.neighbours.ratio(dst) * self.lsdb.reported(dst).get(self.node, 0.0) >= 0.5:
            return dst
        versions = (self.neighbours.version, self.lsdb.version)
        if versions != self._versions and (now is None or dst not in self._next
                                           or now - self._computed_at >= self.min_interval_usec):
            self._next, self._versions = self._compute(), versions
            self._computed_at = -math.inf if now is None else now
        return self._next.get(dst)

    def _compute(self) -> dict[int, int]:
        self.searches += 1
        own = self.neighbours.ratios()

        def reported(n: int) -> dict[int, float]:
            return own if n == self.node else self.lsdb.reported(n)

        best = {self.node: 0.0}
        first: dict[int, int] = {}
        heap = [(0.0, self.node, self.node)]
        while heap:
            cost, n, hop = heapq.heappop(heap)
            if n in first or cost > best[n]:
                continue
            if n != self.node:
                first[n] = hop
            for m, forward in reported(n).items():
                back = reported(m).get(n)
                if not back or m == self.node or m in first:
                    continue
                c = cost + 1.0 / (forward * back)
                if c < best.get(m, math.inf):
                    best[m] = c
                    heapq.heappush(heap, (c, m, m if n == self.node else hop))
        return first


# --- one node's mesh -------------------------------------------------------------------------------

DEFAULT_QUEUE_BYTES = 64_000  # 0.7 s at the nominal rate
BEACON_PERIOD_US = 1_000_000
MAX_HOPS = 16
# A neighbour or link state not refreshed for this many beacon periods is gone (checked at each beacon).
EXPIRY_BEACONS = 4
ROUTE_INTERVAL_US = 500_000  # routes follow the link state at most this often (half a beacon period)
RELAY_RATIO = 0.75  # a neighbour heard below this (either way) may miss a flood: relays must cover it


@dataclass
class MeshCounters:
    """What the mesh itself dropped or rerouted (the links' losses are in the LinkStats)."""

    duplicates: int = 0  # flooded packets suppressed as seen before
    hop_limit: int = 0  # unicast packets for another node with no hop left
    flooded: int = 0  # unicast packets flooded for want of a route
    bad_beacons: int = 0


class MeshNode:
    """One node's radio mesh: originates, receives, relays and routes, on simulation time.

    DATA rules: unicast (next_hop a node) is relayed by that node toward dst with ttl - 1; a node
    with no route to dst yet sends straight to dst if it hears dst, else floods. A flood (next_hop
    BROADCAST: dst BROADCAST, or no route known yet) is relayed at most once by a node, while
    ttl > 0 and only by the relays its transmitter chose (`select_relays`, named in its beacons),
    and delivered where dst matches. Floods are suppressed by (kind, origin, seq); unicast
    is not, so a DUPLICATION fault on a route reaches the application as it would by radio.
    BEACONs go out every `beacon_period_usec` and are flooded to build every node's link state."""

    def __init__(self, node: int, seed: int, links: LinkTable, faults: LinkFaults, *,
                 queue_limit_bytes: int = DEFAULT_QUEUE_BYTES, beacon_period_usec: int = BEACON_PERIOD_US,
                 max_hops: int = MAX_HOPS, base_latency_usec: float = BASE_LATENCY_US,
                 beacons: BeaconCache | None = None):
        self.node = node
        self.beacons = beacons if beacons is not None else BeaconCache()  # its process's air's, when it has one
        self.links = links
        self.faults = faults
        self.book = LinkStatsBook()
        self.rx = RadioRx(node, seed, self.book, base_latency_usec)
        self.tx = RadioTx(queue_limit_bytes)
        expiry = EXPIRY_BEACONS * beacon_period_usec
        self.neighbours = NeighbourTable(expiry)
        self.lsdb = LinkStateDb(expiry)
        self.router = Router(node, self.neighbours, self.lsdb, ROUTE_INTERVAL_US)
        self.seen = SeenSet()
        self.counters = MeshCounters()
        self.beacon_period_usec = beacon_period_usec
        self.max_hops = max_hops
        self._seq = {DATA: 0, BEACON: 0, BUNDLES: 0}
        self.bundle_frames: list[tuple[int, bytes]] = []  # (neighbour, frame) received, for the DTN agent to take
        self._next_beacon = 0  # simulation time starts at 0: the first tick beacons
        self._rate_key: tuple | None = None
        self._rate = float(NOMINAL_BANDWIDTH)

    def send(self, frames: bytes, dst: int, now: int) -> bool:
        """Originate a DATA packet for `dst` (BROADCAST for all); False if the queue dropped it."""
        hop = BROADCAST if dst == BROADCAST else self._route(dst, now)
        return self.tx.enqueue(encode_packet(Packet(DATA, self.node, dst, self.node, hop, self._next_seq(DATA),
                                                    self.max_hops, frames)), now)

    def send_bundle_frame(self, frame: bytes, neighbour: int, now: int) -> bool:
        """A DTN frame to a neighbour (BROADCAST: to every node that hears it), one hop and never
        relayed (the DTN agents are the hops), at the lowest priority; False if its queue dropped it."""
        return self.tx.enqueue(encode_packet(Packet(BUNDLES, self.node, neighbour, self.node, neighbour,
                                                    self._next_seq(BUNDLES), 0, frame)), now, bulk=True)

    def backlog_usec(self, now: int) -> int:
        """How long what this radio has queued takes to go out at its channel's rate now."""
        return int(self.tx.queued_bytes * 8e6 / self._channel_rate(now))

    def contacts(self) -> list[int]:
        """The nodes this one hears directly now (their beacons arrive): a DTN agent's contacts."""
        return sorted(self.neighbours.peers())

    def on_air(self, data: bytes, now: int) -> list[bytes]:
        """Hear one transmission; the payloads delivered to this node by `now`."""
        try:
            self.hear(decode_packet(data), now)
        except RadioError:
            self.rx.malformed += 1
        return self.arrivals(now)

    def hear(self, packet: Packet, now: int) -> None:
        """`on_air` of a transmission decoded already, without collecting the arrivals (a node
        hearing a step's transmissions collects them once): every transmission in range occupies
        this node's air (it defers its own); a flood, or unicast with this node as next hop, is
        received as the channel decides."""
        busy = self.rx.airtime_usec(packet, now, self.links, self.faults)
        if busy:
            self.tx.defer(now, packet.tx, busy)
        hop = packet.next_hop
        if hop == BROADCAST or hop == self.node:
            self.rx.hear(packet, now, self.links, self.faults)

    def arrivals(self, now: int) -> list[bytes]:
        """Payloads for this node whose delivery time has come (latency); relays are queued."""
        out = []
        for packet in self.rx.pending_due(now):
            payload = self._handle(packet, now)
            if payload is not None:
                out.append(payload)
        return out

    def tick(self, now: int) -> list[bytes]:
        """The packets to put on the air now: beacons, relays and originated traffic at the channel rate."""
        if now >= self._next_beacon:
            self._next_beacon = now + self.beacon_period_usec
            self.neighbours.prune(now)
            self.lsdb.prune(now)
            ratios = self.neighbours.ratios()
            relays = select_relays(self.node, ratios, self.lsdb.reported)
            beacon = Packet(BEACON, self.node, BROADCAST, self.node, BROADCAST, self._next_seq(BEACON),
                            self.max_hops, encode_beacon(ratios, relays))
            self.tx.enqueue(encode_packet(beacon), now, control=True)
        if not self.tx.queued:
            return []  # most steps: the rate (a look at every link) is not needed
        sent = self.tx.due(now, self._channel_rate(now))
        for packet in sent:
            self._count_sent(packet, now)
        return sent

    def stats(self, now: int) -> list[LinkStats]:
        return self.book.rows(now, self.tx.queued, self.tx.dropped)

    def _channel_rate(self, now: int) -> float:
        """`channel_rate`, worked out again only when the link table or the faults changed."""
        key = link_state(self.links, self.faults, now)
        if key != self._rate_key:
            self._rate_key, self._rate = key, channel_rate(self.node, self.links, self.faults, now)
        return self._rate

    def _next_seq(self, kind: int) -> int:
        seq = self._seq[kind]
        self._seq[kind] = (seq + 1) & SEQ_MASK
        return seq

    def _route(self, dst: int, now: int) -> int:
        """The next hop toward `dst`: the route, else `dst` itself when it is heard directly (its
        beacons arrive, but the link state has not yet shown both ends), else a flood."""
        hop = self.router.next_hop(dst, now)
        if hop is not None:
            return hop
        if dst in self.neighbours.peers():
            return dst
        self.counters.flooded += 1
        return BROADCAST

    def _handle(self, p: Packet, now: int) -> bytes | None:
        if p.src == self.node:
            return None  # our own packet, relayed back to us
        if p.kind == BEACON:
            self._on_beacon(p, now)
            return None
        if p.kind == BUNDLES:  # one hop: for this node, or for every node that hears it; never relayed
            if p.next_hop in (self.node, BROADCAST) and p.dst in (self.node, BROADCAST):
                self.bundle_frames.append((p.src, p.payload))
            return None
        if p.next_hop == BROADCAST:
            return self._on_flood(p, now)
        if p.next_hop != self.node:
            return None  # unicast for another relay, overheard (the swarm's air does not bring these)
        if p.dst == self.node:
            return p.payload
        if p.ttl == 0:
            self.counters.hop_limit += 1
        else:
            self._relay(p, self._route(p.dst, now), now)
        return None

    def _on_flood(self, p: Packet, now: int) -> bytes | None:
        if not self._first(p, now):
            return None
        if p.dst != self.node and p.ttl and self._chosen_by(p.tx):
            self._relay(p, BROADCAST, now)
        return p.payload if p.dst in (BROADCAST, self.node) else None

    def _on_beacon(self, p: Packet, now: int) -> None:
        if p.tx == p.src:
            self.neighbours.heard(p.src, p.seq, now)
        if not self._first(p, now):
            return
        try:
            beacon = self.beacons.decode(p.payload)
        except RadioError:
            self.counters.bad_beacons += 1
            return
        self.lsdb.update(p.src, p.seq, beacon, now)
        if p.ttl and self._chosen_by(p.tx):
            self._relay(p, BROADCAST, now, control=True)

    def _chosen_by(self, tx: int) -> bool:
        """Whether `tx` named this node among the relays of its floods in its last beacon. Where
        every node hears every other a flood costs one transmission instead of N; along a chain,
        or around a lossy link, the relays that reach the others relay."""
        return self.node in self.lsdb.relays(tx)

    def _first(self, p: Packet, now: int) -> bool:
        if self.seen.first((p.kind, p.src, p.seq), now):
            return True
        self.counters.duplicates += 1
        return False

    def _relay(self, p: Packet, next_hop: int, now: int, control: bool = False) -> None:
        self.tx.enqueue(encode_packet(p._replace(tx=self.node, next_hop=next_hop, ttl=p.ttl - 1)), now, control)

    def _count_sent(self, packet: bytes, now: int) -> None:
        hop = next_hop_of(packet)
        peers = [peer for peer, _ in self.links.peers(self.node, now)] if hop == BROADCAST else [hop]
        for peer in peers:
            stats = self.book.peer(peer)
            stats.sent += 1
            stats.tx.add(now, len(packet))
