"""A bundle agent fed mutated bundles and mutated convergence-layer frames, seeded so that every run
is the same: bit flips, insertions, deletions, every truncation, CBOR-level mutations with the CRCs
made to match (wrong major types, huge lengths, indefinite-length items, deep nesting, wrong array
lengths, bad EIDs, CRC types, unknown blocks with every flag combination) and frames of the wrong
shape. Nothing may escape `Agent.on_frame` or `Agent.tick`; every input is counted exactly once
(malformed, or received and then deleted, refused, a duplicate, delivered or stored) and answered
with one acknowledgement or refusal, or with nothing; the store stays consistent with what it
holds; and afterwards a valid bundle is delivered, or stored, acknowledged and forwarded, as
normal."""

from __future__ import annotations

import functools
import itertools
import random
from collections import Counter
from dataclasses import asdict, replace

import pytest

from fsw.dtn import cbor
from fsw.dtn.agent import ACK, BUNDLE, MAX_COPIES, REFUSE, SUMMARY, Agent, FrameError, decode_frame, encode_frame
from fsw.dtn.bundle import (
    KNOWN_BLOCK_TYPES, BlockFlag, Bundle, BundleError, BundleFlag, CanonicalBlock, CreationTimestamp, CRCType, HopCount,
    ReasonCode, bundle_age_block, decode_bundle, encode_bundle, endpoint, expiry_reason, fragment, hop_count_block,
    hop_limit_exceeded, make_bundle, payload_block, previous_node_block, unknown_block_verdict,
)
from fsw.dtn.store import BundleStore, bundle_key
from tests.unit.test_fsw_dtn_agent import HOUR, T0, frame_of
from tests.unit.test_fsw_dtn_bundle import CRC_OF, CRC_SIZE, FLAG_COMBINATIONS, mutate, unknown_block

ME, PEER, ONWARD = "cobot-2", "cobot-1", "homebase"
CONTACTS = {PEER, ONWARD}
QUOTA = 1_000_000
SMALL_QUOTA = 6_000  # a few bundles and reports, then refusals
STEP_MS = 7  # DTN time between two inputs: the short-lived seed expires during a campaign
TICK_EVERY = 50  # inputs between two ticks
SQLITE_MAX = 2**63 - 1  # SQLite's INTEGER is signed 64-bit
ALL_REPORTS = BundleFlag.REPORT_RECEPTION | BundleFlag.REPORT_FORWARDING | BundleFlag.REPORT_DELIVERY | BundleFlag.REPORT_DELETION
SOURCE = endpoint(PEER, "science")
CREATED = CreationTimestamp(T0 - 60_000, 0)


def seed_bundles() -> list[Bundle]:
    """Valid bundles of every kind the agent handles; several have blocks without CRC, so that byte
    mutations get past the CRCs to the parsing and the rules."""
    open_ = CRCType.NONE
    no_clock = Bundle(make_bundle(SOURCE, endpoint("earth", "science"), b"", CreationTimestamp(0, 1), HOUR,
                                  crc_type=CRCType.CRC16).primary, (
        previous_node_block(endpoint(PEER), 2, open_),
        replace(bundle_age_block(1500, 3, open_), flags=BlockFlag.REPLICATE),  # in every fragment, as a clockless one needs
        hop_count_block(HopCount(9, 2), 4, open_),
        unknown_block(5, BlockFlag.DISCARD_IF_UNPROCESSABLE),
        payload_block(b"no clock aboard", open_)))
    protected = make_bundle(SOURCE, endpoint(ONWARD, "telemetry"), b"x", CreationTimestamp(T0 - 1, 3), HOUR,
                            report_to=endpoint(PEER), flags=ALL_REPORTS)
    bib_only = Bundle(replace(protected.primary, crc_type=open_), (
        CanonicalBlock(11, 2, b"\x00", crc_type=open_), replace(unknown_block(3, BlockFlag.REPORT_IF_UNPROCESSABLE), crc_type=open_),
        payload_block(b"protected by its BIB", open_)))
    return [
        make_bundle(SOURCE, endpoint(ONWARD, "science"), b"spectrum " * 8, CREATED, HOUR, report_to=endpoint(PEER), flags=ALL_REPORTS),
        make_bundle(SOURCE, endpoint(ME, "science"), b"for me", CreationTimestamp(T0 - 60_000, 1), HOUR, crc_type=CRCType.CRC16,
                    hop_limit=5, report_to=endpoint(ME), flags=BundleFlag.REPORT_DELIVERY),
        no_clock,
        bib_only,
        fragment(no_clock, len(encode_bundle(no_clock)) - 6)[1],
        make_bundle(SOURCE, endpoint(ONWARD, "science"), b"short-lived", CreationTimestamp(T0, 2), 5_000,
                    report_to=endpoint(PEER), flags=BundleFlag.REPORT_DELETION),
    ]


