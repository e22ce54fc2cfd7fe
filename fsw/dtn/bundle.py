"""BPv7 bundles (RFC 9171) as plain data: what the DTN agents store, forward and report on.

- Endpoint IDs (`EID`): `dtn:none`, `dtn://node/service` and `ipn:N.S`; the swarm's own endpoints
  are `dtn://cobot-K/<service>`, `dtn://homebase/<service>` and `dtn://earth/<service>`
  (`endpoint`, `parse_endpoint`).
- Blocks and bundles (`PrimaryBlock`, `CanonicalBlock`, `Bundle`, `make_bundle`): a `Bundle`
  is valid by construction, so every rule of RFC 9171 section 4 is checked in one place, whether
  the bundle was built here or decoded; `encode_bundle` and `decode_bundle` give and take the
  wire form, with CRC-16/X-25 or CRC-32C on every block (4.2.1), verified on receipt.
- Reception (5.5, 5.6): `unknown_block_verdict` says what a block this node cannot process asks
  for (delete, discard, report), `expiry_reason` and `hop_limit_exceeded` whether to delete;
  `forwarded` is the bundle as sent on (5.4 step 4).
- Fragmentation and reassembly (5.8, 5.9): `fragment`, `reassemble`.
- Status reports (6.1.1): `status_report`, `encode_status_report`, `decode_status_report`.

Times are DTN times and durations in milliseconds, always passed in: nothing here reads a clock
or does I/O. Every invalid input raises `BundleError`, whose message says what is wrong.

Where pyD3TN 0.15.2, the reference in the tests, departs from the RFC, this module follows the
RFC: REPORT_DELETION is 0x040000 (pyD3TN: 0x400000); the block flags 0x02, 0x04 and 0x10 mean
"report", "delete the bundle" and "discard the block" (pyD3TN reads them as "discard", "report"
and "delete"); a status report of a fragment carries the fragment's payload length (pyD3TN: the
total ADU length) and its times are DTN times in ms (pyD3TN: seconds).
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, replace
from enum import IntEnum, IntFlag
from typing import Iterable, NamedTuple

import fastcrc  # C CRCs: CRC-32C in pure Python costs some 250 us a kilobyte

from fsw.core.keys import EARTH_NODE, HOMEBASE_NODE, MAX_COBOT_ID, cobot_node, is_cobot, sysid_of_cobot_node
from fsw.dtn import cbor

VERSION = 7

_MAX_UINT = (1 << 64) - 1
_SELF_DESCRIBED = b"\xd9\xd9\xf7"  # CBOR tag 55799, which RFC 9171's CDDL allows in front of a bundle
_BPSEC_INTEGRITY = 11  # a BPSec Block Integrity Block (RFC 9172): not processed here


class BundleError(ValueError):
    """Bytes or values that are not a valid BPv7 bundle or part of one; the message says why."""


class CRCType(IntEnum):
    NONE = 0
    CRC16 = 1  # CRC-16/X-25
    CRC32 = 2  # CRC-32C (Castagnoli)


class BundleFlag(IntFlag):
    """Bundle processing control flags (RFC 9171 4.2.3); bits unknown here are kept, as it asks."""

    IS_FRAGMENT = 0x000001
    ADMIN_RECORD = 0x000002
    MUST_NOT_FRAGMENT = 0x000004
    ACK_REQUESTED = 0x000020
    STATUS_TIME = 0x000040  # status reports carry the time of each status
    REPORT_RECEPTION = 0x004000
    REPORT_FORWARDING = 0x010000
    REPORT_DELIVERY = 0x020000
    REPORT_DELETION = 0x040000


_REPORT_FLAGS = BundleFlag.REPORT_RECEPTION | BundleFlag.REPORT_FORWARDING | BundleFlag.REPORT_DELIVERY | BundleFlag.REPORT_DELETION


class BlockFlag(IntFlag):
    """Block processing control flags (RFC 9171 4.2.4): what a node that cannot process a block
    does with it, and whether fragments copy it."""

    REPLICATE = 0x01
    REPORT_IF_UNPROCESSABLE = 0x02
    DELETE_BUNDLE_IF_UNPROCESSABLE = 0x04
    DISCARD_IF_UNPROCESSABLE = 0x10


class BlockType(IntEnum):
    PAYLOAD = 1
    PREVIOUS_NODE = 6
    BUNDLE_AGE = 7
    HOP_COUNT = 10


KNOWN_BLOCK_TYPES = frozenset(BlockType)


class ReasonCode(IntEnum):
    """Status report reason codes (RFC 9171 6.1.1, table 1)."""

    NO_INFO = 0
    LIFETIME_EXPIRED = 1
    FORWARDED_UNIDIRECTIONAL = 2
    TRANSMISSION_CANCELED = 3
    DEPLETED_STORAGE = 4
    DESTINATION_UNAVAILABLE = 5
    NO_ROUTE = 6
    NO_TIMELY_CONTACT = 7
    BLOCK_UNINTELLIGIBLE = 8
    HOP_LIMIT_EXCEEDED = 9
    TRAFFIC_PARED = 10
    BLOCK_UNSUPPORTED = 11


class Status(IntEnum):
    """The four assertions of a status report, numbered by their place in it."""

    RECEIVED = 0
    FORWARDED = 1
    DELIVERED = 2
    DELETED = 3


_REPORT_FLAG = {
    Status.RECEIVED: BundleFlag.REPORT_RECEPTION,
    Status.FORWARDED: BundleFlag.REPORT_FORWARDING,
    Status.DELIVERED: BundleFlag.REPORT_DELIVERY,
    Status.DELETED: BundleFlag.REPORT_DELETION,
}


def _describe(value: object) -> str:
    """A value for an error message, short even when it is a whole payload."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _uint(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= _MAX_UINT:
        raise BundleError(f"{what}: an unsigned integer expected, got {_describe(value)}")
    return value


