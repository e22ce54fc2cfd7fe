"""Injected radio-link faults: the fault table of `ctl/faults`, its wire form and its wording.

Pure logic, shared by `shapeshifter fault`, the homebase that keeps the table and the radio
layers that apply it. A radio node is its MAVLink system id: Cobot K is K (1..MAX_COBOT_ID), the
homebase is 200, and 0 means "every node".

Wire form (dialect SS_LINK_FAULT, SS_FAULT_KIND): the table is one datagram holding one
SS_LINK_FAULT frame per fault, in table order; the empty datagram is the empty table. A
partition is the one fault that takes several frames: one per member node, all with the
partition's `fault_id`, `node_a` the member, `value1` its group number (1, 2, ...), `node_b`
and `value2` 0. A link is cut by a partition when its two ends are in different groups of that
same partition; a node the partition does not list is in group 0 (cut off from every group).
Every other kind takes one frame: `node_a`/`node_b` 0/0 every link, N/0 every link of node N,
A/B the one link A-B (either direction). `until_usec` is the simulation time the fault ends
(0: until cleared); a fault whose `until_usec` has passed no longer applies, whether or not
it has been removed from the table yet.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from typing import Iterable, Iterator, Mapping

from fsw.core.keys import HOMEBASE_NODE, HOMEBASE_SYSID, MAX_COBOT_ID, is_cobot, radio_node_name, sysid_of_cobot_node
from fsw.core.mavlink import Codec, MAVLinkMessage, mav

ALL_NODES = 0
MAX_FAULT_ID = 0xFFFF  # fault_id is a uint16_t; 0 is never used

LOSS = mav.SS_FAULT_LOSS
LATENCY = mav.SS_FAULT_LATENCY
BANDWIDTH = mav.SS_FAULT_BANDWIDTH
PARTITION = mav.SS_FAULT_PARTITION
BLACKOUT = mav.SS_FAULT_BLACKOUT
CORRUPTION = mav.SS_FAULT_CORRUPTION
DUPLICATION = mav.SS_FAULT_DUPLICATION

# The names a user types (CLI subcommands, the `fault:` of a scenario step) ...
KIND_BY_NAME = {"loss": LOSS, "latency": LATENCY, "bandwidth": BANDWIDTH, "partition": PARTITION,
                "blackout": BLACKOUT, "corrupt": CORRUPTION, "duplicate": DUPLICATION}
# ... the names of their values (value1, value2; CLI argument names, scenario keys) ...
VALUE_NAMES = {"loss": ("percent",), "latency": ("ms", "jitter"), "bandwidth": ("bits_per_s",),
               "corrupt": ("ber",), "duplicate": ("percent",), "partition": (), "blackout": ()}
# ... and the kinds that act on a link, a node's links or every link.
SCOPED = ("loss", "latency", "bandwidth", "corrupt", "duplicate")

Group = tuple[int, ...]


class FaultError(ValueError):
    """A fault, a node name or a table is invalid; the message names the problem."""


# --- node names ----------------------------------------------------------------------------------

def parse_node(text: str) -> int:
    """`cobot-3` or `3` -> 3, `homebase` -> 200, `all` -> 0."""
    name = text.strip()
    if name == "all":
        return ALL_NODES
    if name == HOMEBASE_NODE:
        return HOMEBASE_SYSID
    cobot = sysid_of_cobot_node(name)
    if cobot is not None and is_cobot(cobot):
        return cobot
    if not (name.isdigit() and 1 <= int(name) <= HOMEBASE_SYSID):
        raise FaultError(f"unknown node {text!r}: use cobot-1..cobot-{MAX_COBOT_ID}, homebase, a system id or all")
    return int(name)


def node_name(node: int) -> str:
    if node == ALL_NODES:
        return "all"
    return radio_node_name(node)


def parse_link(text: str) -> tuple[int, int]:
    """`homebase-cobot-1`, `cobot-1-cobot-2`, `1-2` -> the two nodes (names contain '-', so
    the one split where both sides are single nodes wins)."""
    pairs = []
    for cut in (i for i, c in enumerate(text) if c == "-"):
        try:
            pairs.append((parse_node(text[:cut]), parse_node(text[cut + 1:])))
        except FaultError:
            continue
    links = [(a, b) for a, b in pairs if ALL_NODES not in (a, b)]
    if len(links) != 1:
        raise FaultError(f"bad link {text!r}: write NODE-NODE, e.g. homebase-cobot-1")
    return links[0]


def parse_group(text: str) -> Group:
    """`homebase,cobot-1` -> (200, 1): one group of a partition."""
    return tuple(parse_node(part) for part in text.split(",") if part.strip())


# --- one fault -----------------------------------------------------------------------------------

def _float32(value: float) -> float:
    """The wire carries float32: rounding on construction makes a fault equal to its round trip."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _within(what: str, value: float, low: float, high: float, unit: str = "") -> None:
    if not low <= value <= high:
        raise FaultError(f"{what} {value:g}{unit} outside {low:g}..{high:g}")