SEEDS = seed_bundles()
WIRES = [encode_bundle(b) for b in SEEDS]


# --- the agent and what it must do with each input ---------------------------------------------------

def kept_bundle(bundle: Bundle, now: int) -> Bundle | None:
    """The bundle as RFC 9171 5.6 leaves it at reception (its unknown blocks judged by their
    flags), or None when it is to be deleted: an unknown block says so, or its lifetime is over, or
    its hop limit."""
    kept = unknown_block_verdict(bundle).bundle
    if kept is None or expiry_reason(kept, now) is not None or hop_limit_exceeded(kept):
        return None
    return kept


@functools.lru_cache(maxsize=4)
def decoded(wire: bytes) -> Bundle | None:
    """The bundle, or None where it does not decode: for the checks of one input, decoded once."""
    try:
        return decode_bundle(wire)
    except BundleError:
        return None


class Harness:
    """An agent on a store in memory, fed input by input; after each one, what it counted, sent,
    delivered and stored is checked against what the input asks for."""

    def __init__(self, quota: int = QUOTA):
        self.sent: list[tuple[str, bytes]] = []
        self.delivered: list[Bundle] = []
        self.store = BundleStore(":memory:", quota)
        self.agent = Agent(ME, self.store, lambda peer, frame: self.sent.append((peer, frame)), self.delivered.append)
        self.now = T0
        self.outcomes: Counter[str] = Counter()
        self._checked: set[str] = set()  # stored bundles already decoded and compared

    def feed(self, label: str, frame: bytes) -> str:
        """One input from PEER; the outcome it had ("skipped" for a known defect of the agent)."""
        self.now += STEP_MS
        before, sent, delivered = asdict(self.agent.counters), len(self.sent), len(self.delivered)
        bundles = self.store.stats().bundles
        expected = self._expect(frame)
        try:
            self.agent.on_frame(PEER, frame, self.now)
        except Exception as exc:
            exc.add_note(f"{label}: escaped on_frame for {frame.hex()}")
            raise
        diff = Counter({k: v - before[k] for k, v in asdict(self.agent.counters).items() if v != before[k]})
        answers, deliveries = self.sent[sent:], self.delivered[delivered:]
        stats = self.store.stats()
        context = f"{label}: {frame.hex()} gave {dict(diff)}, sent {answers}"
        if expected == "malformed" or expected == "control":
            wanted = Counter(malformed=1) if expected == "malformed" else Counter()
            assert (diff, answers, deliveries, stats.bundles) == (wanted, [], [], bundles), context
            outcome = expected
        else:
            outcome = self._check_received(expected, diff, answers, deliveries, stats.bundles - bundles, context)
        assert stats.bytes <= stats.quota, context
        self.outcomes[outcome] += 1
        return outcome

    def _expect(self, frame: bytes):
        """"malformed", "control" (an acknowledgement, refusal or summary), or for a bundle that
        decodes, the bundle, its spray copies, and whether the store held it and had seen it."""
        try:
            kind, *body = decode_frame(frame)
        except FrameError:
            return "malformed"
        if kind == SUMMARY:
            return "malformed" if len(body[0]) % 8 else "control"
        if kind != BUNDLE:
            return "control"
        bundle = decoded(body[0])
        if bundle is None:
            return "malformed"
        key = bundle_key(bundle.id)
        return bundle, body[1], self.store.holds(key), self.store.seen(key)

    def _check_received(self, expected, diff, answers, deliveries, added, context) -> str:
        bundle, copies, held_it, seen_it = expected
        key = bundle_key(bundle.id)
        kept = kept_bundle(bundle, self.now)
        assert diff["received"] == 1 and diff["malformed"] == 0, context
        assert diff["created"] == diff["sent"] == diff["forwarded"] == diff["expired"] == 0, context
        assert len(answers) == 1 and answers[0][0] == PEER, context
        mine = [b for b in deliveries if b.id == bundle.id]
        happened = [name for name, yes in (("deleted", diff["deleted"] == 1), ("refused", diff["refused"] == 1),
                                           ("duplicate", diff["duplicates"] == 1), ("delivered", bool(mine)),
                                           ("stored", not held_it and self.store.holds(key))) if yes]
        assert len(happened) == 1, context
        (outcome,) = happened
        destination = bundle.primary.destination
        if kept is None:
            assert outcome == "deleted", context
        elif destination.scheme == "dtn" and destination.node == ME:
            # a bundle for this node is a duplicate once delivered; the agent does not look at what
            # it holds to forward, where a forged bundle of the same id may be (a different destination)
            assert outcome == ("duplicate" if seen_it else "delivered") or held_it and outcome == "duplicate", context
        elif held_it or seen_it:
            assert outcome == "duplicate", context
        else:
            assert outcome in ("stored", "refused"), context
        if outcome == "refused":
            assert decode_frame(answers[0][1]) == [REFUSE, key, ReasonCode.DEPLETED_STORAGE], context
            assert self.store.stats().bytes + len(encode_bundle(kept)) > self.store.quota, context
        else:
            assert decode_frame(answers[0][1]) == [ACK, key], context
        if outcome == "delivered":
            assert mine == [kept] and self.store.seen(key), context
        if outcome == "stored":
            assert self.store.data(key) == encode_bundle(kept) and self.store.entry(key).copies == max(copies, 1), context
        reports_delivered = sum(bool(b.primary.flags & BundleFlag.ADMIN_RECORD) for b in deliveries)
        assert added == (outcome == "stored") + diff["reports"] - reports_delivered, context  # each report stored or delivered
        assert diff["delivered"] == len(deliveries), context
        return outcome

    def check_store(self) -> None:
        """What the store says it holds is what it holds, within the quota, each bundle decoding to
        the bundle its key and destination say."""
        held, stats = self.store.held(), self.store.stats()
        assert stats.bundles == len(held) and stats.bytes == sum(h.size for h in held) <= stats.quota
        for h in held:
            if h.key in self._checked:
                continue
            data = self.store.data(h.key)
            bundle = decode_bundle(data)
            assert (len(data), bundle_key(bundle.id), bundle.primary.destination.uri) == (h.size, h.key, h.destination)
            assert encode_bundle(bundle) == data and h.copies >= 1
            self._checked.add(h.key)
        self._checked &= {h.key for h in held}

    def tick(self, ack_every: int = 2) -> None:
        """A tick with both contacts up: every frame it sends decodes; every `ack_every`th bundle
        sent is acknowledged, and each acknowledgement counts as one forwarded."""
        self.check_store()
        self.agent.contacts = set(CONTACTS)
        sent = len(self.sent)
        try:
            self.agent.tick(self.now)
        except Exception as exc:
            exc.add_note(f"escaped tick at {self.now}, holding {self.store.held()}")
            raise
        acks = []
        for peer, frame in self.sent[sent:]:
            kind, *body = decode_frame(frame)
            assert kind in (BUNDLE, SUMMARY) and (peer in CONTACTS) is (kind == BUNDLE)
            if kind == BUNDLE:
                key = bundle_key(decode_bundle(body[0]).id)
                assert self.store.holds(key)
                acks.append((peer, key))
        forwarded, handed = self.agent.counters.forwarded, 0
        for peer, key in acks[::ack_every]:
            handed += self.store.holds(key)  # not when an acknowledgement from its destination released it already
            self.agent.on_frame(peer, encode_frame(ACK, key), self.now)
        assert self.agent.counters.forwarded == forwarded + handed
        self.check_store()

    def run(self, cases) -> None:
        for i, (label, frame) in enumerate(cases):
            self.feed(label, frame)
            if i % TICK_EVERY == TICK_EVERY - 1:
                self.tick()  # and a check of the whole store
        self.tick()

    def still_works(self) -> None:
        """A valid bundle for this node is delivered and acknowledged; one for the next hop is
        stored, acknowledged, sent on at the next tick and released once that hop acknowledges."""
        sequence = 10**6 + self.outcomes.total()
        for_me = make_bundle(SOURCE, endpoint(ME, "science"), b"after the fuzz", CreationTimestamp(self.now, sequence), HOUR)
        assert self.feed("valid, for me", frame_of(for_me)) == "delivered" and self.delivered[-1] == for_me
        onward = make_bundle(SOURCE, endpoint(ONWARD, "science"), b"after the fuzz", CreationTimestamp(self.now, sequence + 1), HOUR)
        key = bundle_key(onward.id)
        assert self.feed("valid, onward", frame_of(onward)) == "stored"
        self.now += 1_000_000  # past every retransmission time
        self.agent.contacts, self.agent.window[ONWARD] = {ONWARD}, 10**6  # and room for all it holds
        sent = len(self.sent)
        self.agent.tick(self.now)
        frames = [decode_frame(f) for p, f in self.sent[sent:] if p == ONWARD]
        assert key in [bundle_key(decode_bundle(f[1]).id) for f in frames if f[0] == BUNDLE]
        self.agent.on_frame(ONWARD, encode_frame(ACK, key), self.now)
        assert not self.store.holds(key) and self.store.seen(key)  # handed to its destination: released
        self.check_store()


