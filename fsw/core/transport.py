"""Zenoh transport: the only module that imports zenoh.

Every process talks to the launcher's Zenoh router through one `Transport`. Zenoh delivers
samples on its own threads; the callbacks here do nothing but hand the key and the bytes to the
asyncio loop (`call_soon_threadsafe`), because one slow callback would delay every other
subscriber of the session, or, for data the loop reads once per step anyway, append them to an
`Inbox` without waking the loop (a process whose loop is the lockstep step has no asyncio loop:
an inbox may call a wake-up of its own). Everything declared is remembered and undeclared by
`close()`, which every process calls on every exit path: a session with live callback subscribers
hangs at exit. The lockstep's own messages do not cross Zenoh (`hil/link.py`); Zenoh finds the
link (`offer`, `ask`).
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


def endpoint_host(endpoint: str) -> str:
    """The machine of a "tcp/HOST:PORT" endpoint, without the brackets of an IPv6 address."""
    return endpoint.split("/", 1)[-1].rsplit(":", 1)[0].strip("[]")


def listen_host(router_endpoint: str) -> str:
    """Where a process that takes direct connections listens: on the loopback address when the
    router is on it (nothing outside this machine can reach the swarm), else on every interface."""
    host = endpoint_host(router_endpoint)
    return host if host.startswith("127.") or host in ("localhost", "::1") else "0.0.0.0"


def _config(mode: str, endpoint: str) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    if mode == "router":
        config.insert_json5("listen/endpoints", json.dumps([endpoint]))
        config.insert_json5("connect/endpoints", "[]")
    else:
        config.insert_json5("connect/endpoints", json.dumps([endpoint]))
        if mode == "peer":
            # Peers learn each other from the router (gossip) and then talk directly: the radio's
            # batches between hosts skip the router's hop (and the two process wake-ups it costs).
            listen = listen_host(endpoint)
            listen = f"[{listen}]" if ":" in listen else listen
            config.insert_json5("listen/endpoints", json.dumps([f"tcp/{listen}:0"]))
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


class Presence:
    """A declared liveliness token; `withdraw` makes it vanish (a node stopped, its process runs on)."""

    def __init__(self, transport: "Transport", token):
        self._transport = transport
        self._token = token

    def withdraw(self) -> None:
        self._transport._undeclare(self._token)


class Inbox:
    """The samples of some subscriptions in arrival order, kept until their reader drains them:
    payloads, or with `keyed` (key, payload) pairs, or presence changes as (key, alive).

    For traffic read once per step (the radio, the simulator's roster): storing a sample is all its
    arrival needs, and waking an asyncio loop for each costs more than handling it. A reader that
    waits for traffic passes `wake`, called (on Zenoh's thread) at every arrival. A deque's append
    and popleft are atomic, so the Zenoh threads and the reader need no lock."""

    def __init__(self, *, keyed: bool = False, wake: Callable[[], None] | None = None) -> None:
        self._items: deque = deque()
        self._keyed = keyed
        self._wake = wake

    def _on_sample(self, sample: zenoh.Sample) -> None:
        payload = sample.payload.to_bytes()
        self._items.append((str(sample.key_expr), payload) if self._keyed else payload)
        if self._wake is not None:
            self._wake()

    def _on_presence(self, sample: zenoh.Sample) -> None:
        self._items.append((str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))
        if self._wake is not None:
            self._wake()

    def drain(self) -> list:
        items = self._items
        return [items.popleft() for _ in range(len(items))]


class Latest:
    """The newest payload on a key, a one-slot mailbox read once per step: a reader that falls
    behind skips to the newest instead of queueing."""

    def __init__(self) -> None:
        self._slot: deque[bytes] = deque(maxlen=1)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.put(sample.payload.to_bytes())

    def put(self, payload: bytes) -> None:
        self._slot.append(payload)

    def take(self) -> bytes | None:
        """The newest payload not taken yet, None when there is none (most calls: every radio node
        looks once per step; an empty slot is checked, not caught as an IndexError, which costs a
        microsecond). Only this reader removes, so a payload seen here is still there to pop."""
        slot = self._slot
        return slot.popleft() if slot else None


class Request:
    """A query held for its process's own thread to answer: `payload` asked, `answer` once."""

    def __init__(self, query: zenoh.Query) -> None:
        self._query = query
        self.payload = query.payload.to_bytes() if query.payload is not None else b""

    def answer(self, payload: bytes) -> None:
        try:
            self._query.reply(self._query.key_expr, payload)
        except zenoh.ZError:
            pass  # the asker has gone (its time-out passed)
        finally:
            self._query.drop()  # the asker's get ends here, not at garbage collection


class Requests:
    """The queries on one key in arrival order, kept for a reader that drains them in its own
    step (a node whose state only its stepping thread may touch, such as a bundle store)."""

    def __init__(self) -> None:
        self._items: deque[Request] = deque()

    def _on_query(self, query: zenoh.Query) -> None:
        self._items.append(Request(query))

    def drain(self) -> list[Request]:
        items = self._items
        return [items.popleft() for _ in range(len(items))]


class Transport:
    """One Zenoh session of a process, bound to its asyncio loop."""

    def __init__(self, endpoint: str = DEFAULT_ENDPOINT, *, router: bool = False, peer: bool = False):
        """`router`: listen on `endpoint`; else connect to the router there, as a client, or with
        `peer` as a peer that also takes direct connections from the other peers."""
        self.endpoint = endpoint
        self.router = router
        self.peer = peer
        self._session: zenoh.Session | None = None
        self._declared: list = []
        self._interrupts: list[Callable[[], None]] = []
        self._loop: asyncio.AbstractEventLoop | None = None

    def open(self, loop: asyncio.AbstractEventLoop | None = None) -> "Transport":
        """Open the session; `loop` is the asyncio loop of `subscribe` and `watch_presence` (a
        process without one uses inboxes only)."""
        self._loop = loop
        mode = "router" if self.router else "peer" if self.peer else "client"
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

    def publisher(self, key: str, *, express: bool = False) -> Publisher:
        """Declare a publisher. By default not express: Zenoh's batching packs bursts (a node's
        radio packets, statuses) into one write. `express` for the lockstep messages, one per
        host and step, on the critical path of every step: a batched put may wait for company."""
        pub = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK, express=express)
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

    def inbox(self, *keys: str, into: Inbox | None = None, remote_only: bool = True) -> Inbox:
        """An `Inbox` (a new one, or `into`) of the samples put on `keys`; with `remote_only`
        (the default) this session's own puts are left out."""
        inbox = into if into is not None else Inbox()
        origin = zenoh.Locality.REMOTE if remote_only else zenoh.Locality.ANY
        for key in keys:
            self._declared.append(self.session.declare_subscriber(key, inbox._on_sample, allowed_origin=origin))
        return inbox

    def latest(self, key: str, into: Latest | None = None, *, remote_only: bool = False) -> Latest:
        """A `Latest` mailbox (a new one, or `into`) of the samples on `key`, this session's own
        included unless `remote_only`."""
        latest = into if into is not None else Latest()
        origin = zenoh.Locality.REMOTE if remote_only else zenoh.Locality.ANY
        self._declared.append(self.session.declare_subscriber(key, latest._on_sample, allowed_origin=origin))
        return latest

    def offer(self, key: str, payload: bytes) -> None:
        """Answer every query on `key` with `payload` (what a process tells whoever asks, such as
        the simulator's lockstep port), until `close`."""

        def on_query(query: zenoh.Query) -> None:
            try:
                query.reply(key, payload)
            except zenoh.ZError:
                pass  # the asker has gone

        self._declared.append(self.session.declare_queryable(key, on_query))

    def requests(self, key: str) -> Requests:
        """The queries on `key`, each to be answered by whoever drains them (`Requests`)."""
        requests = Requests()
        self._declared.append(self.session.declare_queryable(key, requests._on_query))
        return requests

    def ask(self, key: str, timeout_s: float, payload: bytes | None = None) -> bytes | None:
        """The first answer to a query on `key` (carrying `payload`), None if nothing answered
        within `timeout_s`."""
        for reply in self.session.get(key, payload=payload, timeout=timeout_s):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
        return None

    def on_interrupt(self, release: Callable[[], None]) -> None:
        """Have `interrupt` call `release`: it frees this process's stepping thread from where it
        blocks (the lockstep link)."""
        self._interrupts.append(release)

    def interrupt(self) -> None:
        """Free the stepping thread (see `on_interrupt`); for another thread (a thread blocked in a
        socket read runs no Python signal handler until it returns)."""
        for release in self._interrupts:
            release()

    def presence_inbox(self, key: str, inbox: Inbox) -> Inbox:
        """Presence changes of the tokens matching `key` into `inbox` as (key, alive), those that
        already exist included."""
        self._declared.append(self.session.liveliness().declare_subscriber(key, inbox._on_presence, history=True))
        return inbox

    def declare_presence(self, key: str) -> "Presence":
        """Declare a liveliness token: present while the session lives, or until withdrawn."""
        token = self.session.liveliness().declare_token(key)
        self._declared.append(token)
        return Presence(self, token)

    def _undeclare(self, entity) -> None:
        if entity in self._declared:
            self._declared.remove(entity)
            try:
                entity.undeclare()
            except zenoh.ZError:
                pass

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
