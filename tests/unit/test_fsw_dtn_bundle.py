"""BPv7 bundles (RFC 9171): endpoint IDs, the wire form and its CRCs, the rules of section 4, what
an unknown block's flags ask for, lifetime and hop limit, forwarding, fragmentation and
reassembly, status reports, bundle ids, and a fuzz test of the decoder."""

import itertools
import random
import time
from dataclasses import replace

import pytest

from fsw.dtn import cbor
from fsw.dtn.bundle import (
    EID, KNOWN_BLOCK_TYPES, NULL_EID, BlockFlag, BlockType, Bundle, BundleError, BundleFlag, BundleId, CanonicalBlock,
    CreationTimestamp, CRCType, HopCount, PrimaryBlock, ReasonCode, Status, StatusItem, StatusReport, bundle_age,
    bundle_age_block, crc16_x25, crc32c, decode_bundle, decode_status_report, encode_bundle, encode_status_report,
    endpoint, expiry_reason, forwarded, fragment, hop_count_block, hop_limit_exceeded, make_bundle, parse_endpoint,
    payload_block, previous_node_block, reassemble, report_requested, status_report, unknown_block_verdict,
)

COBOT = endpoint("cobot-3", "science")
EARTH = endpoint("earth", "science")
NOW = 800_000_000_000  # a DTN time (ms): 2025-05-08
CREATED = CreationTimestamp(NOW - 5_000, 7)
HOUR = 3_600_000
CRC_SIZE = {CRCType.CRC16: 2, CRCType.CRC32: 4}
CRC_OF = {CRCType.CRC16: crc16_x25, CRCType.CRC32: crc32c}


def science(payload=b"spectrum " * 20, **options):
    options.setdefault("report_to", endpoint("cobot-3"))
    return make_bundle(COBOT, EARTH, payload, options.pop("creation", CREATED), options.pop("lifetime", HOUR), **options)


def unknown_block(number, flags, block_type=192):
    return CanonicalBlock(block_type, number, b"\x01\x02", flags)


def wire_block(fields, crc_type):
    """A block's CBOR with its CRC computed here as RFC 9171 4.2.1 says: over the block with the
    CRC's value bytes zero (the byte-string head kept, erratum 8043)."""
    if crc_type == CRCType.NONE:
        return cbor.encode(fields)
    size = CRC_SIZE[crc_type]
    raw = cbor.encode([*fields, bytes(size)])
    return raw[:-size] + CRC_OF[crc_type](raw).to_bytes(size, "big")


PRIMARY = [7, 0, CRCType.CRC32, EARTH.to_cbor(), COBOT.to_cbor(), NULL_EID.to_cbor(), list(CREATED), HOUR]
PAYLOAD = [1, 1, 0, CRCType.CRC32, b"data"]


def wire_bundle(*blocks):
    """A bundle of raw blocks (field lists, each with a CRC-32C), no rule checked: for the decoder."""
    return cbor.encode_indefinite_array(wire_block(fields, CRCType.CRC32) for fields in blocks)


# --- CRCs ------------------------------------------------------------------------------------------

def test_crc_check_values():
    assert crc16_x25(b"123456789") == 0x906E  # CRC-16/X-25 (IBM-SDLC)
    assert crc32c(b"123456789") == 0xE3069283  # CRC-32C (Castagnoli)
    # RFC 7143 appendix A.4, the CRC32C examples RFC 9171 4.2.1 points to
    assert crc32c(bytes(32)) == 0x8A9136AA
    assert crc32c(b"\xff" * 32) == 0x62A8AB43
    assert crc32c(bytes(range(32))) == 0x46DD794E
    assert crc32c(bytes(range(31, -1, -1))) == 0x113FDB5C


@pytest.mark.parametrize("crc_type", [CRCType.CRC16, CRCType.CRC32])
def test_each_blocks_crc_is_over_its_bytes_with_the_crc_zeroed_in_network_byte_order(crc_type):
    wire = encode_bundle(science(crc_type=crc_type, hop_limit=5))
    items, _ = cbor.decode_array_items(wire)
    size = CRC_SIZE[crc_type]
    assert len(items) == 3
    for _, start, end in items:
        block = wire[start:end]
        assert block[-size - 1] == 0x40 | size  # a byte string of 2 or 4 bytes ends the block
        assert int.from_bytes(block[-size:], "big") == CRC_OF[crc_type](block[:-size] + bytes(size))


def test_no_crc_leaves_the_field_out():
    bundle = science(extensions=[CanonicalBlock(192, 2, b"", crc_type=CRCType.NONE)])
    items, _ = cbor.decode_array_items(encode_bundle(bundle))
    assert len(items[1][0]) == 5 and len(items[0][0]) == 9