def _not_negative(what: str, value: float) -> None:
    if value < 0:
        raise FaultError(f"{what} {value:g} ms is negative")


def _check_scope(node_a: int, node_b: int) -> None:
    for node in (node_a, node_b):
        if not ALL_NODES <= node <= HOMEBASE_SYSID:
            raise FaultError(f"node {node} is not a radio node (cobots 1..{MAX_COBOT_ID}, homebase {HOMEBASE_SYSID})")
    if node_b != ALL_NODES and node_a in (ALL_NODES, node_b):
        raise FaultError(f"a link needs two different nodes, not {node_name(node_a)}-{node_name(node_b)}")


def _check_groups(groups: tuple[Group, ...]) -> None:
    if len(groups) < 2:
        raise FaultError("a partition needs at least two groups")
    seen: set[int] = set()
    for group in groups:
        if not group:
            raise FaultError("a partition group is empty")
        for node in group:
            if node == ALL_NODES:
                raise FaultError("'all' cannot be in a partition group")
            _check_scope(node, ALL_NODES)
            if node in seen:
                raise FaultError(f"{node_name(node)} is in two partition groups")
            seen.add(node)


def _check_values(kind: int, node_a: int, value1: float, value2: float) -> None:
    if kind == LOSS:
        _within("loss", value1, 0, 100, "%")
    elif kind == DUPLICATION:
        _within("duplication", value1, 0, 100, "%")
    elif kind == CORRUPTION:
        _within("bit error rate", value1, 0, 1)
    elif kind == LATENCY:
        _not_negative("latency", value1)
        _not_negative("jitter", value2)
    elif kind == BANDWIDTH and not value1 > 0:
        raise FaultError(f"bandwidth {value1:g} bit/s must be > 0")
    elif kind == BLACKOUT and node_a == ALL_NODES:
        raise FaultError("a blackout needs one node, not all")


