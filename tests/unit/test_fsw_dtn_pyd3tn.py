"""Interoperability with pyD3TN 0.15.2 (µD3TN's Python package, the reference implementation):
bundles and status reports it serializes decode here, and what is encoded here it parses, byte for
byte the same where both follow RFC 9171.

Where pyD3TN departs from the RFC, fsw.dtn follows the RFC and the tests at the end say how:
it does not verify CRCs (so the tests have it compute them and compare), it rejects unknown block
types, its REPORT_DELETION flag is 0x400000 (RFC: 0x040000), its block flags 0x02, 0x04 and 0x10
are named discard, report and delete (RFC: report, delete, discard), it builds primary blocks
without CRC, and its status reports give times in seconds (RFC: DTN time, ms) and, for a
fragment, the total ADU length where the RFC asks for the fragment's payload length.

This file is the one place pyD3TN enters (it is a test dependency only).
"""

import asyncio
import socket
import threading
from dataclasses import replace
from datetime import timedelta

import pytest
from pyd3tn import bundle7 as p7
from pyd3tn.helpers import DTN_EPOCH
from pyd3tn.mtcp import MTCPConnection, MTCPSocket

from fsw.dtn import cbor
from fsw.dtn.bundle import (
    EID, NULL_EID, BlockFlag, Bundle, BundleError, BundleFlag, CanonicalBlock, CreationTimestamp, HopCount, ReasonCode,
    Status, StatusItem, decode_bundle, decode_status_report, encode_bundle, encode_status_report, endpoint, forwarded,
    fragment, make_bundle, reassemble, report_requested, status_report, unknown_block_verdict,
)
from fsw.dtn.agent import Agent
from fsw.dtn.mtcp import MtcpServer, send_bundles
from fsw.dtn.mtcp_cl import MtcpConvergence
from fsw.dtn.store import BundleStore

CREATED_MS = 800_000_000_123  # DTN time
COBOT, EARTH = "dtn://cobot-3/science", "dtn://earth/science"
AGREED_FLAGS = p7.BundleProcFlag.REPORT_RECEPTION | p7.BundleProcFlag.REPORT_FORWARDING | p7.BundleProcFlag.REPORT_DELIVERY | p7.BundleProcFlag.REPORT_STATUS_TIME


def dtn_datetime(ms):
    return DTN_EPOCH + timedelta(milliseconds=ms)


def theirs(**options):
    """A bundle as pyD3TN builds it (its lifetime and bundle age are in seconds)."""
    options.setdefault("creation_timestamp", dtn_datetime(CREATED_MS))
    options.setdefault("sequence_number", 4)
    return p7.create_bundle7(options.pop("source", COBOT), options.pop("destination", EARTH), options.pop("payload", b"spectrum"), **options)


def ours(**options):
    options.setdefault("report_to", endpoint("cobot-3"))
    creation = options.pop("creation", CreationTimestamp(CREATED_MS, 4))
    return make_bundle(EID(COBOT), EID(EARTH), options.pop("payload", b"spectrum"), creation, options.pop("lifetime", 3_600_000), **options)


CRC_PAIRS = [(primary, canonical) for primary in (p7.CRCType.CRC16, p7.CRCType.CRC32) for canonical in p7.CRCType]


# --- pyD3TN -> fsw.dtn ------------------------------------------------------------------------------

@pytest.mark.parametrize("primary_crc, canonical_crc", CRC_PAIRS)
def test_their_bundles_decode_here_and_encode_back_to_the_same_bytes(primary_crc, canonical_crc):
    wire = bytes(theirs(report_to_eid="dtn://cobot-3/", lifetime=3600, flags=AGREED_FLAGS, hop_limit=16, hop_count=2, bundle_age=1.5,
                        previous_node_eid="dtn://homebase/", crc_type_primary=primary_crc, crc_type_canonical=canonical_crc))
    bundle = decode_bundle(wire)  # every CRC verified
    p = bundle.primary
    assert (p.source, p.destination, p.report_to) == (EID(COBOT), EID(EARTH), endpoint("cobot-3"))
    assert (p.creation, p.lifetime, p.crc_type) == (CreationTimestamp(CREATED_MS, 4), 3_600_000, primary_crc)
    assert p.flags == BundleFlag.REPORT_RECEPTION | BundleFlag.REPORT_FORWARDING | BundleFlag.REPORT_DELIVERY | BundleFlag.STATUS_TIME
    assert (bundle.hop_count, bundle.age, bundle.previous_node) == (HopCount(16, 2), 1500, endpoint("homebase"))
    assert bundle.payload == b"spectrum" and {b.crc_type for b in bundle.blocks} == {canonical_crc}
    assert encode_bundle(bundle) == wire  # both encode deterministically