def bundle_frame(wire: bytes, copies: int = 1) -> bytes:
    """A bundle frame of any bytes (`frame_of` takes a valid bundle)."""
    return encode_frame(BUNDLE, wire, copies)


# --- byte-level mutations --------------------------------------------------------------------------------

def flip_bits(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 3)):
        out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
    return bytes(out)


def insert_bytes(data: bytes, rng: random.Random) -> bytes:
    at = rng.randrange(len(data) + 1)
    return data[:at] + rng.randbytes(rng.randint(1, 8)) + data[at:]


def delete_bytes(data: bytes, rng: random.Random) -> bytes:
    at = rng.randrange(len(data))
    return data[:at] + data[at + rng.randint(1, 8):]


BYTE_MUTATIONS = (flip_bits, insert_bytes, delete_bytes, mutate)


def byte_cases(rng: random.Random, count: int):
    """Mutated bundles in valid frames, and mutated frames of valid bundles."""
    for i in range(count):
        seed = rng.randrange(len(WIRES))
        how = rng.choice(BYTE_MUTATIONS)
        if i % 4:
            yield f"bundle {seed} {how.__name__}", bundle_frame(how(WIRES[seed], rng))
        else:
            yield f"frame of bundle {seed} {how.__name__}", how(bundle_frame(WIRES[seed], rng.choice([0, 1, 4, 8])), rng)