@dataclass(frozen=True)
class Fault:
    """One injected fault, as one table entry (a partition carries its `groups` instead of nodes)."""

    kind: int
    node_a: int = ALL_NODES
    node_b: int = ALL_NODES
    value1: float = 0.0
    value2: float = 0.0
    until_usec: int = 0
    groups: tuple[Group, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KIND_BY_NAME.values():
            raise FaultError(f"unknown fault kind {self.kind}")
        if not (math.isfinite(self.value1) and math.isfinite(self.value2)):
            raise FaultError(f"values {self.value1:g}, {self.value2:g} must be finite numbers")
        if not 0 <= self.until_usec < 2 ** 64:
            raise FaultError(f"end time {self.until_usec} us outside the uint64 range")
        object.__setattr__(self, "value1", _float32(self.value1))
        object.__setattr__(self, "value2", _float32(self.value2))
        if self.kind == PARTITION:
            _check_groups(self.groups)
            if (self.node_a, self.node_b) != (ALL_NODES, ALL_NODES):
                raise FaultError("a partition takes groups, not nodes")
        elif self.groups:
            raise FaultError("only a partition has groups")
        _check_scope(self.node_a, self.node_b)
        if self.kind == BLACKOUT and self.node_b != ALL_NODES:
            raise FaultError("a blackout is of one node, not of a link")
        _check_values(self.kind, self.node_a, self.value1, self.value2)


def _scope(link: str | None, node: str | None) -> tuple[int, int]:
    if link is not None:
        return parse_link(link)
    return (ALL_NODES if node is None else parse_node(node)), ALL_NODES


def fault_from(name: str, values: Mapping[str, float], *, link: str | None = None, node: str | None = None,
               groups: Iterable[str] = ()) -> Fault:
    """The fault a user described: kind name, values by name, `link` or `node` (a node name,
    `all` for every link), partition groups as comma lists."""
    if name not in KIND_BY_NAME:
        raise FaultError(f"unknown fault {name!r}: use one of {', '.join(KIND_BY_NAME)}")
    if name in SCOPED and (link is None) == (node is None):
        raise FaultError(f"{name} needs exactly one of link or node (node may be all)")
    given = [float(values.get(key, 0.0)) for key in VALUE_NAMES[name]]
    value1, value2 = (given + [0.0, 0.0])[:2]
    node_a, node_b = _scope(link, node)
    return Fault(KIND_BY_NAME[name], node_a, node_b, value1, value2, groups=tuple(parse_group(g) for g in groups))


def timed(fault: Fault, duration_s: float, now_usec: int) -> Fault:
    """The fault ending `duration_s` simulation seconds after `now_usec` (0: until cleared)."""
    if duration_s == 0:
        return replace(fault, until_usec=0)
    return replace(fault, until_usec=now_usec + round(duration_s * 1e6))


def _scope_text(fault: Fault) -> str:
    if fault.node_a == ALL_NODES:
        return "every link"
    if fault.node_b == ALL_NODES:
        return f"every link of {node_name(fault.node_a)}"
    return f"{node_name(fault.node_a)}-{node_name(fault.node_b)}"


def _what_text(fault: Fault) -> str:
    if fault.kind == PARTITION:
        return "partition " + " | ".join(",".join(node_name(n) for n in group) for group in fault.groups)
    if fault.kind == BLACKOUT:
        return f"blackout of {node_name(fault.node_a)}"
    scope = _scope_text(fault)
    if fault.kind == LOSS:
        return f"{fault.value1:g}% loss on {scope}"
    if fault.kind == LATENCY:
        jitter = f" ±{fault.value2:g} ms" if fault.value2 else ""
        return f"{fault.value1:g} ms{jitter} latency on {scope}"
    if fault.kind == BANDWIDTH:
        return f"{fault.value1:g} bit/s bandwidth on {scope}"
    if fault.kind == CORRUPTION:
        return f"bit error rate {fault.value1:g} on {scope}"
    return f"{fault.value1:g}% duplication on {scope}"


def describe(fault: Fault) -> str:
    """One line for people: "30% loss on homebase-cobot-1 until t=42.0 s"."""
    until = f"until t={fault.until_usec / 1e6:.1f} s" if fault.until_usec else "until cleared"
    return f"{_what_text(fault)} {until}"


# --- the table -----------------------------------------------------------------------------------

class FaultTable:
    """The active faults by id, in the order they were added."""

    def __init__(self, entries: Iterable[tuple[int, Fault]] = ()):
        self._faults: dict[int, Fault] = {}
        for fault_id, fault in entries:
            self.insert(fault_id, fault)

    def __iter__(self) -> Iterator[tuple[int, Fault]]:
        return iter(list(self._faults.items()))

    def __len__(self) -> int:
        return len(self._faults)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FaultTable) and list(self) == list(other)

    def __getitem__(self, fault_id: int) -> Fault:
        return self._faults[fault_id]

    def insert(self, fault_id: int, fault: Fault) -> None:
        """Put a fault under a given id (a decoded table); a used id is an error."""
        if not 1 <= fault_id <= MAX_FAULT_ID:
            raise FaultError(f"fault id {fault_id} outside 1..{MAX_FAULT_ID}")
        if fault_id in self._faults:
            raise FaultError(f"duplicate fault id {fault_id}")
        self._faults[fault_id] = fault

    def add(self, fault: Fault) -> int:
        """Add a fault under a new id (one above the highest, so ids are not soon reused)."""
        fault_id = max(self._faults, default=0) + 1
        if fault_id > MAX_FAULT_ID:
            fault_id = next((i for i in range(1, MAX_FAULT_ID + 1) if i not in self._faults), 0)
        if not fault_id:
            raise FaultError(f"the fault table is full ({MAX_FAULT_ID} faults)")
        self._faults[fault_id] = fault
        return fault_id

    def clear(self, fault_id: int | None = None) -> list[int]:
        """Remove one fault, or every fault with None; the ids removed."""
        if fault_id is None:
            removed = list(self._faults)
            self._faults.clear()
            return removed
        if fault_id not in self._faults:
            active = ", ".join(f"#{i}" for i in self._faults) or "none"
            raise FaultError(f"no fault #{fault_id} (active: {active})")
        del self._faults[fault_id]
        return [fault_id]

    def expire(self, now_usec: int) -> list[int]:
        """Remove the faults whose end time has come; the ids removed."""
        ended = [i for i, f in self._faults.items() if f.until_usec and f.until_usec <= now_usec]
        for fault_id in ended:
            del self._faults[fault_id]
        return ended

    def lines(self) -> list[str]:
        """"#3 30% loss on ..." per fault, for `shapeshifter fault list`."""
        return [f"#{fault_id} {describe(fault)}" for fault_id, fault in self]