def test_their_ipn_eids_anonymous_report_to_and_clockless_bundles():
    wire = bytes(theirs(source="ipn:3.1", destination="ipn:200.5", creation_timestamp=0, sequence_number=77, bundle_age=2))
    bundle = decode_bundle(wire)
    assert (bundle.primary.source, bundle.primary.destination, bundle.primary.report_to) == (EID("ipn:3.1"), EID("ipn:200.5"), NULL_EID)
    assert bundle.primary.creation == CreationTimestamp(0, 77) and bundle.age == 2000
    assert encode_bundle(bundle) == wire


def test_their_fragments_decode_and_reassemble_here():
    adu = bytes(range(200))
    pieces = [
        decode_bundle(bytes(theirs(payload=adu[at:at + 80], flags=p7.BundleProcFlag.IS_FRAGMENT, fragment_offset=at, total_adu_length=len(adu))))
        for at in (160, 0, 80)
    ]
    assert [(p.id.fragment_offset, p.id.fragment_length) for p in pieces] == [(160, 40), (0, 80), (80, 80)]
    whole = reassemble(pieces)
    assert whole.payload == adu and not whole.primary.flags & BundleFlag.IS_FRAGMENT
    assert encode_bundle(whole) == bytes(theirs(payload=adu))


def test_their_status_reports_decode_here():
    subject = theirs()
    record = p7.BundleStatusReport.from_bundle(p7.StatusCode.RECEIVED_BUNDLE | p7.StatusCode.DELETED_BUNDLE, p7.ReasonCode.LIFETIME_EXPIRDE, subject)
    report = decode_status_report(record.data)
    assert report == status_report(decode_bundle(bytes(subject)), [Status.RECEIVED, Status.DELETED], ReasonCode.LIFETIME_EXPIRED, 0)
    assert encode_status_report(report) == record.data


# --- fsw.dtn -> pyD3TN -------------------------------------------------------------------------------

@pytest.mark.parametrize("primary_crc, canonical_crc", CRC_PAIRS)
def test_they_parse_our_bundles_and_compute_the_same_crcs(primary_crc, canonical_crc):
    bundle = forwarded(ours(creation=CreationTimestamp(0, 9), hop_limit=5, crc_type=primary_crc), endpoint("cobot-3"), 2_500)
    bundle = Bundle(bundle.primary, tuple(replace(b, crc_type=canonical_crc) for b in bundle.blocks))
    parsed = p7.Bundle.parse(encode_bundle(bundle))
    p = parsed.primary_block
    assert (str(p.source), str(p.destination), str(p.report_to)) == (COBOT, EARTH, "dtn://cobot-3/")
    assert (tuple(p.creation_time), p.lifetime, p.crc_type) == ((0, 9), 3_600_000, primary_crc)
    assert parsed.payload_block.data == b"spectrum"
    by_type = {b.block_type: b for b in parsed.blocks}
    assert cbor.decode(by_type[p7.BlockType.BUNDLE_AGE].data) == 2_500
    assert cbor.decode(by_type[p7.BlockType.HOP_COUNT].data) == [5, 1]
    assert p7.EID.from_cbor(cbor.decode(by_type[p7.BlockType.PREVIOUS_NODE].data)) == p7.EID("dtn://cobot-3/")
    # pyD3TN does not check CRCs when parsing: it is asked to compute them, and agrees with what we sent
    assert p.calculate_crc() == p.crc_provided
    for block in (*parsed.blocks, parsed.payload_block):
        assert block.crc_type == canonical_crc
        if canonical_crc != p7.CRCType.NONE:
            assert block.calculate_crc() == block.crc_provided


def test_they_parse_our_fragments():
    pieces = fragment(ours(payload=bytes(range(256)) * 4), 300)
    parsed = [p7.Bundle.parse(encode_bundle(piece)) for piece in pieces]
    assert [(b.primary_block.fragment_offset, b.primary_block.total_payload_length) for b in parsed] == [
        (piece.primary.fragment_offset, 1024) for piece in pieces]
    assert all(b.is_fragmented for b in parsed)
    assert b"".join(b.payload_block.data for b in parsed) == bytes(range(256)) * 4


def test_they_parse_our_status_reports():
    subject = ours()
    report = status_report(subject, [Status.FORWARDED], ReasonCode.NO_INFO, 0)
    record = p7.Bundle.parse_administrative_record(encode_status_report(report))
    assert record["record_type"] == p7.RecordType.BUNDLE_STATUS_REPORT
    info, reason, source, creation = record["record_data"]
    assert info == [[False], [True], [False], [False]] and reason == p7.ReasonCode.NO_INFO
    assert (str(source), creation) == (COBOT, [CREATED_MS, 4])