def truncations():
    """Every truncation of a few bundles (in a valid frame) and of their frames: all malformed."""
    for seed in (0, 1, 2, 3):
        wire, frame = WIRES[seed], bundle_frame(WIRES[seed])
        for cut in range(len(wire)):
            yield f"bundle {seed} cut at {cut}", bundle_frame(wire[:cut])
        for cut in range(len(frame)):
            yield f"frame of bundle {seed} cut at {cut}", frame[:cut]


# --- CBOR-level mutations -------------------------------------------------------------------------------

VALUES = [0, 1, 2, 3, 7, 23, 24, 255, 256, 2**32, 2**63, 2**64 - 1, -1, -(2**64), True, False, b"", bytes(4), b"\x82\x01\x00",
          "", "//cobot-2/x", "none", [], [0], [1, 0], [2, [1, 2]], [7, 0, 2], [[[[[]]]]], list(range(30))]
RAW_ITEMS = [bytes.fromhex(h) for h in (
    "5bffffffffffffffff", "5b7fffffffffffffff", "7bffffffffffffffff", "9bffffffffffffffff", "9a00010000", "5a0001000000",
    "1bffffffffffffffff", "3bffffffffffffffff", "5f4101ff", "7f6161ff", "9f0102ff", "9f01", "9f", "ff", "a0", "a10102",
    "c11a514b67b0", "d9d9f7", "f6", "f7", "f97e00", "fb3ff199999999999a", "1c", "3d", "1817", "9800", "62c328", "",
)] + [b"\x81" * n + b"\x00" for n in (15, 16, 17, 200)] + [b"\x9f" * n + b"\xff" * n for n in (15, 16, 17)] + [b"\x9f" * 5000]
EIDS = [[1, 0], [1, "//cobot-2/"], [1, "//earth/x"], [1, "//a/b"], [1, "//x"], [1, "none"], [1, "//cobot-2/\u00e9"], [1, False],
        [1, 1], [1, b"//cobot-2/"], [2, [1, 2]], [2, [0, 0]], [2, [2**64 - 1, 2**64 - 1]], [2, [1]], [2, [1, 2, 3]], [2, [-1, 0]],
        [2, "1.2"], [3, 0], [0, 0], [2**64 - 1, 0], [True, 0], [1], [1, 0, 0], [], 0, "dtn:none", [[1, 0]]]
UNKNOWN_TYPES = [2, 3, 4, 5, 8, 9, 11, 12, 192, 255, 2**64 - 1]
EXTRA_FLAGS = [0x08, 0x20, 0x40, 0x80, 0xFF, 2**64 - 1]
CRC_TYPES = [0, 1, 2, 3, 2**64 - 1, -1, True]