# --- wire form -----------------------------------------------------------------------------------

def _frames(codec: Codec, fault_id: int, fault: Fault) -> list[MAVLinkMessage]:
    encode = codec.mav.ss_link_fault_encode
    if fault.kind != PARTITION:
        return [encode(fault_id, fault.kind, fault.node_a, fault.node_b, fault.value1, fault.value2, fault.until_usec)]
    return [encode(fault_id, PARTITION, node, ALL_NODES, group_no, 0.0, fault.until_usec)
            for group_no, group in enumerate(fault.groups, start=1) for node in group]


def encode_table(codec: Codec, table: FaultTable) -> bytes:
    """The table as one datagram of SS_LINK_FAULT frames; b"" is the empty table."""
    return codec.encode_all(m for fault_id, fault in table for m in _frames(codec, fault_id, fault))


def _partition(fault_id: int, frames: list[MAVLinkMessage]) -> Fault:
    """One partition from its frames (one per member, `value1` the group number)."""
    if any(m.kind != PARTITION for m in frames) or len({m.until_usec for m in frames}) != 1:
        raise FaultError(f"duplicate fault id {fault_id}")
    numbers = sorted({m.value1 for m in frames})
    groups = tuple(tuple(m.node_a for m in frames if m.value1 == n) for n in numbers)
    return Fault(PARTITION, until_usec=frames[0].until_usec, groups=groups)


def _fault(fault_id: int, frames: list[MAVLinkMessage]) -> Fault:
    first = frames[0]
    if first.kind == PARTITION:
        return _partition(fault_id, frames)
    if len(frames) > 1:
        raise FaultError(f"duplicate fault id {fault_id}")
    return Fault(first.kind, first.node_a, first.node_b, first.value1, first.value2, first.until_usec)


def decode_table(msgs: Iterable[MAVLinkMessage]) -> FaultTable:
    """The table carried by the SS_LINK_FAULT frames among `msgs`; FaultError if it is invalid."""
    by_id: dict[int, list[MAVLinkMessage]] = {}
    for msg in msgs:
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_LINK_FAULT:
            by_id.setdefault(msg.fault_id, []).append(msg)
    return FaultTable((fault_id, _fault(fault_id, frames)) for fault_id, frames in by_id.items())