def _pair(value: object, what: str) -> tuple[int, int]:
    """Two unsigned integers in a CBOR array: creation timestamps, hop counts, ipn SSPs."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise BundleError(f"{what}: an array of two unsigned integers expected, got {_describe(value)}")
    return _uint(value[0], what), _uint(value[1], what)


def _crc_type(value: object, what: str) -> CRCType:
    code = _uint(value, f"{what} CRC type")
    try:
        return CRCType(code)
    except ValueError:
        raise BundleError(f"{what}: CRC type {code} is none of 0 (none), 1 (CRC-16) and 2 (CRC-32C)") from None


# --- CRCs (RFC 9171 4.2.1, 4.2.2) ----------------------------------------------------------------

def crc16_x25(data: bytes) -> int:
    return fastcrc.crc16.ibm_sdlc(data)


def crc32c(data: bytes) -> int:
    return fastcrc.crc32.iscsi(data)


_CRC = {CRCType.CRC16: (2, crc16_x25), CRCType.CRC32: (4, crc32c)}


def _with_crc(fields: list, crc_type: CRCType) -> bytes:
    """A block's CBOR with its CRC, computed over the block with the CRC's bytes set to zero."""
    if crc_type == CRCType.NONE:
        return cbor.encode(fields)
    size, crc = _CRC[crc_type]
    raw = cbor.encode([*fields, bytes(size)])  # definite length: the CRC's bytes end the block
    return raw[:-size] + crc(raw).to_bytes(size, "big")


def _check_crc(data: bytes, start: int, end: int, fields: list, crc_type: CRCType, what: str) -> None:
    """Verify the CRC of the block in data[start:end], whose last field it is; the block may be an
    indefinite-length array, whose break then follows the CRC."""
    if crc_type == CRCType.NONE:
        return
    size, crc = _CRC[crc_type]
    carried = fields[-1]
    if not isinstance(carried, bytes) or len(carried) != size:
        raise BundleError(f"{what}: its CRC must be a byte string of {size} bytes, got {_describe(carried)}")
    stop = end - 1 if cbor.is_indefinite_array(data, start) else end
    computed = crc(data[start:stop - size] + bytes(size) + data[stop:end])
    if computed != int.from_bytes(carried, "big"):
        raise BundleError(f"{what}: CRC mismatch, it carries 0x{carried.hex()}, its bytes give 0x{computed:0{2 * size}x}")


# --- endpoint IDs (RFC 9171 4.2.5) ---------------------------------------------------------------

_DTN_SCHEME, _IPN_SCHEME = 1, 2
_NULL_URI = "dtn:none"
# dtn-hier-part = "//" node-name "/" demux; node-name is a URI reg-name, demux any visible ASCII
_DTN_SSP = re.compile(r"//((?:[A-Za-z0-9\-._~!$&'()*+,;=]|%[0-9A-Fa-f]{2})+)/([\x21-\x7e]*)")
_IPN_SSP = re.compile(r"(0|[1-9][0-9]{0,19})\.(0|[1-9][0-9]{0,19})")  # 2**64 has 20 digits
_SSP_PATTERNS = {"dtn": _DTN_SSP, "ipn": _IPN_SSP}


def _split_eid(uri: str) -> tuple[str, str, str]:
    """Scheme, node and service of an endpoint ID; the null endpoint has neither node nor service."""
    if uri == _NULL_URI:
        return "dtn", "", ""
    scheme, _, ssp = uri.partition(":")
    pattern = _SSP_PATTERNS.get(scheme)
    if pattern is None:
        raise BundleError(f"EID {uri!r}: unknown scheme, dtn and ipn are known")
    match = pattern.fullmatch(ssp)
    if match is None:
        form = "dtn:none or dtn://node/service" if scheme == "dtn" else "ipn:node.service in decimal"
        raise BundleError(f"EID {uri!r}: not of the form {form}")
    if scheme == "ipn" and max(int(match[1]), int(match[2])) > _MAX_UINT:
        raise BundleError(f"EID {uri!r}: ipn numbers are 64-bit")
    return scheme, match[1], match[2]


@dataclass(frozen=True)
class EID:
    """An endpoint ID, held as its URI and checked on construction; a node's own endpoint (its
    node ID) is the one without service: dtn://node/ or ipn:N.0."""

    uri: str

    def __post_init__(self) -> None:
        _split_eid(self.uri)

    def __str__(self) -> str:
        return self.uri

    @property
    def scheme(self) -> str:
        return _split_eid(self.uri)[0]

    @property
    def node(self) -> str:
        return _split_eid(self.uri)[1]

    @property
    def service(self) -> str:
        return _split_eid(self.uri)[2]

    @property
    def is_null(self) -> bool:
        return self.uri == _NULL_URI

    @property
    def node_id(self) -> EID:
        scheme, node, _ = _split_eid(self.uri)
        if self.is_null:
            return self
        return EID(f"dtn://{node}/" if scheme == "dtn" else f"ipn:{node}.0")

    def to_cbor(self) -> list:
        scheme, node, service = _split_eid(self.uri)
        if self.is_null:
            return [_DTN_SCHEME, 0]
        if scheme == "dtn":
            return [_DTN_SCHEME, self.uri[len("dtn:"):]]
        return [_IPN_SCHEME, [int(node), int(service)]]

    @classmethod
    def from_cbor(cls, value: object) -> EID:
        if not isinstance(value, list) or len(value) != 2:
            raise BundleError(f"EID: an array of scheme code and SSP expected, got {_describe(value)}")
        scheme, ssp = _uint(value[0], "EID scheme code"), value[1]
        if scheme == _DTN_SCHEME:
            if ssp == 0 and not isinstance(ssp, bool):
                return cls(_NULL_URI)
            if not isinstance(ssp, str) or ssp == "none":  # dtn:none is sent as the integer 0
                raise BundleError(f"dtn EID: its SSP must be a text string or 0, got {_describe(ssp)}")
            return cls("dtn:" + ssp)
        if scheme == _IPN_SCHEME:
            node, service = _pair(ssp, "ipn EID")
            return cls(f"ipn:{node}.{service}")
        raise BundleError(f"EID scheme code {scheme}: only 1 (dtn) and 2 (ipn) are known")