def enc(value) -> bytes:
    return cbor.encode(value)


def blocks_of(wire: bytes) -> list[list[bytes]]:
    """A bundle's blocks as the encoded items of each: mutated one item at a time, the rest stays."""
    blocks, _ = cbor.decode_array_items(wire)
    return [[wire[s:e] for _, s, e in cbor.decode_array_items(wire, start)[0]] for _, start, _ in blocks]


def array_head(count: int) -> bytes:
    return cbor.encode([0] * count)[:cbor.head_size(count)]


def block_wire(fields: list[bytes], crc_index: int, head: bytes | None = None) -> bytes:
    """A block of encoded items, with a CRC that matches (RFC 9171 4.2.1) when its CRC-type item
    asks for one and it ends in a byte string of that CRC's size; `head`: another array head
    (b"\\x9f": indefinite length, ended by a break)."""
    indefinite = head == b"\x9f"
    head = array_head(len(fields)) if head is None else head
    tail = b"\xff" if indefinite else b""
    try:
        crc_type = cbor.decode(fields[crc_index])
    except (cbor.CBORError, IndexError):
        crc_type = None
    if type(crc_type) is not int or crc_type not in (CRCType.CRC16, CRCType.CRC32):
        return head + b"".join(fields) + tail
    size = CRC_SIZE[CRCType(crc_type)]
    crc_head = enc(bytes(size))[:1]
    if len(fields[-1]) != size + 1 or fields[-1][:1] != crc_head:
        return head + b"".join(fields) + tail
    body = head + b"".join(fields[:-1]) + crc_head
    crc = CRC_OF[CRCType(crc_type)](body + bytes(size) + tail)
    return body + crc.to_bytes(size, "big") + tail


def crc_at(index: int) -> int:
    return 2 if index == 0 else 3


def with_crc_field(fields: list[bytes], at: int, rng: random.Random) -> None:
    """The CRC type set to another value, and often the CRC item made to go with it."""
    code = rng.choice(CRC_TYPES)
    fields[at] = enc(code)
    if rng.random() < 0.7:
        has_crc = len(fields) > at + 2
        if has_crc:
            del fields[-1]
        if type(code) is int and code in (1, 2):
            fields.append(enc(bytes(CRC_SIZE[CRCType(code)])))


def new_block(blocks: list[list[bytes]], rng: random.Random) -> list[bytes]:
    """An unknown block (or a BPSec one), with a flag combination of the RFC's or other bits."""
    number = rng.choice([2, 3, 6, 50, 2**64 - 1, 0, 1]) if rng.random() < 0.3 else 100 + len(blocks)
    flags = rng.choice(FLAG_COMBINATIONS) if rng.random() < 0.8 else rng.choice(EXTRA_FLAGS)
    crc = rng.choice([CRCType.NONE, CRCType.CRC16, CRCType.CRC32])
    fields = [enc(rng.choice(UNKNOWN_TYPES)), enc(number), enc(int(flags)), enc(crc), enc(rng.randbytes(rng.randint(0, 6)))]
    return fields + ([enc(bytes(CRC_SIZE[crc]))] if crc else [])


def cbor_mutation(blocks: list[list[bytes]], rng: random.Random) -> tuple[str, list[list[bytes]], dict[int, bytes]]:
    """One CBOR-level mutation: its name, the blocks, and array heads other than the shortest."""
    blocks = [list(b) for b in blocks]
    heads: dict[int, bytes] = {}
    b = rng.randrange(len(blocks))
    fields = blocks[b]
    how = rng.choice(["value", "raw", "eid", "length", "crc", "unknown", "unknown", "blocks", "head", "data"])
    if how == "value":
        fields[rng.randrange(len(fields))] = enc(rng.choice(VALUES))
    elif how == "raw":
        fields[rng.randrange(len(fields))] = rng.choice(RAW_ITEMS)
    elif how == "eid" and len(blocks[0]) > 3:  # the primary block's destination, source or report-to (if it has them still)
        blocks[0][rng.choice(range(3, min(6, len(blocks[0]))))] = enc(rng.choice(EIDS))
    elif how == "length":  # a field more or less than the array should have
        if rng.random() < 0.5 and len(fields) > 1:
            del fields[rng.randrange(len(fields))]
        else:
            fields.insert(rng.randrange(len(fields) + 1), enc(rng.choice(VALUES)))
    elif how == "crc":
        with_crc_field(fields, crc_at(b), rng)
    elif how == "unknown":
        blocks.insert(rng.randrange(1, len(blocks) + 1) if rng.random() < 0.2 else len(blocks) - 1, new_block(blocks, rng))
    elif how == "blocks":
        i, j = rng.randrange(len(blocks)), rng.randrange(len(blocks))
        choice = rng.randrange(3)
        if choice == 0 and len(blocks) > 1:
            del blocks[i]
        elif choice == 1:
            blocks.insert(j, list(blocks[i]))
        else:
            blocks[i], blocks[j] = blocks[j], blocks[i]
    elif how == "head":  # indefinite (valid), or a count that lies, or a huge one
        heads[b] = rng.choice([b"\x9f", b"\x9f", bytes([0x80 + len(fields) + 1]), bytes([0x80 + len(fields) - 1]),
                               bytes.fromhex("9bffffffffffffffff"), b"\x98" + bytes([len(fields)])])
    else:  # a block's data: CBOR in a byte string, which the extension blocks' parsers read
        c = rng.randrange(1, len(blocks)) if len(blocks) > 1 else 0
        if len(blocks[c]) > 4:
            blocks[c][4] = enc(rng.choice(RAW_ITEMS) if rng.random() < 0.5 else enc(rng.choice(VALUES + EIDS)))
    return how, blocks, heads


