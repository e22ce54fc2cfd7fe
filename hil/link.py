"""The lockstep link: the simulator and each Cobot host exchange their one message per step each
way over a TCP connection of their own, beside Zenoh.

The step's round trip is on the critical path of every step, and between two idle processes
(600-byte messages, back to back) it took 122-125 us through Zenoh (a put, Zenoh's threads on
both sides, a ring channel) against 23 us over loopback TCP read straight by the waiting thread;
a step of 6 Cobots takes about 600 us. Zenoh still carries everything else, and finds the link: the simulator answers
its port on `sim/lockstep` (`offer`), a host asks for it there and connects to the router's
machine, where the simulator runs. TCP works the same between two machines as on one.

Each message is a frame: its length (4 bytes, little endian) and its payload. A host's first
frame is its name. `SimLinks` is the simulator's end: one listening socket and every host's
connection in one selector, never blocking on a host; a host that is not reading has its new
steps dropped once its connection's buffer is full (its Cobots leave the barrier as a silent
host's do). `HostLink` is a host's end: it blocks until a step arrives and takes the newest,
so a host that fell behind skips to the present step.
"""

from __future__ import annotations

import logging
import selectors
import socket
import struct
from typing import Callable

log = logging.getLogger("link")

HEADER = struct.Struct("<I")
MAX_FRAME = 1 << 24  # 16 MiB: far beyond a batch of 199 Cobots (about 40 kB); a larger length is garbage
MAX_NAME = 64
READ_CHUNK = 1 << 20


class LinkError(ValueError):
    """A peer sent what is not a lockstep frame (a length beyond MAX_FRAME, a bad name)."""


def frame(payload: bytes) -> bytes:
    return HEADER.pack(len(payload)) + payload


def split_frames(buffer: bytearray) -> list[bytes]:
    """Remove the complete frames from the front of `buffer` and return their payloads; a partial
    frame stays for the next read."""
    payloads, at, end = [], 0, len(buffer)
    while end - at >= HEADER.size:
        (size,) = HEADER.unpack_from(buffer, at)
        if size > MAX_FRAME:
            raise LinkError(f"frame of {size} bytes announced (at most {MAX_FRAME})")
        if end - at - HEADER.size < size:
            break
        at += HEADER.size
        payloads.append(bytes(buffer[at:at + size]))
        at += size
    del buffer[:at]
    return payloads


def host_name_of(payload: bytes) -> str:
    """The host name a connection's first frame carries."""
    try:
        name = payload.decode("ascii")
    except UnicodeDecodeError:
        raise LinkError("host name is not ASCII") from None
    if not 0 < len(name) <= MAX_NAME or not name.isprintable() or "/" in name:
        raise LinkError(f"bad host name {name!r}")
    return name


def _no_delay(sock: socket.socket) -> None:
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


class HostLink:
    """A host's end of its lockstep link: blocking, for the host's one stepping thread."""

    def __init__(self, sock: socket.socket):
        self._sock = sock
        self._buffer = bytearray()

    @classmethod
    def connect(cls, address: tuple[str, int], name: str, timeout_s: float = 5.0) -> "HostLink":
        """Connect to the simulator at `address` and say which host this is; OSError if it cannot."""
        sock = socket.create_connection(address, timeout=timeout_s)
        sock.settimeout(None)
        _no_delay(sock)
        sock.sendall(frame(name.encode("ascii")))
        return cls(sock)

    def take(self) -> bytes | None:
        """The newest step sent, waiting for one; None once the link is closed (by either end, or
        by `close` from another thread) or the simulator sent garbage."""
        buffer = self._buffer
        while True:
            try:
                payloads = split_frames(buffer)
            except LinkError as exc:
                log.error("lockstep link: %s; closing it", exc)
                self.close()
                return None
            if payloads:
                return payloads[-1]
            try:
                data = self._sock.recv(READ_CHUNK)
            except OSError:
                return None
            if not data:
                return None
            buffer += data

    def put(self, payload: bytes) -> bool:
        """Send the host's answer; False if the link is closed."""
        try:
            self._sock.sendall(frame(payload))
            return True
        except OSError:
            return False

    def close(self) -> None:
        """Close the link; a thread blocked in `take` returns None."""
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._sock.close()


class _Connection:
    def __init__(self, sock: socket.socket):
        self.sock = sock
        self.host: str | None = None  # known from the first frame
        self.inbound = bytearray()
        self.outbound = b""  # the unsent rest of a frame the socket took only in part