NULL_EID = EID(_NULL_URI)


def _check_swarm_node(node: str) -> None:
    sysid = sysid_of_cobot_node(node)
    if node in (HOMEBASE_NODE, EARTH_NODE) or (sysid is not None and is_cobot(sysid) and cobot_node(sysid) == node):
        return
    raise BundleError(f"{node!r} is not a node of the swarm: cobot-1..cobot-{MAX_COBOT_ID}, {HOMEBASE_NODE} or {EARTH_NODE}")


def endpoint(node: str, service: str = "") -> EID:
    """dtn://<node>/<service> of a swarm node (cobot-K, homebase, earth); without a service, the
    node's own endpoint, where its status reports go."""
    _check_swarm_node(node)
    return EID(f"dtn://{node}/{service}")


def node_of(eid: EID | str) -> str:
    """The node an EID names, whichever its scheme ("ipn:N" for ipn:N.S, "" for dtn:none): what
    routing goes by, for a swarm node or any other."""
    eid = eid if isinstance(eid, EID) else EID(eid)
    if eid.is_null:
        return ""
    return eid.node if eid.scheme == "dtn" else f"ipn:{eid.node}"


def parse_endpoint(eid: EID | str) -> tuple[str, str]:
    """Node and service of a swarm endpoint; any other EID is refused."""
    eid = eid if isinstance(eid, EID) else EID(eid)
    if eid.scheme != "dtn" or eid.is_null:
        raise BundleError(f"{eid}: swarm endpoints are dtn://node/service")
    _check_swarm_node(eid.node)
    return eid.node, eid.service


# --- blocks and bundles (RFC 9171 4.1, 4.3, 4.4) ---------------------------------------------------

class CreationTimestamp(NamedTuple):
    time: int  # DTN time (ms since 2000-01-01 UTC); 0: the source has no clock
    sequence: int


class HopCount(NamedTuple):
    limit: int  # 1..255
    count: int


class BundleId(NamedTuple):
    """What identifies a bundle (RFC 9171 4.3.1): a dictionary key for duplicate detection."""

    source: EID
    creation: CreationTimestamp
    fragment_offset: int | None = None
    fragment_length: int | None = None  # a fragment's payload length

    @property
    def adu(self) -> BundleId:
        """The id of the whole bundle that a fragment is part of."""
        return BundleId(self.source, self.creation)