def test_the_reason_codes_agree_but_pyd3tn_lacks_block_unsupported():
    assert {c.value for c in p7.ReasonCode} == {c.value for c in ReasonCode} - {ReasonCode.BLOCK_UNSUPPORTED}
    report = status_report(ours(), [Status.DELETED], ReasonCode.BLOCK_UNSUPPORTED, 0)
    assert p7.Bundle.parse_administrative_record(encode_status_report(report))["record_data"][1] == 11


# --- where pyD3TN departs from RFC 9171 ----------------------------------------------------------------

def test_pyd3tn_does_not_verify_crcs_we_do():
    wire = bytearray(encode_bundle(ours()))
    wire[-2] ^= 0x01  # the payload block's CRC
    p7.Bundle.parse(bytes(wire))  # accepted
    with pytest.raises(BundleError, match="CRC mismatch"):
        decode_bundle(bytes(wire))


def test_pyd3tn_rejects_unknown_block_types_we_follow_their_flags():
    bundle = ours(extensions=[CanonicalBlock(192, 2, b"opaque", BlockFlag.DISCARD_IF_UNPROCESSABLE)])
    with pytest.raises(ValueError, match="192"):
        p7.Bundle.parse(encode_bundle(bundle))
    verdict = unknown_block_verdict(decode_bundle(encode_bundle(bundle)))
    assert verdict.discarded == (2,) and verdict.bundle.blocks == bundle.blocks[1:]


def test_pyd3tn_report_deletion_flag_is_not_the_rfcs():
    assert p7.BundleProcFlag.REPORT_DELETION == 0x400000 and BundleFlag.REPORT_DELETION == 0x040000
    received = decode_bundle(bytes(theirs(flags=p7.BundleProcFlag.REPORT_DELETION, report_to_eid="dtn://cobot-3/")))
    assert int(received.primary.flags) == 0x400000  # an unassigned bit to the RFC: kept, and ignored
    assert not report_requested(received, Status.DELETED)
    parsed = p7.Bundle.parse(encode_bundle(ours(flags=BundleFlag.REPORT_DELETION)))
    assert int(parsed.primary_block.bundle_proc_flags) == 0x040000 and not parsed.primary_block.has_flag(p7.BundleProcFlag.REPORT_DELETION)


def test_pyd3tn_block_flags_are_named_otherwise_than_the_rfcs():
    assert (p7.BlockProcFlag.MUST_BE_REPLICATED, BlockFlag.REPLICATE) == (0x01, 0x01)  # the one that agrees
    meaning_here = {  # pyD3TN's name -> what its bit means in RFC 9171 4.2.4
        p7.BlockProcFlag.DISCARD_IF_UNPROC: BlockFlag.REPORT_IF_UNPROCESSABLE,  # 0x02
        p7.BlockProcFlag.REPORT_IF_UNPROC: BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE,  # 0x04
        p7.BlockProcFlag.DELETE_BUNDLE_IF_UNPROC: BlockFlag.DISCARD_IF_UNPROCESSABLE,  # 0x10
    }
    for theirs_flag, rfc_flag in meaning_here.items():
        assert int(theirs_flag) == int(rfc_flag)
    # a block pyD3TN marks "report if unprocessable" deletes its bundle here, as the RFC reads the bit
    unknown = p7.CanonicalBlock(192, b"opaque", block_number=2, block_proc_flags=p7.BlockProcFlag.REPORT_IF_UNPROC)
    bundle = theirs()
    wire = bytes(p7.Bundle(bundle.primary_block, bundle.payload_block, [unknown]))
    verdict = unknown_block_verdict(decode_bundle(wire))
    assert verdict.bundle is None and not verdict.report and verdict.reason == ReasonCode.BLOCK_UNSUPPORTED
    assert decode_bundle(wire).block(192).flags == BlockFlag.DELETE_BUNDLE_IF_UNPROCESSABLE


def test_pyd3tn_builds_primary_blocks_without_crc_we_refuse_them():
    wire = bytes(theirs(crc_type_primary=p7.CRCType.NONE))
    p7.Bundle.parse(wire)
    with pytest.raises(BundleError, match="needs a CRC"):
        decode_bundle(wire)


