"""Zenoh transport: the only module that imports zenoh.

Every process talks to the launcher's Zenoh router through one `Transport`. Zenoh delivers
samples on its own threads; the callbacks here do nothing but hand the key and the bytes to the
asyncio loop (`call_soon_threadsafe`), because one slow callback would delay every other
subscriber of the session, or, for data the loop reads once per step anyway, append them to an
`Inbox` without waking the loop. Everything declared is remembered and undeclared by `close()`, which
every process calls on every exit path: a session with live callback subscribers hangs at exit.
"""

from __future__ import annotations

import asyncio
import json
from collections import deque
from typing import Callable

import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"

Handler = Callable[[str, bytes], None]
PresenceHandler = Callable[[str, bool], None]


def _config(mode: str, endpoint: str) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    if mode == "router":
        config.insert_json5("listen/endpoints", json.dumps([endpoint]))
        config.insert_json5("connect/endpoints", "[]")
    else:
        config.insert_json5("connect/endpoints", json.dumps([endpoint]))
        # A client that cannot reach the router must fail fast and say so, not wait forever.
        config.insert_json5("connect/timeout_ms", "5000")
        config.insert_json5("connect/exit_on_failure", "true")
    return config


class TransportError(RuntimeError):
    """The Zenoh session could not be opened (router unreachable, bad endpoint)."""


class Publisher:
    """A declared publisher on one key; `put` is cheap and thread-safe."""

    def __init__(self, publisher: zenoh.Publisher):
        self._publisher = publisher

    def put(self, payload: bytes) -> None:
        self._publisher.put(payload)


class Inbox:
    """The payloads of some subscriptions in arrival order, kept until the loop drains them.

    For traffic read once per step (the radio): storing a sample is all its arrival needs, and
    waking the asyncio loop for each of hundreds per second costs more than handling them. A
    deque's append and popleft are atomic, so the Zenoh threads and the loop need no lock."""

    def __init__(self) -> None:
        self._payloads: deque[bytes] = deque()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self._payloads.append(sample.payload.to_bytes())

    def drain(self) -> list[bytes]:
        payloads = self._payloads
        return [payloads.popleft() for _ in range(len(payloads))]


class Transport:
    """One Zenoh session of a process, bound to its asyncio loop."""

    def __init__(self, endpoint: str = DEFAULT_ENDPOINT, *, router: bool = False):
        self.endpoint = endpoint
        self.router = router
        self._session: zenoh.Session | None = None
        self._declared: list = []
        self._loop: asyncio.AbstractEventLoop | None = None

    def open(self, loop: asyncio.AbstractEventLoop | None = None) -> "Transport":
        self._loop = loop or asyncio.get_event_loop()
        mode = "router" if self.router else "client"
        try:
            self._session = zenoh.open(_config(mode, self.endpoint))
        except zenoh.ZError as exc:
            raise TransportError(f"cannot open Zenoh {mode} session on {self.endpoint}: {exc}") from exc
        return self

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise TransportError("transport is not open")
        return self._session

    def publisher(self, key: str) -> Publisher:
        """Declare a publisher. Not express: Zenoh's batching still sends at once on an idle link,
        and it packs bursts (the sim's sensor frames of a step, a node's radio packets) into one
        write; express publishers cost three times the CPU at 16 Cobots (`bench/lockstep_rtf.py`)."""
        pub = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
        self._declared.append(pub)
        return Publisher(pub)

    def put(self, key: str, payload: bytes) -> None:
        self.session.put(key, payload)

    def subscribe(self, key: str, handler: Handler) -> None:
        """Call `handler(key, payload)` in the asyncio loop for every sample on `key`."""
        loop = self._loop
        assert loop is not None

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                loop.call_soon_threadsafe(handler, str(sample.key_expr), sample.payload.to_bytes())
            except RuntimeError:
                pass  # the loop is closing; the sample is not needed any more

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def inbox(self, *keys: str) -> Inbox:
        """An `Inbox` of the samples other sessions put on `keys` (this session's own puts left out)."""
        inbox = Inbox()
        for key in keys:
            self._declared.append(
                self.session.declare_subscriber(key, inbox._on_sample, allowed_origin=zenoh.Locality.REMOTE)
            )
        return inbox

    def declare_presence(self, key: str) -> None:
        """Declare a liveliness token: the process is present while the session lives."""
        self._declared.append(self.session.liveliness().declare_token(key))

    def watch_presence(self, key: str, handler: PresenceHandler) -> None:
        """Call `handler(key, alive)` in the loop when a token matching `key` appears or vanishes
        (tokens that already exist are reported too)."""
        loop = self._loop
        assert loop is not None

        def on_sample(sample: zenoh.Sample) -> None:
            alive = sample.kind == zenoh.SampleKind.PUT
            try:
                loop.call_soon_threadsafe(handler, str(sample.key_expr), alive)
            except RuntimeError:
                pass

        self._declared.append(
            self.session.liveliness().declare_subscriber(key, on_sample, history=True)
        )

    def close(self) -> None:
        """Undeclare everything and close the session; safe to call twice."""
        while self._declared:
            entity = self._declared.pop()
            try:
                entity.undeclare()
            except zenoh.ZError:
                pass
        if self._session is not None:
            session, self._session = self._session, None
            try:
                session.close()
            except zenoh.ZError:
                pass