@dataclass(frozen=True)
class PrimaryBlock:
    """The immutable part of a bundle; version 7 always."""

    destination: EID
    source: EID
    report_to: EID
    creation: CreationTimestamp
    lifetime: int  # ms after the creation time
    flags: BundleFlag = BundleFlag(0)
    crc_type: CRCType = CRCType.CRC32
    fragment_offset: int | None = None  # present if and only if the IS_FRAGMENT flag is
    total_adu_length: int | None = None

    def __post_init__(self) -> None:
        for name in ("destination", "source", "report_to"):
            if not isinstance(getattr(self, name), EID):
                raise BundleError(f"{name}: an EID expected, got {_describe(getattr(self, name))}")
        object.__setattr__(self, "flags", BundleFlag(_uint(self.flags, "bundle processing flags")))
        object.__setattr__(self, "crc_type", _crc_type(self.crc_type, "primary block"))
        object.__setattr__(self, "creation", CreationTimestamp(*_pair(self.creation, "creation timestamp")))
        _uint(self.lifetime, "lifetime")
        fragment = (self.fragment_offset, self.total_adu_length)
        if self.flags & BundleFlag.IS_FRAGMENT:
            _uint(self.fragment_offset, "fragment offset")
            _uint(self.total_adu_length, "total ADU length")
        elif fragment != (None, None):
            raise BundleError("fragment offset and total ADU length go with the IS_FRAGMENT flag only")


@dataclass(frozen=True)
class CanonicalBlock:
    """A block after the primary one; `data` is its block-type-specific data."""

    type: int
    number: int
    data: bytes
    flags: BlockFlag = BlockFlag(0)
    crc_type: CRCType = CRCType.CRC32

    def __post_init__(self) -> None:
        _uint(self.type, "block type")
        _uint(self.number, "block number")
        if not isinstance(self.data, bytes):
            raise BundleError(f"block {self.number}: its data must be bytes, got {type(self.data).__name__}")
        object.__setattr__(self, "flags", BlockFlag(_uint(self.flags, f"block {self.number} flags")))
        object.__setattr__(self, "crc_type", _crc_type(self.crc_type, f"block {self.number}"))


def payload_block(data: bytes, crc_type: CRCType = CRCType.CRC32) -> CanonicalBlock:
    return CanonicalBlock(BlockType.PAYLOAD, 1, data, crc_type=crc_type)


def previous_node_block(node_id: EID, number: int, crc_type: CRCType = CRCType.CRC32) -> CanonicalBlock:
    return CanonicalBlock(BlockType.PREVIOUS_NODE, number, cbor.encode(node_id.to_cbor()), crc_type=crc_type)


def bundle_age_block(age_ms: int, number: int, crc_type: CRCType = CRCType.CRC32) -> CanonicalBlock:
    return CanonicalBlock(BlockType.BUNDLE_AGE, number, cbor.encode(age_ms), crc_type=crc_type)


def hop_count_block(hop_count: HopCount, number: int, crc_type: CRCType = CRCType.CRC32) -> CanonicalBlock:
    return CanonicalBlock(BlockType.HOP_COUNT, number, cbor.encode(hop_count), crc_type=crc_type)


def _block_value(block: CanonicalBlock) -> cbor.Value:
    try:
        return cbor.decode(block.data)
    except cbor.CBORError as exc:
        raise BundleError(f"block {block.number} ({BlockType(block.type).name}): {exc}") from None


def _parse_previous_node(block: CanonicalBlock) -> EID:
    return EID.from_cbor(_block_value(block))


def _parse_bundle_age(block: CanonicalBlock) -> int:
    return _uint(_block_value(block), "bundle age")


def _parse_hop_count(block: CanonicalBlock) -> HopCount:
    hops = HopCount(*_pair(_block_value(block), "hop count"))
    if not 1 <= hops.limit <= 255:
        raise BundleError(f"hop limit {hops.limit}: it must be 1 to 255 (RFC 9171 4.4.3)")
    return hops


_PARSERS = {BlockType.PREVIOUS_NODE: _parse_previous_node, BlockType.BUNDLE_AGE: _parse_bundle_age, BlockType.HOP_COUNT: _parse_hop_count}


@dataclass(frozen=True)
class Bundle:
    """A primary block and the canonical blocks in their order, the payload block last; the rules of
    RFC 9171 section 4 are checked on construction."""

    primary: PrimaryBlock
    blocks: tuple[CanonicalBlock, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "blocks", tuple(self.blocks))
        _validate(self)

    @property
    def payload(self) -> bytes:
        return self.blocks[-1].data

    @property
    def id(self) -> BundleId:
        p = self.primary
        length = len(self.payload) if p.flags & BundleFlag.IS_FRAGMENT else None
        return BundleId(p.source, p.creation, p.fragment_offset, length)

    def block(self, block_type: int) -> CanonicalBlock | None:
        return next((b for b in self.blocks if b.type == block_type), None)

    def _extension(self, block_type: BlockType):
        block = self.block(block_type)
        return None if block is None else _PARSERS[block_type](block)

    @property
    def previous_node(self) -> EID | None:
        return self._extension(BlockType.PREVIOUS_NODE)

    @property
    def age(self) -> int | None:
        """The Bundle Age block's value (ms), if the bundle has one."""
        return self._extension(BlockType.BUNDLE_AGE)

    @property
    def hop_count(self) -> HopCount | None:
        return self._extension(BlockType.HOP_COUNT)