def assemble(blocks: list[list[bytes]], heads: dict[int, bytes], rng: random.Random) -> bytes:
    """The bundle of these blocks, CRCs made to match; now and then framed wrongly."""
    encoded = [block_wire(fields, crc_at(i), heads.get(i)) for i, fields in enumerate(blocks)]
    wire = cbor.encode_indefinite_array(encoded)
    odd = rng.random()
    if odd < 0.04:
        return b"\xd9\xd9\xf7" + wire  # the self-described CBOR tag: valid
    if odd < 0.06:
        return array_head(len(encoded)) + b"".join(encoded)  # definite length: not a bundle
    if odd < 0.07:
        return wire[:-1]  # no break
    if odd < 0.08:
        return wire + rng.choice([b"\x00", b"\xff", wire])  # trailing bytes
    return wire


def cbor_cases(rng: random.Random, count: int):
    """CBOR-level mutations, one or two on a seed, the CRCs made to match so that the rules are reached."""
    parsed = [blocks_of(w) for w in WIRES]
    for i in range(count):
        seed = rng.randrange(len(parsed))
        blocks, heads, names = [list(b) for b in parsed[seed]], {}, []
        blocks[0][6] = enc([SEEDS[seed].primary.creation.time, 1000 + i])  # a bundle of its own, not a duplicate
        for _ in range(rng.choice([1, 1, 2])):
            how, blocks, more = cbor_mutation(blocks, rng)
            heads.update(more)
            names.append(how)
        yield f"bundle {seed} {'+'.join(names)}", bundle_frame(assemble(blocks, heads, rng), rng.choice([1, 1, 0, 8, MAX_COPIES]))


UNASSIGNED_FLAGS = 0x08 | 0x20 | 0x40 | 0x80 | 1 << 63  # which a node ignores


def unknown_block_cases():
    """Every combination of the block processing flags, with and without unassigned bits, on the
    seeds' own unknown blocks (a BPSec integrity block among them) and on one of another type
    before the payload, each bundle of its own id; and whether RFC 9171 5.6 deletes it: an unknown
    block flagged so, or the discarding of the integrity block that stands for the primary
    block's CRC (4.3.1)."""
    sequence = itertools.count(5000)
    delete, discard = BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE, BlockFlag.DISCARD_IF_UNPROCESSABLE
    for seed, bundle in enumerate(SEEDS):
        if bundle.primary.lifetime < HOUR:
            continue  # it would expire while the cases go on
        primary, blocks = bundle.primary, bundle.blocks
        for flags in FLAG_COMBINATIONS + [f | UNASSIGNED_FLAGS for f in FLAG_COMBINATIONS]:
            variants = [(f"its block {b.number}", blocks[:i] + (replace(b, flags=flags),) + blocks[i + 1:],
                         bool(flags & delete or b.type == 11 and flags & discard and primary.crc_type == CRCType.NONE))
                        for i, b in enumerate(blocks) if b.type not in KNOWN_BLOCK_TYPES]
            for block_type in (12, 2**64 - 1):
                block = CanonicalBlock(block_type, max(b.number for b in blocks) + 1, b"\x01\x02", flags, blocks[-1].crc_type)
                variants.append((f"a block of type {block_type}", (*blocks[:-1], block, blocks[-1]), bool(flags & delete)))
            for what, mutated, deleted in variants:
                mine = replace(primary, creation=CreationTimestamp(primary.creation.time, next(sequence)))
                yield f"bundle {seed}, {what} flagged {int(flags):#x}", frame_of(Bundle(mine, mutated)), deleted


