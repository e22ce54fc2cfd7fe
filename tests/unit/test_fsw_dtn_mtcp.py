"""MTCP framing: bundles cut from a stream whatever its segments, and what is not MTCP refused."""

import asyncio

import pytest

from fsw.dtn.mtcp import MtcpDecoder, MtcpError, MtcpServer, encode, send_bundles

SIZES = (0, 1, 23, 24, 255, 256, 65535, 65536, 70000)  # around each CBOR length form


def test_bundles_come_out_whole_however_the_stream_is_cut():
    bundles = [bytes([i % 251]) * n for i, n in enumerate(SIZES)]
    stream = b"".join(encode(b) for b in bundles)
    for step in (1, 7, 1000, len(stream)):
        decoder, out = MtcpDecoder(), []
        for i in range(0, len(stream), step):
            out += decoder.feed(stream[i:i + step])
        assert out == bundles and decoder.pending == 0


@pytest.mark.parametrize("junk, what", [
    (b"\x82\x01\x02", "not the head"),  # an array, not a byte string
    (b"\x5f\x41\x00\xff", "not the head"),  # indefinite-length byte string
    (b"\x1c", "not the head"),  # reserved additional information
    (b"\x5a\x01\x00\x00\x01", "more than"),  # 16 MiB + 1
])
def test_what_is_not_mtcp_ends_the_stream(junk, what):
    with pytest.raises(MtcpError, match=what):
        MtcpDecoder().feed(encode(b"fine") + junk)


def test_the_server_hands_on_each_bundle_and_closes_a_stream_that_is_not_mtcp():
    async def run():
        got = []
        server = MtcpServer(lambda peer, bundle: got.append(bundle))
        port = await server.start("127.0.0.1", 0)
        await send_bundles("127.0.0.1", port, [b"one", b"two" * 1000])
        _, writer = await asyncio.open_connection("127.0.0.1", port)
        writer.write(b"\x82\x01\x02")  # a CBOR array: not a bundle (HTTP would be: "G" heads a 7-byte string)
        await writer.drain()
        for _ in range(100):
            if len(got) == 2 and server.rejected == 1:
                break
            await asyncio.sleep(0.01)
        writer.close()
        await server.close()
        return got, server.rejected
    assert asyncio.run(run()) == ([b"one", b"two" * 1000], 1)