def _validate(bundle: Bundle) -> None:
    p, blocks = bundle.primary, bundle.blocks
    if not blocks or blocks[-1].type != BlockType.PAYLOAD or blocks[-1].number != 1:
        raise BundleError("the last block must be the payload block, number 1 (RFC 9171 4.1)")
    numbers = [b.number for b in blocks]
    if 0 in numbers or len(set(numbers)) != len(numbers):
        raise BundleError(f"block numbers {numbers}: they must be unique, and 0 is the primary block's")
    types = Counter(b.type for b in blocks)
    if types[BlockType.PAYLOAD] != 1:
        raise BundleError("a bundle has exactly one payload block")
    for block_type in _PARSERS:
        if types[block_type] > 1:
            raise BundleError(f"a bundle has at most one {block_type.name} block (RFC 9171 4.4)")
    if p.creation.time == 0 and not types[BlockType.BUNDLE_AGE]:
        raise BundleError("creation time 0 (no clock): a BUNDLE_AGE block is required (RFC 9171 4.4.2)")
    if p.crc_type == CRCType.NONE and not types[_BPSEC_INTEGRITY]:
        raise BundleError("the primary block needs a CRC unless a BPSec integrity block protects it (RFC 9171 4.3.1)")
    silent = p.flags & BundleFlag.ADMIN_RECORD or p.source.is_null
    if silent and (p.flags & _REPORT_FLAGS or any(b.flags & BlockFlag.REPORT_IF_UNPROCESSABLE for b in blocks)):
        raise BundleError("an administrative record or an anonymous bundle asks for no status report (RFC 9171 4.2.3, 4.2.4)")
    if p.source.is_null and not p.flags & BundleFlag.MUST_NOT_FRAGMENT:
        raise BundleError("an anonymous bundle must carry MUST_NOT_FRAGMENT (RFC 9171 4.2.3)")
    if p.flags & BundleFlag.IS_FRAGMENT and p.fragment_offset + len(bundle.payload) > p.total_adu_length:
        raise BundleError(f"fragment at {p.fragment_offset} of {len(bundle.payload)} bytes ends past the ADU's {p.total_adu_length}")
    for block in blocks:
        parse = _PARSERS.get(block.type)
        if parse is not None:
            parse(block)


def _next_number(blocks: Iterable[CanonicalBlock]) -> int:
    """A new block's number: one past the highest, or the lowest one free when that is past 64 bits."""
    numbers = {b.number for b in blocks}
    top = max(numbers, default=1) + 1
    return top if top <= _MAX_UINT else min(set(range(2, len(numbers) + 3)) - numbers)


def make_bundle(source: EID, destination: EID, payload: bytes, creation: CreationTimestamp, lifetime_ms: int, *,
                report_to: EID = NULL_EID, flags: int = 0, crc_type: CRCType = CRCType.CRC32,
                hop_limit: int | None = None, extensions: Iterable[CanonicalBlock] = ()) -> Bundle:
    """A new bundle at its source: the extensions, then a Bundle Age block when there is no
    creation time (it is required then), a Hop Count block when a hop limit is given, the payload."""
    blocks = list(extensions)
    if creation[0] == 0:
        blocks.append(bundle_age_block(0, _next_number(blocks), crc_type))
    if hop_limit is not None:
        blocks.append(hop_count_block(HopCount(hop_limit, 0), _next_number(blocks), crc_type))
    blocks.append(payload_block(payload, crc_type))
    return Bundle(PrimaryBlock(destination, source, report_to, creation, lifetime_ms, flags, crc_type), tuple(blocks))


# --- the wire form -----------------------------------------------------------------------------------

def _primary_fields(p: PrimaryBlock) -> list:
    fields = [VERSION, p.flags, p.crc_type, p.destination.to_cbor(), p.source.to_cbor(), p.report_to.to_cbor(), p.creation, p.lifetime]
    if p.flags & BundleFlag.IS_FRAGMENT:
        fields += [p.fragment_offset, p.total_adu_length]
    return fields


def encode_bundle(bundle: Bundle) -> bytes:
    primary = _with_crc(_primary_fields(bundle.primary), bundle.primary.crc_type)
    blocks = (_with_crc([b.type, b.number, b.flags, b.crc_type, b.data], b.crc_type) for b in bundle.blocks)
    return cbor.encode_indefinite_array([primary, *blocks])


def _decode_primary(data: bytes, fields: object, start: int, end: int) -> PrimaryBlock:
    if not isinstance(fields, list) or not 8 <= len(fields) <= 11:
        raise BundleError(f"primary block: an array of 8 to 11 items expected, got {_describe(fields)}")
    if fields[0] != VERSION:
        raise BundleError(f"primary block: version {_describe(fields[0])}, this is BPv7")
    flags = BundleFlag(_uint(fields[1], "bundle processing flags"))
    crc_type = _crc_type(fields[2], "primary block")
    fragmented = bool(flags & BundleFlag.IS_FRAGMENT)
    expected = 8 + 2 * fragmented + (crc_type != CRCType.NONE)
    if len(fields) != expected:
        raise BundleError(f"primary block: {len(fields)} items, its flags and CRC type make {expected}")
    _check_crc(data, start, end, fields, crc_type, "primary block")
    destination, source, report_to = (EID.from_cbor(v) for v in fields[3:6])
    fragment = fields[8:10] if fragmented else (None, None)
    return PrimaryBlock(destination, source, report_to, _pair(fields[6], "creation timestamp"), fields[7], flags, crc_type, *fragment)