def expired_cases():
    """Bundles RFC 9171 deletes on receipt (5.5, 4.4.3), for this node or another, with each CRC
    type: lifetime over by the clock, or by the Bundle Age block without one; past the hop limit."""
    for node, crc_type, n in itertools.product((ME, ONWARD), CRCType, range(3)):
        options = dict(crc_type=crc_type or CRCType.CRC16, report_to=endpoint(PEER), flags=BundleFlag.REPORT_DELETION)
        destination, over = endpoint(node, "science"), HOUR + 1 + n
        yield "lifetime over", make_bundle(SOURCE, destination, b"late", CreationTimestamp(T0 - over, n), HOUR, **options)
        clocked = make_bundle(SOURCE, destination, b"old", CreationTimestamp(T0, n), HOUR, **options)
        yield "Bundle Age over", Bundle(replace(clocked.primary, creation=CreationTimestamp(0, n)),
                                        (bundle_age_block(over, 2, crc_type), clocked.blocks[-1]))
        yield "hop limit passed", make_bundle(SOURCE, destination, b"far", CREATED, HOUR, **options,
                                              extensions=[hop_count_block(HopCount(1 + n, 2 + n), 2, crc_type)])


# --- frames of the wrong shape ----------------------------------------------------------------------------

GOOD = WIRES[0]
WRONG_FRAMES = [b"", b"\x00", b"\xff", b"\x9f", bytes.fromhex("9bffffffffffffffff"), b"\x81" * 20 + b"\x01", b"\x9f" * 5000,
                enc(5), enc(b"x"), enc("frame"), enc([]), enc([0]), enc([5, GOOD, 1]), enc([-1, GOOD, 1]), enc([2**64 - 1]),
                enc([False, GOOD, 1]), enc([b"\x01", GOOD, 1]), enc([BUNDLE]), enc([BUNDLE, GOOD]), enc([BUNDLE, GOOD, 1, 1]),
                enc([BUNDLE, "text", 1]), enc([BUNDLE, GOOD, True]), enc([BUNDLE, GOOD, b"\x01"]), enc([BUNDLE, [GOOD], 1]),
                enc([BUNDLE, 1, GOOD]), enc([ACK]), enc([ACK, b"key"]), enc([ACK, 5]), enc([ACK, "k", 1]), enc([REFUSE, "k"]),
                enc([REFUSE, "k", "4"]), enc([REFUSE, "k", False]), enc([REFUSE, b"k", 4]), enc([SUMMARY]), enc([SUMMARY, "x"]),
                enc([SUMMARY, b"1234567"]), enc([SUMMARY, bytes(9)]), enc([SUMMARY, bytes(8), bytes(8)]),
                enc([BUNDLE, GOOD, 1]) + b"\x00", bytes.fromhex("a20102"), bytes.fromhex("c1") + enc([BUNDLE, GOOD, 1]),
                bytes.fromhex("84") + enc(BUNDLE) + enc(GOOD) + enc(1), enc([BUNDLE, GOOD, -1]), enc([BUNDLE, GOOD, -(2**64)]),
                enc([BUNDLE, GOOD, MAX_COPIES + 1]), enc([BUNDLE, GOOD, SQLITE_MAX])]  # copies beyond any spray
CONTROL_FRAMES = [enc([ACK, ""]), enc([ACK, "no such key"]), enc([ACK, "\u00e9" * 100]), enc([REFUSE, "k", 4]),
                  enc([REFUSE, "k", -(2**64)]), enc([SUMMARY, b""]), enc([SUMMARY, bytes(8 * 50)])]
BUNDLE_FRAMES = [enc([BUNDLE, GOOD, 0]), enc([BUNDLE, WIRES[2], MAX_COPIES]), enc([BUNDLE, WIRES[3], 1]),
                 b"\x9f" + enc(BUNDLE) + enc(WIRES[4]) + enc(1) + b"\xff"]  # an indefinite-length frame is CBOR all the same
BODIES = [GOOD, WIRES[1], b"", "", "key", 0, 1, 4, -1, 2**64 - 1, True, False, [], [GOOD], bytes(8), bytes(7)]


