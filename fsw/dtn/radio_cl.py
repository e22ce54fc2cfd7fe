"""A node's bundle agent on its radio: the convergence layer between swarm nodes.

The agent's frames travel as the radio's own class of traffic (`MeshNode.send_bundle_frame`:
one hop, behind MAVLink), so the radio's bandwidth, loss and injected faults apply to them; its
contacts are the nodes the radio hears directly, and a node that drops out of them is a contact
lost (what was in flight to it goes again elsewhere or later). The agent runs on DTN time, the
node's simulation time from `epoch_ms` (the DTN time at which the run's simulation time is 0).
Radio nodes are named as the DTN nodes are: Cobot K is "cobot-K", radio node 200 "homebase".
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable

from fsw.core.keys import HOMEBASE_NODE, HOMEBASE_SYSID, cobot_node, is_cobot, sysid_of_cobot_node
from fsw.core.mavlink import MAVLinkMessage
from fsw.core.params import ParamSpec, iparam
from fsw.core.radio import BROADCAST, MeshNode, RadioError
from fsw.core.transport import Requests
from fsw.dtn.agent import EVERY_CONTACT, Agent
from fsw.dtn.bundle import Bundle
from fsw.dtn.requests import serve
from fsw.dtn.routing import MODES
from fsw.dtn.store import open_store

log = logging.getLogger("dtn")

TICK_US = 100_000  # the agent looks at its store and contacts 10 times a simulated second
# The DTN time of the run's simulation time 0: the mission's declared start, 2036-01-01T00:00Z
# (DTN time counts ms from 2000-01-01T00:00Z), the same in every process of a run.
MISSION_EPOCH_MS = 1_136_073_600_000
DEFAULT_QUOTA_KB = 65_536
UINT32_MAX = 2**32 - 1
RADIO_MAX_BUNDLE = 16_000  # bytes of a bundle in one radio frame (a quarter of a send queue); larger ones are fragmented

PARAMS: list[ParamSpec] = [
    iparam("SS_DTN_QUOTA", DEFAULT_QUOTA_KB, 1, 4_000_000, "KiB", "DTN: the bundle store's quota, at once; a bundle beyond it is refused with a report"),
    iparam("SS_DTN_LOGS", 1, 0, 1, "", "DTN: send each flight's telemetry log to dtn://earth/logs when the Cobot disarms"),
    iparam("SS_DTN_ROUTING", 0, 0, len(MODES) - 1, "", "DTN: routing inside the swarm, 0 epidemic, 1 spray-and-wait (from the next start)"),
]


def node_name(radio_node: int) -> str | None:
    if radio_node == HOMEBASE_SYSID:
        return HOMEBASE_NODE
    return cobot_node(radio_node) if is_cobot(radio_node) else None


def radio_node(name: str) -> int | None:
    return HOMEBASE_SYSID if name == HOMEBASE_NODE else sysid_of_cobot_node(name)


class RadioConvergence:
    def __init__(self, agent: Agent, mesh: MeshNode, epoch_ms: int):
        self.agent = agent
        self.mesh = mesh
        self.epoch_ms = epoch_ms
        self.unroutable = 0  # frames for a node that is not on the radio (Earth is not), or too big for it
        self._now_usec = 0
        self._next_tick = 0
        self._heard: set[str] = set()  # the contacts the radio gave the agent
        self.requests: Requests | None = None  # the command line's, once the node's process serves them
        agent.send = self._send
        agent.max_bundle_bytes = RADIO_MAX_BUNDLE

    def _send(self, peer: str, frame: bytes) -> None:
        node = BROADCAST if peer == EVERY_CONTACT else radio_node(peer)
        if node is None:
            self.unroutable += 1
            return
        try:
            self.mesh.send_bundle_frame(frame, node, self._now_usec)  # a full queue: sent again later
        except RadioError:  # beyond a radio packet: the agent's limits keep its frames well inside
            self.unroutable += 1

    def dtn_time(self, now_usec: int) -> int:
        return self.epoch_ms + now_usec // 1000

    def close(self) -> None:
        self.agent.store.close()

    def step(self, now_usec: int) -> None:
        """Hand the agent what the radio brought, and on its tick its contacts and time."""
        self._now_usec = now_usec
        now_ms = self.dtn_time(now_usec)
        if self.mesh.bundle_frames:
            frames, self.mesh.bundle_frames = self.mesh.bundle_frames, []
            for src, frame in frames:
                name = node_name(src)
                if name is not None:
                    self.agent.on_frame(name, frame, now_ms)
        if now_usec < self._next_tick:
            return
        self._next_tick = now_usec + TICK_US
        heard = {name for name in map(node_name, self.mesh.contacts()) if name is not None}
        for lost in self._heard - heard:
            self.agent.contact_lost(lost)
        self.agent.contacts = (self.agent.contacts - self._heard) | heard  # other links' contacts stay
        self._heard = heard
        self.agent.send_delay_ms = self.mesh.backlog_usec(now_usec) // 1000
        self.agent.tick(now_ms)
        serve(self.requests, self.agent, now_ms)


def open_node(name: str, mesh: MeshNode, run_dir: Path | None, quota_bytes: int, mode: int = 0,
              deliver: Callable[[Bundle], None] | None = None) -> RadioConvergence:
    """A node's agent on its radio, its store `dtn/<name>.sqlite` in the run folder (in memory
    without one), routing by `mode` (an SS_DTN_ROUTING value), handing what is for this node to
    `deliver` (its services; by default only logged)."""
    agent = Agent(name, open_store(run_dir, name, quota_bytes), lambda peer, frame: None, deliver or _logged(name), mode=MODES[mode])
    return RadioConvergence(agent, mesh, MISSION_EPOCH_MS)


def _logged(name: str):
    def deliver(bundle: Bundle) -> None:
        log.info("%s: delivered %s from %s (%d bytes)", name, bundle.primary.destination, bundle.primary.source,
                 len(bundle.payload))
    return deliver


def status_message(m, agent: Agent, now_usec: int) -> MAVLinkMessage:
    """SS_DTN_STATUS: the agent's store and counters (`m` the sender's MAVLink object)."""
    stats, c = agent.store.stats(), agent.counters
    counts = (stats.bundles, stats.bytes, stats.quota, c.created, c.delivered, c.forwarded, c.expired, c.refused,
              c.malformed)
    return m.ss_dtn_status_encode(now_usec, *(min(v, UINT32_MAX) for v in counts), min(len(agent.contacts), 255))