class SimLinks:
    """The simulator's end: accepts hosts and exchanges frames with them, never blocking.

    `wait` (the simulator's only blocking call) returns when something arrived, `wake` was called
    (any thread: the Zenoh arrivals the simulator also waits for) or the time-out passed; it calls
    `on_message(host, payload)` for every frame of a host, and `on_link(host, up)` when a host's
    link comes up (its first frame) or goes down. A host that connects again under its name
    replaces its old link."""

    def __init__(self, on_message: Callable[[str, bytes], None], on_link: Callable[[str, bool], None],
                 address: tuple[str, int] = ("127.0.0.1", 0)):
        self.on_message = on_message
        self.on_link = on_link
        self.dropped_steps = 0  # steps not sent: no link to the host, or its buffer full
        self.bad_links = 0  # connections closed for garbage
        self._selector = selectors.DefaultSelector()
        self._listener = socket.create_server(address, backlog=64)
        self._listener.setblocking(False)
        self._selector.register(self._listener, selectors.EVENT_READ, None)
        self._woken, self._waker = socket.socketpair()
        for end in (self._woken, self._waker):
            end.setblocking(False)
        self._selector.register(self._woken, selectors.EVENT_READ, None)
        self._by_host: dict[str, _Connection] = {}

    @property
    def port(self) -> int:
        return self._listener.getsockname()[1]

    @property
    def hosts(self) -> list[str]:
        return list(self._by_host)

    def wake(self) -> None:
        try:
            self._waker.send(b"w")
        except (BlockingIOError, OSError):
            pass  # woken already: the pair's buffer holds wake-ups not taken yet

    def send(self, host: str, payload: bytes) -> bool:
        """Send a step to `host`; False (counted) if it has no link or its link is still backed up."""
        conn = self._by_host.get(host)
        if conn is None or not self._flush(conn):
            self.dropped_steps += 1
            return False
        conn.outbound = frame(payload)
        self._flush(conn)
        return True

    def _flush(self, conn: _Connection) -> bool:
        """Send what is left of the last frame; True once nothing is left."""
        if conn.outbound:
            try:
                sent = conn.sock.send(conn.outbound)
            except BlockingIOError:
                return False
            except OSError:
                self._close(conn)
                return False
            conn.outbound = conn.outbound[sent:]
        return not conn.outbound

    def wait(self, timeout_s: float) -> None:
        for key, _ in self._selector.select(max(timeout_s, 0.0)):
            if key.fileobj is self._listener:
                self._accept()
            elif key.fileobj is self._woken:
                try:
                    while self._woken.recv(4096):
                        pass
                except BlockingIOError:
                    pass
            else:
                self._read(key.data)

    def _accept(self) -> None:
        while True:
            try:
                sock, _ = self._listener.accept()
            except BlockingIOError:
                return
            sock.setblocking(False)
            _no_delay(sock)
            conn = _Connection(sock)
            self._selector.register(sock, selectors.EVENT_READ, conn)

    def _read(self, conn: _Connection) -> None:
        try:
            data = conn.sock.recv(READ_CHUNK)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._close(conn)
            return
        conn.inbound += data
        try:
            payloads = split_frames(conn.inbound)
            if payloads and conn.host is None:
                self._greet(conn, host_name_of(payloads.pop(0)))
        except LinkError as exc:
            self.bad_links += 1
            log.warning("lockstep link from %s closed: %s", conn.host or "a new host", exc)
            self._close(conn)
            return
        host = conn.host
        if host is not None:
            for payload in payloads:
                self.on_message(host, payload)

    def _greet(self, conn: _Connection, host: str) -> None:
        old = self._by_host.get(host)
        if old is not None:
            log.warning("%s connected again: its old lockstep link is closed", host)
            self._close(old)
        conn.host = host
        self._by_host[host] = conn
        self.on_link(host, True)

    def _close(self, conn: _Connection) -> None:
        if conn.sock.fileno() < 0:
            return
        self._selector.unregister(conn.sock)
        conn.sock.close()
        if conn.host is not None and self._by_host.get(conn.host) is conn:
            del self._by_host[conn.host]
            self.on_link(conn.host, False)

    def close(self) -> None:
        """Close the listening socket and every connection (the simulator is stopping: nothing is
        reported to `on_link`)."""
        if self._listener.fileno() < 0:
            return  # closed already
        for key in list(self._selector.get_map().values()):
            key.fileobj.close()
        self._selector.close()
        self._by_host.clear()
        self._waker.close()
