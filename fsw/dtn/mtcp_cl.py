"""MTCP peers as contacts of a bundle agent (Earth's): so a standard DTN daemon (µD3TN, or a
pyD3TN client) can send bundles into the swarm and take those for it, or stand in for Earth.

A connection is a contact once its first bundle names the far node (its Previous Node block, or
else its source's node); connections opened to the configured peers (`peers`: node -> host,
port) are named by the configuration and opened again while they are down. Bundles for a node go
on its connection: the route of an MTCP contact is its own node, nothing else. MTCP has no
acknowledgement, so a bundle counts as handed over (custody ends here, as in µD3TN) once the
kernel has taken it; one whose connection fails first is sent again when a contact returns. A
connection whose bundles claim a node that another link reaches already (the Home-base, say)
stays anonymous: what it sends is taken, nothing is routed to it.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Callable

from fsw.dtn.agent import ACK, BUNDLE, Agent, FrameError, decode_frame, encode_frame
from fsw.dtn.bundle import BundleError, decode_bundle, node_of
from fsw.dtn.mtcp import MAX_BUNDLE_BYTES, MtcpServer, MtcpSession
from fsw.dtn.store import bundle_key

log = logging.getLogger("dtn")

RECONNECT_S = 5.0  # wall seconds between attempts to reach a configured peer that is down


class MtcpConvergence:
    def __init__(self, agent: Agent, now_ms: Callable[[], int], peers: dict[str, tuple[str, int]] | None = None):
        self.agent = agent
        self.now_ms = now_ms
        self.peers = dict(peers or {})
        self.sessions: dict[str, MtcpSession] = {}
        self.names: dict[MtcpSession, str] = {}  # a session's node name, or its address while anonymous
        self.server = MtcpServer(self._on_bundle, on_open=self._open, on_close=self._closed)
        self._tasks: set[asyncio.Task] = set()

    async def start(self, host: str, port: int) -> int:
        """Listen for MTCP connections and keep the configured peers' open; the port bound."""
        bound = await self.server.start(host, port)
        for node, address in self.peers.items():
            self._spawn(self._keep_open(node, *address))
        return bound

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        for session in list(self.names):
            session.writer.close()
        await self.server.close()

    def _spawn(self, work) -> None:
        task = asyncio.ensure_future(work)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    # --- connections ---------------------------------------------------------------------------------
    def _open(self, session: MtcpSession) -> None:
        self.names[session] = f"mtcp:{session.peer}"

    def _name(self, session: MtcpSession, node: str) -> None:
        taken = node == self.agent.node or node in self.agent.contacts and self.sessions.get(node) is not session
        if taken:
            log.warning("MTCP %s claims to be %s, which is reached otherwise: taking its bundles, routing none to it",
                        session.peer, node)
            return
        self.names[session] = node
        self.sessions[node] = session
        self.agent.routes[node] = lambda destination, node=node: destination == node
        self.agent.max_bundle[node] = MAX_BUNDLE_BYTES
        self.agent.links[node] = lambda frame: self._send(node, session, frame)
        self.agent.contacts.add(node)
        log.info("MTCP contact %s at %s", node, session.peer)

    def _closed(self, session: MtcpSession) -> None:
        name = self.names.pop(session, None)
        if name is not None and self.sessions.get(name) is session:
            del self.sessions[name]
            self.agent.contact_lost(name)
            self.agent.routes.pop(name, None)
            self.agent.max_bundle.pop(name, None)
            self.agent.links.pop(name, None)

    async def _keep_open(self, node: str, host: str, port: int) -> None:
        while True:
            try:
                reader, writer = await asyncio.open_connection(host, port)
            except OSError as exc:
                log.debug("MTCP peer %s at %s:%d: %s", node, host, port, exc)
            else:
                session = MtcpSession(reader, writer)
                self._open(session)
                self._name(session, node)
                try:
                    await session.serve(self._on_bundle)
                finally:
                    self._closed(session)
            await asyncio.sleep(RECONNECT_S)

    # --- bundles ---------------------------------------------------------------------------------------
    def _on_bundle(self, session: MtcpSession, data: bytes) -> None:
        name = self.names.get(session, f"mtcp:{session.peer}")
        if name.startswith("mtcp:"):
            try:
                bundle = decode_bundle(data)
                self._name(session, node_of(bundle.previous_node or bundle.primary.source))
                name = self.names[session]
            except BundleError:
                pass  # the agent counts it malformed
        self.agent.on_frame(name, encode_frame(BUNDLE, data, 1), self.now_ms())

    def _send(self, peer: str, session: MtcpSession, frame: bytes) -> None:
        """An agent frame for an MTCP contact: its bundles go on the stream, nothing else exists in MTCP."""
        try:
            value = decode_frame(frame)
        except FrameError:
            return
        if value[0] != BUNDLE:
            return  # acknowledgements, refusals and summaries have no MTCP form
        session.send(value[1])
        self._spawn(self._handed(peer, session, bundle_key(decode_bundle(value[1]).id)))

    async def _handed(self, peer: str, session: MtcpSession, key: str) -> None:
        try:
            await session.drain()
        except ConnectionError:
            return  # the session's close makes it a contact lost; the bundle is still held
        self.agent.on_frame(peer, encode_frame(ACK, key), self.now_ms())