@pytest.mark.parametrize("crc_type", [CRCType.CRC16, CRCType.CRC32])
@pytest.mark.parametrize("block", [0, 1, 2])
def test_a_wrong_crc_or_a_flipped_bit_anywhere_is_refused(crc_type, block):
    bundle = science(crc_type=crc_type, hop_limit=5)
    wire = encode_bundle(bundle)
    items, _ = cbor.decode_array_items(wire)
    _, start, end = items[block]
    for at in (end - 1, start + 1, (start + end) // 2):
        for bit in (0x01, 0x80):
            corrupt = bytearray(wire)
            corrupt[at] ^= bit
            with pytest.raises(BundleError):
                decode_bundle(bytes(corrupt))
    corrupt = bytearray(wire)
    corrupt[end - 1] ^= 0x10
    with pytest.raises(BundleError, match="CRC mismatch"):
        decode_bundle(bytes(corrupt))


def test_an_indefinite_length_block_has_its_crc_over_the_break_too():
    primary = wire_block(PRIMARY, CRCType.CRC32)
    raw = b"\x9f" + cbor.encode([*PAYLOAD, bytes(4)])[1:] + b"\xff"  # the payload block, indefinite
    crc = crc32c(raw).to_bytes(4, "big")
    payload = raw[:-5] + crc + b"\xff"
    bundle = decode_bundle(cbor.encode_indefinite_array([primary, payload]))
    assert bundle.payload == b"data" and bundle.blocks[-1].crc_type == CRCType.CRC32
    with pytest.raises(BundleError, match="CRC mismatch"):
        decode_bundle(cbor.encode_indefinite_array([primary, raw[:-5] + crc32c(raw[:-1]).to_bytes(4, "big") + b"\xff"]))


# --- endpoint IDs ------------------------------------------------------------------------------------

@pytest.mark.parametrize("uri, wire, node, service", [
    ("dtn:none", [1, 0], "", ""),
    ("dtn://cobot-3/science", [1, "//cobot-3/science"], "cobot-3", "science"),
    ("dtn://earth/", [1, "//earth/"], "earth", ""),
    ("dtn://node/a/b~c?d", [1, "//node/a/b~c?d"], "node", "a/b~c?d"),
    ("dtn://n%41.de_~!$&'()*+,;=/x", [1, "//n%41.de_~!$&'()*+,;=/x"], "n%41.de_~!$&'()*+,;=", "x"),
    ("ipn:2.1", [2, [2, 1]], "2", "1"),
    ("ipn:0.0", [2, [0, 0]], "0", "0"),
    ("ipn:18446744073709551615.7", [2, [18446744073709551615, 7]], "18446744073709551615", "7"),
])
def test_eids_round_trip_through_their_cbor_form(uri, wire, node, service):
    eid = EID(uri)
    assert eid.to_cbor() == wire and EID.from_cbor(wire) == eid and str(eid) == uri
    assert (eid.node, eid.service) == (node, service)


def test_node_ids_and_the_null_endpoint():
    assert EID("dtn://cobot-3/science").node_id == EID("dtn://cobot-3/")
    assert EID("ipn:5.9").node_id == EID("ipn:5.0")
    assert NULL_EID.is_null and NULL_EID.node_id == NULL_EID and NULL_EID.scheme == "dtn"
    assert EID("ipn:5.9").scheme == "ipn" and not EID("ipn:5.9").is_null


@pytest.mark.parametrize("uri", [
    "dtn:foo", "dtn://node", "dtn:///svc", "dtn://no de/x", "dtn://node/a b", "dtn://node/\u00e9", "dtn://n%4/x",
    "ipn:1", "ipn:01.2", "ipn:1.02", "ipn:1.2.3", "ipn:-1.2", "ipn:18446744073709551616.0", "ipn:" + "9" * 5000 + ".1",
    "http://x/", "dtn", "", "DTN://a/b",
])
def test_invalid_eids_are_refused(uri):
    with pytest.raises(BundleError):
        EID(uri)


@pytest.mark.parametrize("wire", [
    [1, "none"], [1, True], [1, 1], [1, b"//a/b"], [1, "//a"], [3, [1, 2]], [0, 0], [2, [1]], [2, [1, 2, 3]],
    [2, [1, -1]], [2, "1.2"], [1], "dtn:none", [-1, 0],
])
def test_invalid_eid_encodings_are_refused(wire):
    with pytest.raises(BundleError):
        EID.from_cbor(wire)


@pytest.mark.parametrize("node", ["cobot-1", "cobot-42", "cobot-199", "homebase", "earth"])
def test_swarm_endpoints(node):
    eid = endpoint(node, "logs")
    assert eid == EID(f"dtn://{node}/logs") and parse_endpoint(eid) == (node, "logs")
    assert parse_endpoint(f"dtn://{node}/") == (node, "") == parse_endpoint(endpoint(node))


@pytest.mark.parametrize("node", ["cobot-0", "cobot-200", "cobot-03", "cobot-", "cobot-x", "mars", "Earth", "cobot-3:x", ""])
def test_nodes_outside_the_swarm_are_refused(node):
    with pytest.raises(BundleError):
        endpoint(node, "science")
    with pytest.raises(BundleError):
        parse_endpoint(f"dtn://{node}/science")


@pytest.mark.parametrize("eid", ["ipn:3.1", "dtn:none", "dtn://cobot-3/a b"])
def test_parse_endpoint_refuses_other_eids(eid):
    with pytest.raises(BundleError):
        parse_endpoint(eid)


# --- the wire form ---------------------------------------------------------------------------------

@pytest.mark.parametrize("primary_crc, block_crc", list(itertools.product([CRCType.CRC16, CRCType.CRC32], list(CRCType))))
def test_round_trip_with_every_crc_type(primary_crc, block_crc):
    extensions = [
        previous_node_block(endpoint("homebase"), 2, block_crc), bundle_age_block(1234, 3, block_crc),
        hop_count_block(HopCount(30, 2), 4, block_crc), CanonicalBlock(200, 9, b"\xffopaque", BlockFlag.REPLICATE, block_crc),
    ]
    bundle = Bundle(replace(science().primary, crc_type=primary_crc), (*extensions, payload_block(b"\x00payload", block_crc)))
    wire = encode_bundle(bundle)
    assert wire[0] == 0x9F and wire[-1] == 0xFF  # an indefinite-length array (RFC 9171 4.1)
    decoded = decode_bundle(wire)
    assert decoded == bundle and encode_bundle(decoded) == wire
    assert decoded.previous_node == endpoint("homebase") and decoded.age == 1234 and decoded.hop_count == HopCount(30, 2)


@pytest.mark.parametrize("fragmented, crc_type, items", [(False, CRCType.CRC32, 9), (True, CRCType.CRC16, 11)])
def test_the_primary_block_has_its_fields_in_the_rfcs_order(fragmented, crc_type, items):
    flags = BundleFlag.IS_FRAGMENT if fragmented else 0
    primary = PrimaryBlock(EARTH, COBOT, endpoint("cobot-3"), CREATED, HOUR, flags, crc_type, *((100, 1000) if fragmented else ()))
    bundle = Bundle(primary, (payload_block(b"x" * 10),))
    fields = cbor.decode_array_items(encode_bundle(bundle))[0][0][0]
    expected = [7, flags, crc_type, [1, "//earth/science"], [1, "//cobot-3/science"], [1, "//cobot-3/"], [CREATED.time, 7], HOUR]
    assert len(fields) == items and fields[:8] == expected
    assert fields[8:-1] == ([100, 1000] if fragmented else []) and len(fields[-1]) == CRC_SIZE[crc_type]


def test_ipn_eids_anonymous_sources_and_unknown_flag_bits_survive_the_round_trip():
    primary = PrimaryBlock(EID("ipn:9.1"), NULL_EID, NULL_EID, CreationTimestamp(0, 99), 60_000, BundleFlag.MUST_NOT_FRAGMENT | 0x80 | 1 << 40)
    bundle = Bundle(primary, (bundle_age_block(50, 2), CanonicalBlock(BlockType.PAYLOAD, 1, b"", 0x20 | 1 << 33)))
    decoded = decode_bundle(encode_bundle(bundle))
    assert decoded == bundle and int(decoded.primary.flags) == 0x04 | 0x80 | 1 << 40 and int(decoded.blocks[-1].flags) == 0x20 | 1 << 33


def test_creation_time_zero_gets_a_bundle_age_block():
    bundle = science(creation=CreationTimestamp(0, 12))
    assert bundle.age == 0 and decode_bundle(encode_bundle(bundle)) == bundle
    assert science().age is None and science().block(BlockType.BUNDLE_AGE) is None


def test_the_self_described_cbor_tag_is_accepted_in_front():
    bundle = science()
    assert decode_bundle(b"\xd9\xd9\xf7" + encode_bundle(bundle)) == bundle


def test_every_truncation_is_refused():
    wire = encode_bundle(science(payload=b"abc", hop_limit=4, creation=CreationTimestamp(0, 1)))
    for cut in range(len(wire)):
        with pytest.raises(BundleError):
            decode_bundle(wire[:cut])


@pytest.mark.parametrize("wire, message", [
    (b"", "indefinite-length"),
    (cbor.encode([PRIMARY, PAYLOAD]), "indefinite-length"),
    (b"\x9f\xff", "at least"),
    (wire_bundle(PAYLOAD), "primary block"),
    (wire_bundle(PRIMARY, PAYLOAD) + b"\x00", "bytes after"),
    (wire_bundle([6, *PRIMARY[1:]], PAYLOAD), "version 6"),
    (wire_bundle([True, *PRIMARY[1:]], PAYLOAD), "version True"),
    (wire_bundle([*PRIMARY, 5], PAYLOAD), "10 items"),
    (wire_bundle([7, 1, *PRIMARY[2:]], PAYLOAD), "9 items"),
    (wire_bundle([7, -1, *PRIMARY[2:]], PAYLOAD), "unsigned integer"),
    (wire_bundle([7, 0, 3, *PRIMARY[3:]], PAYLOAD), "CRC type 3"),
    (wire_bundle([*PRIMARY[:7], "long"], PAYLOAD), "lifetime"),
    (wire_bundle([*PRIMARY[:6], [1], HOUR], PAYLOAD), "creation timestamp"),
    (wire_bundle([*PRIMARY[:3], [1, "none"], *PRIMARY[4:]], PAYLOAD), "dtn EID"),
    (wire_bundle(PRIMARY, [1, 1, 0]), "5 or 6 items"),
    (wire_bundle(PRIMARY, [1, 1, 0, 2, "text"]), "byte string"),
    (wire_bundle(PRIMARY, [1, 1, 0, 0, b"x"]), "do not go with CRC type"),
    (wire_bundle(PRIMARY, [1, 1, -5, 2, b"x"]), "flags"),
    (wire_bundle(PRIMARY, [7, 2, 0, 2, cbor.encode(5)]), "last block must be the payload"),
    (wire_bundle(PRIMARY, [1, 2, 0, 2, b"x"]), "number 1"),
    (wire_bundle(PRIMARY, [1, 2, 0, 2, b"x"], PAYLOAD), "exactly one payload"),
    (wire_bundle(PRIMARY, [7, 1, 0, 2, cbor.encode(5)], PAYLOAD), "unique"),
    (wire_bundle(PRIMARY, [192, 0, 0, 2, b""], PAYLOAD), "0 is the primary"),
    (wire_bundle(PRIMARY, [10, 2, 0, 2, cbor.encode([5, 0])], [10, 3, 0, 2, cbor.encode([5, 0])], PAYLOAD), "at most one HOP_COUNT"),
    (wire_bundle(PRIMARY, [10, 2, 0, 2, cbor.encode([0, 0])], PAYLOAD), "hop limit 0"),
    (wire_bundle(PRIMARY, [10, 2, 0, 2, cbor.encode([256, 0])], PAYLOAD), "hop limit 256"),
    (wire_bundle(PRIMARY, [10, 2, 0, 2, cbor.encode([5])], PAYLOAD), "hop count"),
    (wire_bundle(PRIMARY, [7, 2, 0, 2, cbor.encode(-5)], PAYLOAD), "bundle age"),
    (wire_bundle(PRIMARY, [7, 2, 0, 2, b"\x18"], PAYLOAD), "truncated"),
    (wire_bundle(PRIMARY, [7, 2, 0, 2, b"\x05\x05"], PAYLOAD), "trailing"),
    (wire_bundle(PRIMARY, [6, 2, 0, 2, cbor.encode([1, "//x"])], PAYLOAD), "not of the form"),
    (wire_bundle([*PRIMARY[:6], [0, 1], HOUR], PAYLOAD), "BUNDLE_AGE block is required"),
    (wire_bundle([7, BundleFlag.ADMIN_RECORD | BundleFlag.REPORT_DELIVERY, *PRIMARY[2:]], PAYLOAD), "no status report"),
    (wire_bundle([7, BundleFlag.ADMIN_RECORD, *PRIMARY[2:]], [192, 2, BlockFlag.REPORT_IF_UNPROCESSABLE, 2, b""], PAYLOAD), "no status report"),
    (wire_bundle([7, BundleFlag.MUST_NOT_FRAGMENT | BundleFlag.REPORT_RECEPTION, *PRIMARY[2:4], [1, 0], *PRIMARY[5:]], PAYLOAD), "no status report"),
    (wire_bundle([*PRIMARY[:4], [1, 0], *PRIMARY[5:]], PAYLOAD), "MUST_NOT_FRAGMENT"),
    (wire_bundle([7, BundleFlag.IS_FRAGMENT, *PRIMARY[2:], 8, 10], PAYLOAD), "ends past"),
    (cbor.encode_indefinite_array([wire_block([7, 0, 0, *PRIMARY[3:]], CRCType.NONE), wire_block(PAYLOAD, CRCType.CRC32)]), "needs a CRC"),
])
def test_malformed_bundles_are_refused_saying_why(wire, message):
    with pytest.raises(BundleError, match=message):
        decode_bundle(wire)


def test_a_primary_block_may_go_without_crc_when_a_bpsec_integrity_block_is_there():
    bib = CanonicalBlock(11, 2, b"\x00", BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE)
    bundle = Bundle(replace(science().primary, crc_type=CRCType.NONE), (bib, payload_block(b"x")))
    assert decode_bundle(encode_bundle(bundle)) == bundle


@pytest.mark.parametrize("build, message", [
    (lambda: PrimaryBlock(EARTH, COBOT, NULL_EID, CREATED, HOUR, 0, CRCType.CRC32, 0, 10), "IS_FRAGMENT flag only"),
    (lambda: PrimaryBlock(EARTH, COBOT, NULL_EID, CREATED, HOUR, BundleFlag.IS_FRAGMENT), "fragment offset"),
    (lambda: PrimaryBlock(EARTH, COBOT, NULL_EID, CREATED, -1), "lifetime"),
    (lambda: PrimaryBlock(EARTH, COBOT, NULL_EID, (1, 2, 3), HOUR), "creation timestamp"),
    (lambda: PrimaryBlock(EARTH, COBOT, NULL_EID, CREATED, HOUR, crc_type=7), "CRC type 7"),
    (lambda: CanonicalBlock(1, 1, "text"), "bytes"),
    (lambda: CanonicalBlock(-1, 1, b""), "block type"),
    (lambda: CanonicalBlock(1, 2**64, b""), "block number"),
    (lambda: Bundle(science().primary, ()), "payload block"),
    (lambda: Bundle(science().primary, (payload_block(b""), CanonicalBlock(192, 2, b""))), "payload block"),
    (lambda: science(hop_limit=0), "hop limit 0"),
    (lambda: science(flags=BundleFlag.ADMIN_RECORD | BundleFlag.REPORT_RECEPTION), "no status report"),
    (lambda: science(extensions=[previous_node_block(COBOT, 2), previous_node_block(EARTH, 3)]), "at most one PREVIOUS_NODE"),
])
def test_invalid_bundles_cannot_be_built(build, message):
    with pytest.raises(BundleError, match=message):
        build()


def test_make_bundle_numbers_the_blocks_it_adds_after_the_extensions():
    bundle = science(creation=CreationTimestamp(0, 1), hop_limit=9, extensions=[unknown_block(5, 0)])
    assert [(b.type, b.number) for b in bundle.blocks] == [(192, 5), (7, 6), (10, 7), (1, 1)]
    assert bundle.hop_count == HopCount(9, 0)


# --- unknown blocks (RFC 9171 5.6 step 4) -------------------------------------------------------------

FLAG_COMBINATIONS = [
    BlockFlag(sum(flag for flag, on in zip(BlockFlag, bits) if on)) for bits in itertools.product([False, True], repeat=len(BlockFlag))
]


@pytest.mark.parametrize("flags", FLAG_COMBINATIONS, ids=lambda flags: f"flags=0x{int(flags):02x}")
def test_an_unknown_block_is_handled_as_its_flags_say(flags):
    bundle = science(hop_limit=3, extensions=[unknown_block(2, flags)])
    received = decode_bundle(encode_bundle(bundle))  # an unknown block is no reason to refuse the bundle
    verdict = unknown_block_verdict(received)
    delete = bool(flags & BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE)
    discard = bool(flags & BlockFlag.DISCARD_IF_UNPROCESSABLE) and not delete
    assert verdict.report == bool(flags & BlockFlag.REPORT_IF_UNPROCESSABLE)
    assert verdict.discarded == ((2,) if discard else ())
    if delete:
        assert verdict.bundle is None
    elif discard:
        assert verdict.bundle == Bundle(bundle.primary, bundle.blocks[1:])
    else:
        assert verdict.bundle == bundle  # kept, and forwarded as it is
    acted = flags & (BlockFlag.REPORT_IF_UNPROCESSABLE | BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE | BlockFlag.DISCARD_IF_UNPROCESSABLE)
    assert verdict.reason == (ReasonCode.BLOCK_UNSUPPORTED if acted else ReasonCode.NO_INFO)


def test_blocks_are_judged_in_order_and_a_deletion_ends_the_judging():
    report, delete, discard = BlockFlag.REPORT_IF_UNPROCESSABLE, BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE, BlockFlag.DISCARD_IF_UNPROCESSABLE
    deleted = unknown_block_verdict(science(extensions=[unknown_block(2, discard), unknown_block(3, delete), unknown_block(4, report)]))
    assert (deleted.bundle, deleted.report, deleted.reason) == (None, False, ReasonCode.BLOCK_UNSUPPORTED)
    reported = unknown_block_verdict(science(extensions=[unknown_block(2, report), unknown_block(3, delete)]))
    assert (reported.bundle, reported.report) == (None, True)
    kept = unknown_block_verdict(science(extensions=[unknown_block(2, discard), unknown_block(3, 0), unknown_block(4, discard | report)]))
    assert kept.discarded == (2, 4) and kept.report and [b.number for b in kept.bundle.blocks] == [3, 1]


def test_discarding_the_integrity_block_that_stands_for_the_primary_crc_deletes_the_bundle():
    primary = replace(science().primary, crc_type=CRCType.NONE)
    bib = CanonicalBlock(11, 2, b"\x00", BlockFlag.DISCARD_IF_UNPROCESSABLE)
    verdict = unknown_block_verdict(Bundle(primary, (bib, payload_block(b"x"))))  # it raised BundleError, found by the agent's fuzz test
    assert (verdict.bundle, verdict.discarded, verdict.reason) == (None, (), ReasonCode.BLOCK_UNSUPPORTED)
    another = CanonicalBlock(11, 3, b"\x01")
    kept = unknown_block_verdict(Bundle(primary, (bib, another, payload_block(b"x"))))
    assert kept.discarded == (2,) and [b.number for b in kept.bundle.blocks] == [3, 1]  # the other still protects it
    assert unknown_block_verdict(Bundle(primary, (bib, payload_block(b"x"))), KNOWN_BLOCK_TYPES | {11}).discarded == ()


def test_known_types_are_the_rfcs_and_the_caller_may_know_more():
    assert KNOWN_BLOCK_TYPES == {1, 6, 7, 10}
    bundle = science(extensions=[unknown_block(2, BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE)])
    assert unknown_block_verdict(bundle).bundle is None
    assert unknown_block_verdict(bundle, KNOWN_BLOCK_TYPES | {192}).bundle == bundle


# --- lifetime and hop limit (RFC 9171 4.4.3, 5.5) -------------------------------------------------------

def test_age_from_the_clock_or_from_the_bundle_age_block():
    assert bundle_age(science(), NOW) == 5_000
    assert bundle_age(science(), CREATED.time - 10) == 0  # a clock behind the source's
    clockless = science(creation=CreationTimestamp(0, 3), extensions=[])
    aged = forwarded(clockless, None, 40_000)
    assert bundle_age(aged, NOW, residence_ms=2_000) == 42_000  # the block, whatever the clock says
    assert bundle_age(forwarded(science(extensions=[bundle_age_block(10, 2)]), None, 5), None, 1) == 16
    with pytest.raises(BundleError, match="age is unknown"):
        bundle_age(science())


def test_expiry_is_an_age_past_the_lifetime_or_past_a_shorter_override():
    bundle = science(lifetime=10_000)
    assert expiry_reason(bundle, CREATED.time + 10_000) is None  # not past yet
    assert expiry_reason(bundle, CREATED.time + 10_001) == ReasonCode.LIFETIME_EXPIRED
    assert expiry_reason(bundle, CREATED.time + 6_000, lifetime_override_ms=5_000) == ReasonCode.TRAFFIC_PARED
    assert expiry_reason(bundle, CREATED.time + 20_000, lifetime_override_ms=5_000) == ReasonCode.LIFETIME_EXPIRED
    clockless = science(creation=CreationTimestamp(0, 1), lifetime=1_000)
    assert expiry_reason(clockless, None, residence_ms=1_000) is None
    assert expiry_reason(clockless, None, residence_ms=1_001) == ReasonCode.LIFETIME_EXPIRED


def test_the_hop_limit_is_exceeded_when_the_count_passes_it():
    bundle = science(hop_limit=2)
    hops = [bundle]
    for _ in range(3):
        hops.append(forwarded(hops[-1], endpoint("homebase"), 0))
    assert [b.hop_count.count for b in hops] == [0, 1, 2, 3]
    assert [hop_limit_exceeded(b) for b in hops] == [False, False, False, True]
    assert not hop_limit_exceeded(science())


# --- forwarding (RFC 9171 5.4 step 4) ------------------------------------------------------------------

def test_forwarding_names_this_node_ages_the_bundle_and_counts_the_hop():
    bundle = science(creation=CreationTimestamp(0, 1), hop_limit=8)
    first = forwarded(bundle, endpoint("cobot-3"), 1_500)
    second = decode_bundle(encode_bundle(forwarded(decode_bundle(encode_bundle(first)), endpoint("homebase"), 500)))
    assert (first.previous_node, first.age, first.hop_count) == (endpoint("cobot-3"), 1_500, HopCount(8, 1))
    assert (second.previous_node, second.age, second.hop_count) == (endpoint("homebase"), 2_000, HopCount(8, 2))
    assert [b.type for b in second.blocks].count(BlockType.PREVIOUS_NODE) == 1 and second.blocks[0].type == BlockType.PREVIOUS_NODE
    assert second.primary == bundle.primary and second.payload == bundle.payload
    anonymous_hop = forwarded(second, None, 0)
    assert anonymous_hop.previous_node is None and anonymous_hop.hop_count == HopCount(8, 3)


def test_forwarding_keeps_every_block_encodable_at_the_64_bit_limits():
    """Found by the agent's fuzz test: an age near 2**64 grew past what CBOR encodes, and a block
    numbered 2**64 - 1 left no number above it for the Previous Node block."""
    aged = forwarded(science(extensions=[bundle_age_block(2**64 - 10, 2)]), None, 1_000)
    assert aged.age == 2**64 - 1  # past any lifetime all the same
    top = forwarded(science(extensions=[unknown_block(2**64 - 1, 0), unknown_block(2, 0)]), endpoint("homebase"), 0)
    assert [b.number for b in top.blocks] == [3, 2**64 - 1, 2, 1] and top.previous_node == endpoint("homebase")
    assert decode_bundle(encode_bundle(aged)) == aged and decode_bundle(encode_bundle(top)) == top


# --- fragmentation and reassembly (RFC 9171 5.8, 5.9) -----------------------------------------------------

def rich_bundle(payload_size=1000):
    payload = bytes(random.Random(1).randrange(256) for _ in range(payload_size))
    extensions = [unknown_block(2, BlockFlag.REPLICATE), unknown_block(3, 0), bundle_age_block(10, 4)]
    return science(payload=payload, hop_limit=5, extensions=extensions, flags=BundleFlag.REPORT_DELIVERY)


@pytest.mark.parametrize("max_size", [180, 181, 200, 222, 300, 333, 450, 700])
def test_fragments_fit_and_replicate_the_blocks_the_rfc_says(max_size):
    bundle = rich_bundle()
    pieces = fragment(bundle, max_size)
    assert len(pieces) > 1 and all(len(encode_bundle(p)) <= max_size for p in pieces)
    assert b"".join(p.payload for p in pieces) == bundle.payload
    offset = 0
    for index, piece in enumerate(pieces):
        p = piece.primary
        assert p.flags & BundleFlag.IS_FRAGMENT and (p.fragment_offset, p.total_adu_length) == (offset, 1000)
        assert p.flags & BundleFlag.REPORT_DELIVERY and p.creation == CREATED and p.source == COBOT
        numbers = [b.number for b in piece.blocks]
        assert numbers == ([2, 3, 4, 5, 1] if index == 0 else [2, 1])  # the first has every block, the rest those to replicate
        assert piece.id == BundleId(COBOT, CREATED, offset, len(piece.payload)) and piece.id.adu == bundle.id
        assert decode_bundle(encode_bundle(piece)) == piece
        offset += len(piece.payload)


@pytest.mark.parametrize("payload_size, rooms", [
    (30, range(20, 30)), (300, [*range(20, 30), *range(250, 262)]), (70000, (65530, 65535, 65536, 65540)),
])
def test_fragment_sizes_across_the_cbor_length_thresholds(payload_size, rooms):
    """Fragments whose payloads are near 24, 256 and 65536 bytes, where the byte string's head grows."""
    bundle = science(payload=bytes(range(256)) * (payload_size // 256) + b"\xaa" * (payload_size % 256))
    base = len(encode_bundle(science(payload=b"")))
    for room in rooms:
        pieces = fragment(bundle, base + room)
        assert len(pieces) > 1 and all(len(encode_bundle(p)) <= base + room for p in pieces)
        assert max(len(p.payload) for p in pieces) >= room - 14  # nothing lost but the fragment fields and the longer head
        assert reassemble(reversed(pieces)) == bundle


def test_a_bundle_that_fits_is_not_fragmented_and_one_that_must_not_be_is_refused():
    bundle = science()
    assert fragment(bundle, len(encode_bundle(bundle))) == [bundle]
    protected = science(flags=BundleFlag.MUST_NOT_FRAGMENT)
    with pytest.raises(BundleError, match="must not be fragmented"):
        fragment(protected, len(encode_bundle(protected)) - 1)
    with pytest.raises(BundleError, match="cannot hold a fragment"):
        fragment(bundle, 60)


def test_reassembly_from_fragments_in_any_order_with_duplicates_and_overlaps():
    bundle = rich_bundle()
    coarse, fine = fragment(bundle, 400), fragment(bundle, 190)
    shuffle = random.Random(7)
    for _ in range(20):
        received = coarse + fine[::2] + fine[:3]  # two fragmentations that overlap, some fragments twice
        shuffle.shuffle(received)
        assert reassemble(received) == bundle
    assert reassemble(fine[1:]) is None and reassemble(fine[:-1]) is None and reassemble([]) is None
    assert reassemble(fine[:4] + fine[5:]) is None
    assert reassemble(fine[4:5] + coarse) == bundle


def test_a_fragment_can_be_fragmented_again():
    bundle = rich_bundle()
    first, second = fragment(bundle, 700)
    again = fragment(second, 250)
    assert len(again) > 1 and again[0].primary.fragment_offset == second.primary.fragment_offset
    assert all(p.primary.total_adu_length == 1000 for p in again)
    assert reassemble([first, *again]) == bundle
    assert reassemble(again) is None


def test_reassembly_refuses_what_is_not_one_bundles_fragments():
    bundle = rich_bundle()
    other = fragment(science(payload=b"y" * 1000, creation=CreationTimestamp(CREATED.time, 8)), 400)
    with pytest.raises(BundleError, match="same bundle"):
        reassemble(fragment(bundle, 400) + other)
    with pytest.raises(BundleError, match="not a fragment"):
        reassemble([bundle])


# --- status reports (RFC 9171 6.1.1) -------------------------------------------------------------------

def test_a_status_report_of_a_bundle_in_its_rfc_form():
    report = status_report(science(), [Status.DELIVERED], ReasonCode.NO_INFO, NOW)
    record = encode_status_report(report)
    assert cbor.decode(record) == [1, [[[False], [False], [True], [False]], 0, [1, "//cobot-3/science"], [CREATED.time, 7]]]
    assert decode_status_report(record) == report and report.asserts(Status.DELIVERED) and not report.asserts(Status.RECEIVED)


def test_times_are_reported_only_for_asserted_statuses_of_bundles_that_ask():
    timed = science(flags=BundleFlag.STATUS_TIME | BundleFlag.REPORT_RECEPTION | BundleFlag.REPORT_FORWARDING)
    report = status_report(timed, [Status.RECEIVED, Status.FORWARDED], ReasonCode.NO_INFO, NOW)
    assert report.items == (StatusItem(True, NOW), StatusItem(True, NOW), StatusItem(), StatusItem())
    assert cbor.decode(encode_status_report(report))[1][0] == [[True, NOW], [True, NOW], [False], [False]]
    untimed = status_report(science(), [Status.RECEIVED], ReasonCode.NO_INFO, NOW)
    assert untimed.items[Status.RECEIVED] == StatusItem(True, None)


def test_a_report_on_a_fragment_names_its_offset_and_its_payload_length():
    piece = fragment(rich_bundle(), 400)[1]
    report = status_report(piece, [Status.DELETED], ReasonCode.LIFETIME_EXPIRED, NOW)
    content = cbor.decode(encode_status_report(report))[1]
    assert len(content) == 6 and content[4:] == [piece.primary.fragment_offset, len(piece.payload)]
    assert decode_status_report(encode_status_report(report)).subject == piece.id


@pytest.mark.parametrize("reason", list(ReasonCode) + [200])
@pytest.mark.parametrize("statuses", [[], [Status.RECEIVED], [Status.FORWARDED], [Status.DELIVERED], [Status.DELETED], list(Status)])
def test_status_reports_round_trip(reason, statuses):
    subject = science(flags=BundleFlag.STATUS_TIME)
    report = status_report(subject, statuses, reason, NOW + 1)
    assert decode_status_report(encode_status_report(report)) == report
    assert [report.asserts(s) for s in Status] == [s in statuses for s in Status]


def test_reason_codes_are_the_rfcs_table():
    assert [(c.value, c.name) for c in ReasonCode] == [
        (0, "NO_INFO"), (1, "LIFETIME_EXPIRED"), (2, "FORWARDED_UNIDIRECTIONAL"), (3, "TRANSMISSION_CANCELED"),
        (4, "DEPLETED_STORAGE"), (5, "DESTINATION_UNAVAILABLE"), (6, "NO_ROUTE"), (7, "NO_TIMELY_CONTACT"),
        (8, "BLOCK_UNINTELLIGIBLE"), (9, "HOP_LIMIT_EXCEEDED"), (10, "TRAFFIC_PARED"), (11, "BLOCK_UNSUPPORTED"),
    ]


def test_the_report_travels_as_an_administrative_record_that_asks_for_no_reports():
    report = status_report(science(), [Status.RECEIVED], ReasonCode.NO_INFO, NOW)
    carrier = make_bundle(endpoint("homebase"), endpoint("cobot-3"), encode_status_report(report), CreationTimestamp(NOW, 0), HOUR,
                          flags=BundleFlag.ADMIN_RECORD)
    received = decode_bundle(encode_bundle(carrier))
    assert received.primary.flags & BundleFlag.ADMIN_RECORD and decode_status_report(received.payload) == report


def test_extra_status_items_are_for_future_statuses():
    record = cbor.encode([1, [[[True], [False], [False], [False], [True, 5]], 4, [1, 0], [0, 3]]])
    report = decode_status_report(record)
    assert report.items[Status.RECEIVED] == StatusItem(True) and report.reason == ReasonCode.DEPLETED_STORAGE
    assert report.subject == BundleId(NULL_EID, CreationTimestamp(0, 3))


@pytest.mark.parametrize("record, message", [
    (b"\xff", "administrative record"),
    (cbor.encode([1]), r"\[type, content\]"),
    (cbor.encode([2, []]), "type 2"),
    (cbor.encode([1, [[[True]] * 4, 0, [1, 0]]]), "4 or 6 items"),
    (cbor.encode([1, [[[True]] * 4, 0, [1, 0], [0, 3], 5]]), "4 or 6 items"),
    (cbor.encode([1, [[[True]] * 3, 0, [1, 0], [0, 3]]]), "status items"),
    (cbor.encode([1, [[[True], [False, 5], [False], [False]], 0, [1, 0], [0, 3]]]), "asserted status only"),
    (cbor.encode([1, [[[True], [1], [False], [False]], 0, [1, 0], [0, 3]]]), "FORWARDED"),
    (cbor.encode([1, [[[True], [False], [True, -5], [False]], 0, [1, 0], [0, 3]]]), "DELIVERED time"),
    (cbor.encode([1, [[[True]] * 4, -1, [1, 0], [0, 3]]]), "reason code"),
    (cbor.encode([1, [[[True]] * 4, 0, [1, 0], [0, 3], "x", 5]]), "fragment offset"),
    (cbor.encode([1, [[[True]] * 4, 0, [9, 0], [0, 3]]]), "scheme code 9"),
])
def test_malformed_status_reports_are_refused(record, message):
    with pytest.raises(BundleError, match=message):
        decode_status_report(record)


def test_status_report_items_are_checked():
    with pytest.raises(BundleError, match="asserted status only"):
        StatusReport(science().id, 0, (StatusItem(False, 5), StatusItem(), StatusItem(), StatusItem()))
    with pytest.raises(BundleError, match="4 status items"):
        StatusReport(science().id, 0, (StatusItem(),))


def test_report_requests_follow_the_flags_and_need_a_report_to_endpoint():
    flags = {Status.RECEIVED: 0x004000, Status.FORWARDED: 0x010000, Status.DELIVERED: 0x020000, Status.DELETED: 0x040000}
    for status, flag in flags.items():
        bundle = science(flags=flag)
        assert [report_requested(bundle, s) for s in Status] == [s == status for s in Status]
        assert not report_requested(science(flags=flag, report_to=NULL_EID), status)


# --- bundle ids ------------------------------------------------------------------------------------------

def test_bundle_ids_find_duplicates():
    bundle = rich_bundle()
    seen = {decode_bundle(encode_bundle(bundle)).id: "stored"}
    assert bundle.id in seen and forwarded(bundle, endpoint("homebase"), 9).id in seen
    assert science(creation=CreationTimestamp(CREATED.time, 8)).id not in seen
    pieces = fragment(bundle, 400)
    ids = {piece.id for piece in pieces + pieces}
    assert len(ids) == len(pieces) and bundle.id not in ids and {i.adu for i in ids} == {bundle.id}


# --- fuzz -------------------------------------------------------------------------------------------------

def fuzz_seeds():
    """Valid bundles whose blocks mostly go without CRC, so that mutations get past the CRCs to the
    parsing and the rules."""
    open_blocks = dict(crc_type=CRCType.CRC16)
    return [
        encode_bundle(rich_bundle(60)),
        encode_bundle(science(payload=b"x", creation=CreationTimestamp(0, 1), hop_limit=3, **open_blocks)),
        encode_bundle(Bundle(replace(science().primary, crc_type=CRCType.NONE, destination=EID("ipn:4.2")), (
            CanonicalBlock(11, 2, b"", crc_type=CRCType.NONE), previous_node_block(EID("ipn:1.0"), 3, CRCType.NONE),
            hop_count_block(HopCount(4, 1), 4, CRCType.NONE), bundle_age_block(5, 5, CRCType.NONE), payload_block(b"abc", CRCType.NONE)))),
        encode_bundle(fragment(rich_bundle(300), 200)[1]),
        encode_status_report(status_report(science(flags=BundleFlag.STATUS_TIME), list(Status), 3, NOW)),
    ]


def mutate(data, rng):
    data = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        at = rng.randrange(len(data) + 1)
        kind = rng.randrange(6)
        if kind == 0 and data:
            data[min(at, len(data) - 1)] ^= 1 << rng.randrange(8)
        elif kind == 1 and data:
            data[min(at, len(data) - 1)] = rng.choice([0x00, 0x17, 0x18, 0x1B, 0x40, 0x5B, 0x60, 0x80, 0x9B, 0x9F, 0xA0, 0xC0, 0xF5, 0xF6, 0xFF])
        elif kind == 2:
            data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 9)))
        elif kind == 3:
            del data[at:at + rng.randint(1, 9)]
        elif kind == 4:
            data = data[:at]
        else:
            start = rng.randrange(len(data) + 1)
            data[at:at] = data[start:start + rng.randint(1, 40)]
    return bytes(data)