def _decode_canonical(data: bytes, fields: object, start: int, end: int) -> CanonicalBlock:
    what = f"block at offset {start}"
    if not isinstance(fields, list) or len(fields) not in (5, 6):
        raise BundleError(f"{what}: an array of 5 or 6 items expected, got {_describe(fields)}")
    crc_type = _crc_type(fields[3], what)
    if len(fields) != (5 if crc_type == CRCType.NONE else 6):
        raise BundleError(f"{what}: {len(fields)} items do not go with CRC type {crc_type}")
    if not isinstance(fields[4], bytes):
        raise BundleError(f"{what}: block-type-specific data must be a byte string, got {_describe(fields[4])}")
    _check_crc(data, start, end, fields, crc_type, what)
    return CanonicalBlock(fields[0], fields[1], fields[4], _uint(fields[2], f"{what} flags"), crc_type)


def decode_bundle(data: bytes) -> Bundle:
    """A bundle from its wire form, every CRC verified and every rule checked; anything else raises
    BundleError (RFC 9171 5.6 step 3: such a bundle is deleted as "block unintelligible")."""
    data = bytes(data)
    at = len(_SELF_DESCRIBED) if data.startswith(_SELF_DESCRIBED) else 0
    if not cbor.is_indefinite_array(data, at):
        raise BundleError("a bundle is an indefinite-length CBOR array (RFC 9171 4.1)")
    try:
        items, end = cbor.decode_array_items(data, at)
    except cbor.CBORError as exc:
        raise BundleError(f"invalid CBOR: {exc}") from None
    if end != len(data):
        raise BundleError(f"{len(data) - end} bytes after the bundle's end at offset {end}")
    if len(items) < 2:
        raise BundleError(f"a bundle has a primary block and a payload block at least, this one {len(items)} block(s)")
    primary = _decode_primary(data, *items[0])
    return Bundle(primary, tuple(_decode_canonical(data, *item) for item in items[1:]))


# --- reception (RFC 9171 5.5, 5.6) ----------------------------------------------------------------

@dataclass(frozen=True)
class BlockVerdict:
    """What RFC 9171 5.6 step 4 asks of a received bundle's blocks that this node cannot process."""

    bundle: Bundle | None  # what to go on with, without the discarded blocks; None: delete it
    discarded: tuple[int, ...]  # numbers of the blocks removed
    report: bool  # a reception status report is asked for
    reason: ReasonCode  # what that report and a deletion cite


def unknown_block_verdict(bundle: Bundle, known: frozenset[int] = KNOWN_BLOCK_TYPES) -> BlockVerdict:
    """Each block of a type not in `known`, in order: its REPORT flag asks for a reception report,
    its DELETE flag deletes the bundle (no later block is looked at), or else its DISCARD flag
    removes it; a block with none of them is kept and forwarded as it is. A bundle whose primary
    block has no CRC is deleted if that removes every BPSec integrity block, since nothing would
    protect its primary block then (4.3.1)."""
    report, discarded = False, []
    for block in bundle.blocks:
        if block.type in known:
            continue
        report = report or bool(block.flags & BlockFlag.REPORT_IF_UNPROCESSABLE)
        if block.flags & BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE:
            return BlockVerdict(None, (), report, ReasonCode.BLOCK_UNSUPPORTED)
        if block.flags & BlockFlag.DISCARD_IF_UNPROCESSABLE:
            discarded.append(block.number)
    blocks = tuple(b for b in bundle.blocks if b.number not in discarded)
    if bundle.primary.crc_type == CRCType.NONE and not any(b.type == _BPSEC_INTEGRITY for b in blocks):
        return BlockVerdict(None, (), report, ReasonCode.BLOCK_UNSUPPORTED)
    kept = bundle if not discarded else replace(bundle, blocks=blocks)
    reason = ReasonCode.BLOCK_UNSUPPORTED if report or discarded else ReasonCode.NO_INFO
    return BlockVerdict(kept, tuple(discarded), report, reason)


def bundle_age(bundle: Bundle, now: int | None = None, residence_ms: int = 0) -> int:
    """The bundle's age in ms (RFC 9171 5.5): the current DTN time `now` less the creation time
    when both are known (None: this node's clock is not to be trusted), otherwise its Bundle Age
    block plus the `residence_ms` it has spent at this node."""
    created = bundle.primary.creation.time
    if now is not None and created:
        return max(0, now - created)
    age = bundle.age
    if age is None:
        raise BundleError("the bundle's age is unknown: no current time given and no BUNDLE_AGE block")
    return age + residence_ms


