"""MTCP, the minimal TCP convergence layer of µD3TN (and of DTN daemons that speak it): each
bundle on the stream as one CBOR byte string, nothing else, in each direction.

`MtcpDecoder` cuts a stream into bundles whatever the segments it arrives in; anything on the
stream that is not a definite-length CBOR byte string, or one beyond the size limit, ends the
connection (the stream cannot be resynchronised). `MtcpServer` and `send_bundles` are the thin
asyncio wrappers.
"""

from __future__ import annotations

import asyncio
from typing import Awaitable, Callable, Iterable

from fsw.dtn import cbor

MAX_BUNDLE_BYTES = 16 * 1024 * 1024
BYTE_STRING = 2  # CBOR major type
READ_BYTES = 65536


class MtcpError(ValueError):
    """The stream is not MTCP; the message says what came instead."""


def encode(bundle: bytes) -> bytes:
    return cbor.encode(bundle)


class MtcpDecoder:
    def __init__(self, limit: int = MAX_BUNDLE_BYTES):
        self.limit = limit
        self._buffer = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        """The bundles completed by `data`; MtcpError when the stream stops being MTCP."""
        self._buffer += data
        out = []
        while self._buffer:
            head = self._buffer[0]
            major, info = head >> 5, head & 0x1F
            if major != BYTE_STRING or info > 27:
                raise MtcpError(f"byte 0x{head:02x}: not the head of a definite-length CBOR byte string")
            size = 0 if info < 24 else 1 << (info - 24)
            if len(self._buffer) < 1 + size:
                break
            length = info if info < 24 else int.from_bytes(self._buffer[1:1 + size], "big")
            if length > self.limit:
                raise MtcpError(f"a bundle of {length} bytes: more than the {self.limit} this node takes")
            end = 1 + size + length
            if len(self._buffer) < end:
                break
            out.append(bytes(self._buffer[1 + size:end]))
            del self._buffer[:end]
        return out

    @property
    def pending(self) -> int:
        """Bytes of a bundle not complete yet."""
        return len(self._buffer)


class MtcpSession:
    """One MTCP connection, either way: it carries bundles both ways (as pyD3TN's client and
    µD3TN's links do); `peer` is the far socket's address."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, limit: int = MAX_BUNDLE_BYTES):
        self.reader, self.writer = reader, writer
        host, port = writer.get_extra_info("peername")[:2]
        self.peer = f"{host}:{port}"
        self.decoder = MtcpDecoder(limit)

    def send(self, bundle: bytes) -> None:
        self.writer.write(encode(bundle))

    async def drain(self) -> None:
        """Wait until what was sent is in the kernel's hands; ConnectionError if the peer has gone."""
        await self.writer.drain()

    async def serve(self, on_bundle: OnBundle) -> bool:
        """Hand each bundle received to `on_bundle(self, bundle)` until the peer closes; False if
        the stream stopped being MTCP (the connection is closed either way)."""
        try:
            while data := await self.reader.read(READ_BYTES):
                for bundle in self.decoder.feed(data):
                    result = on_bundle(self, bundle)
                    if result is not None:
                        await result
            return True
        except MtcpError:
            return False
        except ConnectionError:
            return True  # the peer went away mid-bundle: what it sent whole was handed on
        finally:
            self.writer.close()


OnBundle = Callable[[MtcpSession, bytes], Awaitable[None] | None]


class MtcpServer:
    """Accepts MTCP connections and hands each bundle received to `on_bundle(session, bundle)`,
    `on_open(session)` and `on_close(session)` when a connection comes and goes."""

    def __init__(self, on_bundle: OnBundle, limit: int = MAX_BUNDLE_BYTES,
                 on_open: Callable[[MtcpSession], None] = lambda session: None,
                 on_close: Callable[[MtcpSession], None] = lambda session: None):
        self.on_bundle = on_bundle
        self.on_open, self.on_close = on_open, on_close
        self.limit = limit
        self.rejected = 0  # connections closed because the stream was not MTCP
        self._server: asyncio.Server | None = None

    async def start(self, host: str, port: int) -> int:
        """Listen; the port bound (`port` 0: any free one)."""
        self._server = await asyncio.start_server(self._connection, host, port)
        return self._server.sockets[0].getsockname()[1]

    async def _connection(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        session = MtcpSession(reader, writer, self.limit)
        self.on_open(session)
        try:
            if not await session.serve(self.on_bundle):
                self.rejected += 1
        finally:
            self.on_close(session)

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()


async def send_bundles(host: str, port: int, bundles: Iterable[bytes]) -> None:
    """Open an MTCP connection, send the bundles, and close it once they are written."""
    _, writer = await asyncio.open_connection(host, port)
    try:
        for bundle in bundles:
            writer.write(encode(bundle))
        await writer.drain()
    finally:
        writer.close()
        await writer.wait_closed()