def test_fuzz_mutated_bundles_raise_only_bundle_errors_and_never_hang():
    rng = random.Random(9171)
    seeds = fuzz_seeds()
    outcomes = {"decoded": 0, "refused": 0}
    slowest = 0.0
    for _ in range(10000):
        data = mutate(rng.choice(seeds), rng)
        started = time.perf_counter()
        try:
            bundle = decode_bundle(data)
            unknown_block_verdict(bundle)
            encode_bundle(bundle)
            outcomes["decoded"] += 1
        except BundleError:
            outcomes["refused"] += 1
        try:
            decode_status_report(data)
        except BundleError:
            pass
        slowest = max(slowest, time.perf_counter() - started)
    assert outcomes["decoded"] >= 30 and outcomes["refused"] > 9000  # the mutations reach both ends
    assert slowest < 0.5


def test_fuzz_structural_mutations_of_crc_less_bundles():
    """Blocks rebuilt from decoded values with one value swapped, so that every rule is reached."""
    rng = random.Random(42)
    pool = [0, 1, 2, 7, 11, 255, 256, 2**64 - 1, -1, True, False, b"", b"\x82\x01\x00", "", "//a/", [], [1, 0], [2, [1, 2]], [0, 0], [[True]]]
    seed = decode_bundle(fuzz_seeds()[2])
    blocks = [value for value, _, _ in cbor.decode_array_items(encode_bundle(seed))[0]]
    accepted = 0
    for _ in range(3000):
        mutated = [list(block) for block in blocks]
        target = rng.choice(mutated)
        path = target
        while True:
            index = rng.randrange(len(path))
            if isinstance(path[index], list) and path[index] and rng.random() < 0.5:
                path[index] = list(path[index])
                path = path[index]
                continue
            path[index] = rng.choice(pool)
            break
        data = cbor.encode_indefinite_array(cbor.encode(block) for block in mutated)
        try:
            decode_bundle(data)
            accepted += 1
        except BundleError:
            pass
    assert accepted > 10
