"""A node's bundle agent: custody hop by hop, on DTN time passed in (no clock, no I/O of its own).

The convergence layer between two swarm nodes carries `frame`s (a CBOR array):

- [BUNDLE, bundle, copies]: a bundle, and how many of the sender's spray copies come with it;
- [ACK, key]: the receiver has committed the bundle to its store (or delivered it, or had it):
  only now does the sender count it as handed over;
- [REFUSE, key, reason]: the receiver cannot take it (its quota is full); the sender keeps it;
- [SUMMARY, digests]: what the sender holds or has handled (routing.py), to every contact at
  once (EVERY_CONTACT) every `summary_every_ms`, in frames of SUMMARY_DIGESTS; a contact adds
  each to what it knows the sender has (as it adds every bundle the sender sent or took).

Received, a bundle is checked as RFC 9171 5.6 asks (its CRCs by decoding, unknown blocks by
their flags, its lifetime and hop limit), then delivered here if it is for this node, otherwise
stored and acknowledged; duplicates (by bundle id) are acknowledged and dropped. The sender keeps
a bundle until the next hop acknowledges it and sends it again after the contact's retransmission
time-out (`RetransmitTimer`, TCP's, at least `retransmit_ms`), counted from when the bundle
leaves the convergence layer's queue (`send_delay_ms`), or on a planned link after
`retransmit_ms` and its own round trip (`round_trip_ms`); with each
contact it follows the routing mode. Expired bundles are deleted. Every status the bundle asked
for (received, forwarded, delivered, deleted, with the RFC's reason codes) is reported to its
report-to endpoint by an administrative bundle, itself routed as any other. Malformed frames and
bundles are counted and dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from fsw.dtn import cbor
from fsw.dtn.bundle import (
    EID, Bundle, BundleError, BundleFlag, CreationTimestamp, ReasonCode, Status, bundle_age, decode_bundle, encode_bundle,
    encode_status_report, endpoint, expiry_reason, forwarded, fragment, hop_limit_exceeded, make_bundle, node_of, reassemble,
    report_requested, status_report, unknown_block_verdict,
)
from fsw.dtn.routing import EPIDEMIC, SPRAY, SPRAY_COPIES, copies_left, decode_summary, digest, encode_summary, handovers
from fsw.dtn.store import BundleStore, Held, QuotaFull, bundle_key

BUNDLE, ACK, REFUSE, SUMMARY = 1, 2, 3, 4
EVERY_CONTACT = "*"  # as the peer of a send: one frame that every contact hears (a radio broadcast)
REPORT_LIFETIME_MS = 24 * 3600 * 1000
MAX_COPIES = 2**31  # spray copies a frame may hand over: far more than any sprays
NEVER_MS = 2**63 - 1  # the store's latest time (SQLite's integers): a lifetime beyond it is forever
MAX_RTO_MS = 60_000  # RFC 6298's upper bound
FORWARD_GROWTH = 64  # bytes forwarded() may add to a bundle (previous node, age, hop count), kept free of a frame limit
SUMMARY_DIGESTS = 4096  # a summary vector goes in frames of this many digests (32 kB: the radio's packets stop at 64)


class FrameError(ValueError):
    """Bytes that are not a convergence-layer frame; the message says what is wrong."""


def encode_frame(kind: int, *body: object) -> bytes:
    return cbor.encode([kind, *body])


def decode_frame(data: bytes) -> list:
    try:
        value = cbor.decode(data)
    except cbor.CBORError as exc:
        raise FrameError(str(exc)) from None
    shapes = {BUNDLE: (bytes, int), ACK: (str,), REFUSE: (str, int), SUMMARY: (bytes,)}
    if not isinstance(value, list) or not value or type(value[0]) is not int or value[0] not in shapes:
        raise FrameError(f"not a frame: {value!r:.60}")
    kind, body = value[0], value[1:]
    types = shapes[kind]
    if len(body) != len(types) or not all(isinstance(v, t) and not isinstance(v, bool) for v, t in zip(body, types)):
        raise FrameError(f"frame kind {kind}: {len(types)} fields of {[t.__name__ for t in types]} expected")
    if kind == BUNDLE and not 0 <= body[1] <= MAX_COPIES:
        raise FrameError(f"{body[1]} spray copies: within 0..{MAX_COPIES}")
    return value


@dataclass
class Counters:
    created: int = 0
    received: int = 0
    duplicates: int = 0
    delivered: int = 0
    forwarded: int = 0  # handed over: the next hop acknowledged
    sent: int = 0  # bundle frames sent, retransmissions included
    refused: int = 0  # not taken: the quota was full
    expired: int = 0
    deleted: int = 0  # deleted on receipt: unknown blocks, hop limit, lifetime
    malformed: int = 0  # frames or bundles that did not decode
    reports: int = 0
    unreported: int = 0  # reports asked for that the full store had no room for
    fragmented: int = 0  # bundles this node cut into fragments for a contact that carries less


@dataclass
class RetransmitTimer:
    """One contact's retransmission time-out as TCP's (RFC 6298, without its back-off: on the radio
    a lost frame, not congestion, is the usual cause): the smoothed round trip of its
    acknowledgements plus four times their variation, at least `floor_ms`, at most MAX_RTO_MS."""
    floor_ms: int
    srtt: float | None = None
    rttvar: float = 0.0
    rto_ms: int = 0

    def __post_init__(self) -> None:
        self.rto_ms = self.floor_ms

    def sample(self, rtt_ms: int) -> None:
        if self.srtt is None:
            self.srtt, self.rttvar = float(rtt_ms), rtt_ms / 2
        else:
            self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - rtt_ms)
            self.srtt = 0.875 * self.srtt + 0.125 * rtt_ms
        self.rto_ms = min(max(self.floor_ms, round(self.srtt + 4 * self.rttvar)), MAX_RTO_MS)


@dataclass
class InFlight:
    sent_ms: int
    copies: int
    again: bool = False  # sent before: its acknowledgement says nothing of the round trip (Karn)


@dataclass
class Agent:
    node: str  # "cobot-K", "homebase", "earth"
    store: BundleStore
    send: Callable[[str, bytes], None]  # to a contact: its node name and a frame
    deliver: Callable[[Bundle], None]  # a bundle for one of this node's services
    mode: str = EPIDEMIC
    retransmit_ms: int = 2000
    summary_every_ms: int = 5000
    max_in_flight: int = 8  # bundles sent to one contact and not yet acknowledged
    # a contact's round trip beyond the radio's (Earth: twice the light time), waited for on top
    # of retransmit_ms before a bundle is sent to it again
    round_trip_ms: dict[str, int] = field(default_factory=dict)
    window: dict[str, int] = field(default_factory=dict)  # a contact's own max_in_flight (a long link's is its bandwidth x delay)
    # a contact on a planned route (Earth's link): the destination nodes it takes bundles for;
    # a bundle is handed to it whole (released once acknowledged), never as an epidemic copy
    routes: dict[str, Callable[[str], bool]] = field(default_factory=dict)
    # the largest bundle a contact carries in one frame (its own entry, else the default; None: any);
    # a larger one is fragmented (RFC 9171 5.8) before it goes to such a contact
    max_bundle: dict[str, int] = field(default_factory=dict)
    max_bundle_bytes: int | None = None
    # a contact on a link of its own (Earth's, an MTCP connection): its frames go there, not to `send`
    links: dict[str, Callable[[bytes], None]] = field(default_factory=dict)
    counters: Counters = field(default_factory=Counters)
    contacts: set[str] = field(default_factory=set)
    _in_flight: dict[tuple[str, str], InFlight] = field(default_factory=dict)
    _peer_has: dict[str, frozenset[bytes]] = field(default_factory=dict)
    _refused_by: dict[str, int] = field(default_factory=dict)  # contact -> when its quota refused
    _timers: dict[str, RetransmitTimer] = field(default_factory=dict)  # contact -> its retransmission timer
    # how long what the convergence layer holds queued takes to go out (the radio's backlog): a
    # frame sent now leaves that much later, and its acknowledgement is timed from then
    send_delay_ms: int = 0
    _next_summary: int = 0
    _sequence: int = 0
    _last_created: int = -1

    def __post_init__(self) -> None:
        if self.mode not in (EPIDEMIC, SPRAY):
            raise ValueError(f"routing mode {self.mode!r}: {EPIDEMIC} or {SPRAY}")
        self.node_id = endpoint(self.node)

    # --- bundles of this node's own ---------------------------------------------------------------
    def submit(self, service: str, destination: EID, payload: bytes, now_ms: int, lifetime_ms: int,
               flags: int = 0, report_to: EID | None = None) -> Bundle:
        """A bundle from this node's `service`, stored to go (QuotaFull when it does not fit); its
        reports, when `flags` ask for any, go to `report_to` (default: this node)."""
        bundle = self._create(endpoint(self.node, service), destination, payload, now_ms, lifetime_ms, flags,
                              report_to or self.node_id)
        self.counters.created += 1
        return bundle

    def _create(self, source: EID, destination: EID, payload: bytes, now_ms: int, lifetime_ms: int, flags: int,
                report_to: EID) -> Bundle:
        sequence = self._sequence if now_ms == self._last_created else 0
        self._sequence, self._last_created = sequence + 1, now_ms
        bundle = make_bundle(source, destination, payload, CreationTimestamp(now_ms, sequence), lifetime_ms,
                             flags=flags, report_to=report_to)
        self._accept(bundle, now_ms, SPRAY_COPIES if self.mode == SPRAY else 1)
        return bundle

    def _accept(self, bundle: Bundle, now_ms: int, copies: int) -> bool:
        """Deliver a bundle for this node, or store it to forward: False for a duplicate."""
        key = bundle_key(bundle.id)
        expires = min(now_ms + bundle.primary.lifetime - bundle_age(bundle, now_ms), NEVER_MS)
        if node_of(bundle.primary.destination) == self.node:
            if bundle.primary.flags & BundleFlag.IS_FRAGMENT:
                return self._piece_arrived(bundle, key, now_ms, expires)
            if self.store.seen(key):
                return False
            self.deliver(bundle)
            self.store.remember(key, expires)
            self.counters.delivered += 1
            self._report(bundle, Status.DELIVERED, ReasonCode.NO_INFO, now_ms)
            return True
        return self.store.add(bundle, encode_bundle(bundle), now_ms, expires, copies)

    def _piece_arrived(self, piece: Bundle, key: str, now_ms: int, expires: int) -> bool:
        """A fragment for this node: kept in the store (a restart loses none) until the bundle is
        whole, then reassembled and delivered (RFC 9171 5.9); False for a duplicate."""
        whole_key = bundle_key(piece.id.adu)
        if self.store.seen(whole_key) or not self.store.add(piece, encode_bundle(piece), now_ms, expires):
            return False
        keys = [k for k in self.store.keys_from(whole_key.rstrip() + " ") if k != whole_key]
        whole = reassemble(decode_bundle(self.store.data(k)) for k in keys)
        if whole is None:
            return True
        self.deliver(whole)
        self.store.remember(whole_key, expires)
        for k in keys:
            self.store.release(k, remember_until_ms=expires)
        self.counters.delivered += 1
        self._report(whole, Status.DELIVERED, ReasonCode.NO_INFO, now_ms)
        return True

    # --- the convergence layer ------------------------------------------------------------------
    def on_frame(self, peer: str, data: bytes, now_ms: int) -> None:
        try:
            frame = decode_frame(data)
        except FrameError:
            self.counters.malformed += 1
            return
        kind = frame[0]
        if kind == BUNDLE:
            self._received(peer, frame[1], frame[2], now_ms)
        elif kind == ACK:
            self._acknowledged(peer, frame[1], now_ms)
        elif kind == REFUSE:
            if self._in_flight.pop((peer, frame[1]), None) is not None:
                self._refused_by[peer] = now_ms
        else:
            try:
                self._peer_has[peer] = self._peer_has.get(peer, frozenset()) | decode_summary(frame[1])
            except ValueError:
                self.counters.malformed += 1

    def _received(self, peer: str, data: bytes, copies: int, now_ms: int) -> None:
        try:
            bundle = decode_bundle(data)
        except BundleError:
            self.counters.malformed += 1  # nothing in it can be trusted: no report, no acknowledgement
            return
        self.counters.received += 1
        key = bundle_key(bundle.id)
        verdict = unknown_block_verdict(bundle)
        reason = verdict.reason
        kept = verdict.bundle
        if kept is not None:
            if verdict.report:
                self._report(kept, Status.RECEIVED, reason, now_ms)
            expired = expiry_reason(kept, now_ms)
            if expired is not None:
                kept, reason = None, expired
            elif hop_limit_exceeded(kept):
                kept, reason = None, ReasonCode.HOP_LIMIT_EXCEEDED
        if kept is None:  # deleted here, as the RFC asks: the previous hop need not keep it either
            self.counters.deleted += 1
            self._report(bundle, Status.DELETED, reason, now_ms)
            self._send(peer, encode_frame(ACK, key))
            return
        try:
            fresh = self._accept(kept, now_ms, max(copies, 1))
        except QuotaFull:
            self.counters.refused += 1
            self._report(kept, Status.DELETED, ReasonCode.DEPLETED_STORAGE, now_ms)
            self._send(peer, encode_frame(REFUSE, key, int(ReasonCode.DEPLETED_STORAGE)))
            return
        if fresh and not verdict.report:
            self._report(kept, Status.RECEIVED, ReasonCode.NO_INFO, now_ms)
        elif not fresh:
            self.counters.duplicates += 1
        self._peer_has[peer] = self._peer_has.get(peer, frozenset()) | {digest(key)}  # it need not come back
        self._send(peer, encode_frame(ACK, key))

    def _acknowledged(self, peer: str, key: str, now_ms: int) -> None:
        flight = self._in_flight.pop((peer, key), None)
        if flight is None or not self.store.holds(key):
            return  # a late or repeated acknowledgement
        if not flight.again:
            self._timer(peer).sample(max(0, now_ms - flight.sent_ms))  # (the backlog may have gone faster)
        self.counters.forwarded += 1
        self._peer_has[peer] = self._peer_has.get(peer, frozenset()) | {digest(key)}
        held = self.store.entry(key)
        to_destination = node_of(held.destination) == peer or peer in self.routes
        left = copies_left(self.mode, held, flight.copies, to_destination)
        self._report(decode_bundle(self.store.data(key)), Status.FORWARDED, ReasonCode.NO_INFO, now_ms)
        if left == 0:
            self.store.release(key, remember_until_ms=held.expires_ms)
        elif left != held.copies:
            self.store.set_copies(key, left)

    # --- time ------------------------------------------------------------------------------------
    def tick(self, now_ms: int) -> None:
        """Expire, summarise to the contacts, and send each contact what routing hands it."""
        for held in self.store.expired(now_ms):
            self.counters.expired += 1
            self._report(decode_bundle(self.store.data(held.key)), Status.DELETED, ReasonCode.LIFETIME_EXPIRED, now_ms)
            self.store.release(held.key)
        self.store.forget(now_ms)
        if self.contacts and now_ms >= self._next_summary:
            self._next_summary = now_ms + self.summary_every_ms
            known = self.store.known()
            for at in range(0, max(len(known), 1), SUMMARY_DIGESTS):
                self.send(EVERY_CONTACT, encode_frame(SUMMARY, encode_summary(known[at:at + SUMMARY_DIGESTS])))
        if self.contacts:
            held = {h.key: h for h in self.store.held()}  # read once a tick, for every contact
            for peer in sorted(self.contacts):
                self._send_to(peer, now_ms, held)

    def _send_to(self, peer: str, now_ms: int, held: dict[str, Held]) -> None:
        planned = self.round_trip_ms.get(peer)  # a planned link's round trip is known, not measured
        timer = self._timer(peer)
        patience = self.retransmit_ms + planned if planned is not None else timer.rto_ms
        refused = self._refused_by.get(peer)
        if refused is not None and now_ms - refused < patience:
            return
        waiting = {k for (p, k), f in self._in_flight.items() if p == peer and now_ms - f.sent_ms < patience}
        room = self.window.get(peer, self.max_in_flight) - len(waiting)
        route = self.routes.get(peer)
        limit = self.max_bundle.get(peer, self.max_bundle_bytes)
        for h in handovers(self.mode, held.values(), peer, self._peer_has.get(peer, frozenset())):
            if room <= 0:
                return
            destination = node_of(held[h.key].destination)
            if h.key in waiting or destination == self.node or route is not None and not route(destination):
                continue  # (a fragment for this node waits here for the rest)
            if limit is not None and held[h.key].size + FORWARD_GROWTH > limit:
                self._fragment(held.pop(h.key), limit - FORWARD_GROWTH)  # gone for this tick's other contacts too
                continue  # its fragments go from the next tick
            bundle = decode_bundle(self.store.data(h.key))
            residence = max(0, now_ms - held[h.key].received_ms)
            self._send(peer, encode_frame(BUNDLE, encode_bundle(forwarded(bundle, self.node_id, residence)), h.copies))
            # timed from when it leaves, behind what the convergence layer has queued already
            self._in_flight[(peer, h.key)] = InFlight(now_ms + self.send_delay_ms, h.copies, (peer, h.key) in self._in_flight)
            self.counters.sent += 1
            room -= 1

    def _send(self, peer: str, frame: bytes) -> None:
        link = self.links.get(peer)
        if link is None:
            self.send(peer, frame)
        else:
            link(frame)

    def _fragment(self, h: Held, max_size: int) -> None:
        """Replace a stored bundle by its fragments of at most `max_size` bytes; one that must not
        be fragmented, or whose fragments do not fit the quota, stays whole for another contact."""
        try:
            pieces = fragment(decode_bundle(self.store.data(h.key)), max_size)
        except BundleError:
            return
        added = []
        try:
            for piece in pieces:
                piece_key = bundle_key(piece.id)
                if self.store.add(piece, encode_bundle(piece), h.received_ms, h.expires_ms, h.copies):
                    added.append(piece_key)
        except QuotaFull:
            for piece_key in added:
                self.store.release(piece_key)
            return
        self.store.release(h.key, remember_until_ms=h.expires_ms)
        self.counters.fragmented += 1

    def _timer(self, peer: str) -> RetransmitTimer:
        timer = self._timers.get(peer)
        if timer is None:
            timer = self._timers[peer] = RetransmitTimer(self.retransmit_ms)
        return timer

    def contact_lost(self, peer: str) -> None:
        """The radio no longer reaches `peer`: what was in flight to it is sent again elsewhere or later."""
        self.contacts.discard(peer)
        for pair in [p for p in self._in_flight if p[0] == peer]:
            del self._in_flight[pair]

    # --- status reports -----------------------------------------------------------------------------
    def _report(self, subject: Bundle, status: Status, reason: int, now_ms: int) -> None:
        if subject.primary.flags & BundleFlag.ADMIN_RECORD or not report_requested(subject, status):
            return  # reports are never reported on (RFC 9171 5.1)
        record = encode_status_report(status_report(subject, [status], reason, now_ms))
        try:
            self._create(self.node_id, subject.primary.report_to, record, now_ms, REPORT_LIFETIME_MS,
                         BundleFlag.ADMIN_RECORD, self.node_id)
        except QuotaFull:
            self.counters.unreported += 1  # a report that does not fit is not worth a bundle that does
            return
        self.counters.reports += 1

    def held(self) -> list[Held]:
        return self.store.held()