def expiry_reason(bundle: Bundle, now: int | None = None, residence_ms: int = 0, lifetime_override_ms: int | None = None) -> ReasonCode | None:
    """Why the bundle has expired and must be deleted (RFC 9171 5.5): its own lifetime is past
    (LIFETIME_EXPIRED), or a shorter one this node imposes (TRAFFIC_PARED); None while it lives."""
    age = bundle_age(bundle, now, residence_ms)
    if age > bundle.primary.lifetime:
        return ReasonCode.LIFETIME_EXPIRED
    if lifetime_override_ms is not None and age > lifetime_override_ms:
        return ReasonCode.TRAFFIC_PARED
    return None


def hop_limit_exceeded(bundle: Bundle) -> bool:
    """A hop count past its limit: delete for HOP_LIMIT_EXCEEDED (RFC 9171 4.4.3)."""
    hops = bundle.hop_count
    return hops is not None and hops.count > hops.limit


def report_requested(bundle: Bundle, status: Status) -> bool:
    """Whether the bundle asks for reports of this status, and has somewhere to send them."""
    return bool(bundle.primary.flags & _REPORT_FLAG[status]) and not bundle.primary.report_to.is_null


# --- forwarding (RFC 9171 5.4) ----------------------------------------------------------------------

def forwarded(bundle: Bundle, node_id: EID | None, residence_ms: int) -> Bundle:
    """The bundle as this node sends it on (RFC 9171 5.4 step 4): its Previous Node block names
    this node (`node_id`; None: no such block), its Bundle Age grows by the time spent here, and
    its hop count by one."""
    blocks = []
    for block in bundle.blocks:
        if block.type == BlockType.BUNDLE_AGE:
            age = min(_parse_bundle_age(block) + residence_ms, _MAX_UINT)  # past 64 bits is past any lifetime
            block = replace(block, data=cbor.encode(age))
        elif block.type == BlockType.HOP_COUNT:
            hops = _parse_hop_count(block)
            block = replace(block, data=cbor.encode(HopCount(hops.limit, hops.count + 1)))
        if block.type != BlockType.PREVIOUS_NODE:
            blocks.append(block)
    if node_id is not None:
        old = bundle.block(BlockType.PREVIOUS_NODE)
        number = _next_number(blocks) if old is None else old.number
        blocks.insert(0, previous_node_block(node_id, number, bundle.blocks[-1].crc_type))
    return replace(bundle, blocks=tuple(blocks))


# --- fragmentation and reassembly (RFC 9171 5.8, 5.9) ---------------------------------------------

def _payload_room(room: int, remaining: int) -> int:
    """The most payload bytes, up to `remaining`, that fit in `room` bytes with their CBOR head
    beyond the one byte an empty byte string takes."""
    size = min(remaining, room)
    while size > 0 and size + cbor.head_size(size) - 1 > room:  # a head is 9 bytes at most: few turns
        size -= 1
    return size


def fragment(bundle: Bundle, max_size: int) -> list[Bundle]:
    """The bundle as fragments whose wire form is at most `max_size` bytes each ([bundle] if it
    fits): the first carries every extension block, the others those flagged REPLICATE; a bundle
    flagged MUST_NOT_FRAGMENT, or a size too small for one payload byte, raises BundleError."""
    whole = len(encode_bundle(bundle))
    if whole <= max_size:
        return [bundle]
    p = bundle.primary
    if p.flags & BundleFlag.MUST_NOT_FRAGMENT:
        raise BundleError(f"{whole} bytes do not fit in {max_size} and the bundle must not be fragmented")
    base = p.fragment_offset if p.flags & BundleFlag.IS_FRAGMENT else 0
    total = p.total_adu_length if p.flags & BundleFlag.IS_FRAGMENT else len(bundle.payload)
    *extensions, payload = bundle.blocks
    replicated = [b for b in extensions if b.flags & BlockFlag.REPLICATE]
    pieces: list[Bundle] = []
    at = 0
    while at < len(payload.data):
        blocks = extensions if at == 0 else replicated
        primary = replace(p, flags=p.flags | BundleFlag.IS_FRAGMENT, fragment_offset=base + at, total_adu_length=total)
        empty = Bundle(primary, (*blocks, replace(payload, data=b"")))
        size = _payload_room(max_size - len(encode_bundle(empty)), len(payload.data) - at)
        if size <= 0:
            raise BundleError(f"{max_size} bytes cannot hold a fragment at offset {base + at} with one payload byte")
        pieces.append(replace(empty, blocks=(*blocks, replace(payload, data=payload.data[at:at + size]))))
        at += size
    return pieces