def frame_cases(rng: random.Random, count: int):
    """Random frames of plausible pieces: kinds known and unknown, bodies of every arity and type."""
    for _ in range(count):
        kind = rng.choice([BUNDLE, ACK, REFUSE, SUMMARY, 0, 5, -1, "1", b"\x01"])
        yield f"frame of kind {kind!r}", enc([kind, *rng.sample(BODIES, rng.choice([0, 1, 1, 2, 2, 3]))])


# --- the tests --------------------------------------------------------------------------------------------

def test_frames_of_the_wrong_shape_are_counted_malformed_and_go_unanswered():
    h = Harness()
    for frame in WRONG_FRAMES:
        assert h.feed("wrong frame", frame) == "malformed", frame.hex()
    for frame in CONTROL_FRAMES:
        assert h.feed("control frame", frame) == "control", frame.hex()
    for frame in BUNDLE_FRAMES:
        assert h.feed("bundle frame", frame) in ("stored", "duplicate"), frame.hex()
    h.run(frame_cases(random.Random(4), 600))
    assert h.agent.counters.malformed == h.outcomes["malformed"] >= len(WRONG_FRAMES) + 300
    assert h.outcomes["control"] > len(CONTROL_FRAMES) + 5
    h.still_works()


def test_every_truncation_is_malformed():
    h = Harness()
    cases = list(truncations())
    h.run(cases)
    assert h.outcomes == Counter(malformed=len(cases)) and h.agent.counters.malformed == len(cases) > 1000
    h.still_works()


@pytest.mark.parametrize("seed", [1, 2])
def test_byte_mutations(seed):
    h = Harness()
    h.run(byte_cases(random.Random(seed), 1200))
    c = h.agent.counters
    assert c.malformed == h.outcomes["malformed"] > 1000
    assert c.received == sum(h.outcomes[k] for k in ("deleted", "duplicate", "delivered", "stored"))
    assert h.outcomes["stored"] + h.outcomes["delivered"] >= 5  # some mutations get past the decoder
    h.still_works()


@pytest.mark.parametrize("seed, quota", [(9171, QUOTA), (8949, QUOTA), (55799, SMALL_QUOTA)])
def test_cbor_mutations(seed, quota):
    h = Harness(quota)
    h.run(cbor_cases(random.Random(seed), 1200))
    o = h.outcomes
    assert o["malformed"] > 600 and o["deleted"] > 50 and o["stored"] + o["delivered"] + o["refused"] > 150, o
    assert o["skipped"] < 30, o  # inputs that reach a known defect of the agent
    assert (o["refused"] > 0) is (quota == SMALL_QUOTA), o
    assert h.agent.counters.expired > 0  # the short-lived seed's copies ran out while held
    if quota == SMALL_QUOTA:
        for held in h.store.held():  # make room for the bundle that follows the fuzz
            h.store.release(held.key)
    h.still_works()


def test_what_rfc_9171_deletes_is_deleted_and_acknowledged():
    h = Harness()
    cases = list(unknown_block_cases())
    for i, (label, frame, deleted) in enumerate(cases):
        assert (h.feed(label, frame) == "deleted") is deleted, label
        if i % TICK_EVERY == 0:
            h.tick()
    for label, bundle in expired_cases():
        assert h.feed(label, frame_of(bundle)) == "deleted", label
    assert h.outcomes["malformed"] == 0 and h.outcomes["deleted"] > 250 and h.outcomes["stored"] > 150, h.outcomes
    h.still_works()


# --- inputs the fuzz found that crashed the agent once ----------------------------------------------

def _lifetime_past_sqlite(destination: str) -> bytes:
    return frame_of(make_bundle(SOURCE, endpoint(destination, "science"), b"x", CREATED, 2**64 - 1))


@pytest.mark.parametrize("frame, outcomes", [
    pytest.param(enc([[BUNDLE], GOOD, 1]), {"malformed"}, id="array-kind"),  # a dict look-up of a list: TypeError
    pytest.param(enc([True, GOOD, 1]), {"malformed"}, id="true-kind"),  # true == 1 == BUNDLE
    pytest.param(bundle_frame(GOOD, 2**63), {"malformed"}, id="copies-past-sqlite"),  # OverflowError in store.add
    pytest.param(_lifetime_past_sqlite(ONWARD), {"stored"}, id="stored-lifetime-past-sqlite"),  # expiry past SQLite's integers
    pytest.param(_lifetime_past_sqlite(ME), {"delivered"}, id="delivered-lifetime-past-sqlite"),  # the same in store.remember
])
def test_inputs_that_once_crashed_the_agent_are_counted_and_handled(frame, outcomes):
    assert Harness().feed("regression", frame) in outcomes