def test_pyd3tn_status_report_times_are_seconds():
    subject = theirs(flags=p7.BundleProcFlag.REPORT_STATUS_TIME | p7.BundleProcFlag.REPORT_RECEPTION)
    at_ms = CREATED_MS + 2_000
    record = p7.BundleStatusReport.from_bundle(p7.StatusCode.RECEIVED_BUNDLE, p7.ReasonCode.NO_INFO, subject, time=dtn_datetime(at_ms))
    report = decode_status_report(record.data)
    assert report.items[Status.RECEIVED] == StatusItem(True, round(at_ms / 1000))  # seconds; the RFC's DTN time is ms
    ours_report = status_report(decode_bundle(bytes(subject)), [Status.RECEIVED], ReasonCode.NO_INFO, at_ms)
    assert ours_report.items[Status.RECEIVED] == StatusItem(True, at_ms)


def test_pyd3tn_reports_on_a_fragment_carry_the_total_length():
    subject = theirs(payload=b"x" * 40, flags=p7.BundleProcFlag.IS_FRAGMENT, fragment_offset=40, total_adu_length=100)
    record = p7.BundleStatusReport.from_bundle(p7.StatusCode.DELIVERED_BUNDLE, p7.ReasonCode.NO_INFO, subject)
    theirs_subject = decode_status_report(record.data).subject
    assert (theirs_subject.fragment_offset, theirs_subject.fragment_length) == (40, 100)  # the RFC: the fragment's 40
    ours_subject = status_report(decode_bundle(bytes(subject)), [Status.DELIVERED], ReasonCode.NO_INFO, 0).subject
    assert (ours_subject.fragment_offset, ours_subject.fragment_length) == (40, 40)
    assert ours_subject == decode_bundle(bytes(subject)).id


# --- MTCP, µD3TN's convergence layer -------------------------------------------------------------

def test_their_mtcp_client_sends_a_bundle_that_is_received_here():
    async def run():
        got = []
        server = MtcpServer(lambda peer, bundle: got.append(bundle))
        port = await server.start("127.0.0.1", 0)

        def client():
            with MTCPConnection("127.0.0.1", port, timeout=5) as conn:
                conn.send_bundle(bytes(theirs(report_to_eid="dtn://cobot-3/", lifetime=3600)))
        await asyncio.to_thread(client)
        for _ in range(200):
            if got:
                break
            await asyncio.sleep(0.01)
        await server.close()
        return got
    (wire,) = asyncio.run(run())
    assert decode_bundle(wire).payload == b"spectrum"


def test_a_bundle_sent_from_here_is_received_by_their_mtcp_socket():
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]
    received = []

    def serve():
        conn, _ = listener.accept()
        received.append(MTCPSocket(conn, timeout=5).recv_bundle())
        conn.close()
    thread = threading.Thread(target=serve)
    thread.start()
    asyncio.run(send_bundles("127.0.0.1", port, [encode_bundle(ours())]))
    thread.join(timeout=10)
    listener.close()
    (wire,) = received
    assert p7.Bundle.parse(wire).payload_block.data == b"spectrum"


def test_an_mtcp_client_is_a_contact_of_earth_that_sends_in_and_takes_its_answers_on_the_same_connection():
    """pyD3TN's client names itself by its bundles' source; a bundle Earth holds for it goes back
    on its connection, and Earth lets go of it once the kernel has it (MTCP has no acknowledgement)."""
    async def run():
        earth = Agent("earth", BundleStore(":memory:", 1_000_000), lambda peer, frame: None, lambda bundle: None)
        now = [CREATED_MS + 1000]
        cl = MtcpConvergence(earth, lambda: now[0])
        port = await cl.start("127.0.0.1", 0)
        answers = []

        def client():
            with MTCPConnection("127.0.0.1", port, timeout=10) as conn:
                conn.send_bundle(bytes(theirs(source="dtn://gs1/app", destination="dtn://cobot-3/mission", lifetime=3600)))
                answers.append(conn.recv_bundle())
        thread = asyncio.ensure_future(asyncio.to_thread(client))
        for _ in range(500):
            if "gs1" in earth.contacts:
                break
            await asyncio.sleep(0.01)
        held_for_cobot = [h.destination for h in earth.held()]
        earth.submit("ops", EID("dtn://gs1/app"), b"answer", now[0], 3_600_000)
        for _ in range(500):
            earth.tick(now[0])
            now[0] += 100
            if thread.done() and earth.counters.forwarded:
                break
            await asyncio.sleep(0.01)
        await thread
        await cl.close()
        return earth, held_for_cobot, answers
    earth, held_for_cobot, (answer,) = asyncio.run(run())
    assert held_for_cobot == ["dtn://cobot-3/mission"]  # stored to go on, the MTCP peer is no route to it
    assert p7.Bundle.parse(answer).payload_block.data == b"answer"
    assert earth.counters.forwarded == 1 and [h.destination for h in earth.held()] == ["dtn://cobot-3/mission"]
    assert "gs1" not in earth.contacts  # the connection closed: a contact lost