def reassemble(fragments: Iterable[Bundle]) -> Bundle | None:
    """The whole bundle from fragments of one ADU received in any order, duplicates and overlaps
    included (RFC 9171 5.9), with the blocks of the fragment at offset 0; None while bytes are
    missing. Fragments of different bundles raise BundleError."""
    pieces = sorted(fragments, key=lambda b: b.primary.fragment_offset or 0)
    if not pieces:
        return None
    first = pieces[0]
    for piece in pieces:
        if not piece.primary.flags & BundleFlag.IS_FRAGMENT:
            raise BundleError(f"{piece.id} is not a fragment")
        if piece.id.adu != first.id.adu or piece.primary.total_adu_length != first.primary.total_adu_length:
            raise BundleError(f"{piece.id} is not a fragment of the same bundle as {first.id}")
    parts, covered = [], 0
    for piece in pieces:
        offset, data = piece.primary.fragment_offset, piece.payload
        if offset > covered:
            return None
        if offset + len(data) > covered:
            parts.append(data[covered - offset:])
            covered = offset + len(data)
    p = first.primary
    if covered < p.total_adu_length:
        return None
    primary = replace(p, flags=BundleFlag(int(p.flags) & ~int(BundleFlag.IS_FRAGMENT)), fragment_offset=None, total_adu_length=None)
    return Bundle(primary, (*first.blocks[:-1], replace(first.blocks[-1], data=b"".join(parts))))


# --- status reports (RFC 9171 6.1) ------------------------------------------------------------------

_STATUS_REPORT = 1  # the administrative record type of a bundle status report


class StatusItem(NamedTuple):
    asserted: bool = False
    time: int | None = None  # DTN time; only with an asserted status of a bundle that asked for times


@dataclass(frozen=True)
class StatusReport:
    """A bundle status report: its four status items in `Status` order, the reason, the subject."""

    subject: BundleId
    reason: int = ReasonCode.NO_INFO
    items: tuple[StatusItem, ...] = (StatusItem(),) * len(Status)

    def __post_init__(self) -> None:
        _uint(self.reason, "reason code")
        if len(self.items) != len(Status):
            raise BundleError(f"a status report has {len(Status)} status items, not {len(self.items)}")
        for status, item in zip(Status, self.items):
            if item.time is None:
                continue
            if not item.asserted:
                raise BundleError(f"{status.name}: a time goes with an asserted status only")
            _uint(item.time, f"{status.name} time")

    def asserts(self, status: Status) -> bool:
        return self.items[status].asserted


def status_report(subject: Bundle, statuses: Iterable[Status], reason: int, now: int) -> StatusReport:
    """A report that these statuses hold for `subject`, timed `now` if the subject asks for times."""
    asserted = frozenset(statuses)
    timed = bool(subject.primary.flags & BundleFlag.STATUS_TIME)
    items = tuple(StatusItem(s in asserted, now if timed and s in asserted else None) for s in Status)
    return StatusReport(subject.id, reason, items)


def encode_status_report(report: StatusReport) -> bytes:
    """The administrative record: the payload of a bundle flagged ADMIN_RECORD, sent to the
    subject's report-to endpoint."""
    s = report.subject
    info = [[True, item.time] if item.time is not None else [item.asserted] for item in report.items]
    content = [info, report.reason, s.source.to_cbor(), s.creation]
    if s.fragment_offset is not None:
        content += [s.fragment_offset, s.fragment_length]
    return cbor.encode([_STATUS_REPORT, content])


def _status_item(value: object, status: Status) -> StatusItem:
    if not isinstance(value, list) or len(value) not in (1, 2) or not isinstance(value[0], bool):
        raise BundleError(f"status report, {status.name}: [asserted] or [true, time] expected, got {_describe(value)}")
    if len(value) == 1:
        return StatusItem(value[0])
    if not value[0]:
        raise BundleError(f"status report, {status.name}: a time goes with an asserted status only")
    return StatusItem(True, _uint(value[1], f"status report, {status.name} time"))


def decode_status_report(record: bytes) -> StatusReport:
    """A status report from an administrative record; other record types raise BundleError."""
    try:
        value = cbor.decode(record)
    except cbor.CBORError as exc:
        raise BundleError(f"administrative record: {exc}") from None
    if not isinstance(value, list) or len(value) != 2:
        raise BundleError(f"administrative record: [type, content] expected, got {_describe(value)}")
    if _uint(value[0], "administrative record type") != _STATUS_REPORT:
        raise BundleError(f"administrative record type {value[0]}: only status reports ({_STATUS_REPORT}) are known")
    content = value[1]
    if not isinstance(content, list) or len(content) not in (4, 6):
        raise BundleError(f"status report: an array of 4 or 6 items expected, got {_describe(content)}")
    info = content[0]
    if not isinstance(info, list) or len(info) < len(Status):  # later items are for future statuses
        raise BundleError(f"status report: {len(Status)} status items at least expected, got {_describe(info)}")
    items = tuple(_status_item(v, s) for v, s in zip(info, Status))
    fragment = (_uint(content[4], "status report fragment offset"), _uint(content[5], "status report fragment length")) if len(content) == 6 else ()
    creation = CreationTimestamp(*_pair(content[3], "status report creation timestamp"))
    subject = BundleId(EID.from_cbor(content[2]), creation, *fragment)
    return StatusReport(subject, _uint(content[1], "reason code"), items)
