"""A node's radio on the swarm's air: the thin I/O wrapper around `radio.MeshNode`.

A node transmits floods and beacons on `radio/<node>`, which every other node hears, and unicast
on `radio/<node>/<next hop>`, which only that next hop hears: a radio drops unicast for another
node anyway, and leaving it out keeps the air's cost linear in the swarm's traffic instead of
multiplying it by the number of nodes. Whether a transmission is actually received is the mesh
layer's decision, from the simulator's propagation table (its share, `sim/links/<node>`) and the injected faults
(`ctl/faults`), both kept here as their latest value. Time is the node's simulation time, passed
to `poll`. What arrives on the air waits in an `Inbox` (no wake-up of the loop per packet);
`poll` does the work once per step.
"""

from __future__ import annotations

import logging

from fsw.core.faults import FaultError, FaultTable, decode_table
from fsw.core.keys import Keys, radio_node_name
from fsw.core.mavlink import Codec, DatagramParser, mav
from fsw.core.radio import (
    BROADCAST, LinkFaults, LinkStats, LinkTable, MeshNode, encode_link_stats, next_hop_of,
)
from fsw.core.transport import Inbox, Publisher, Transport

log = logging.getLogger("radio")



class RadioPort:
    def __init__(self, node_name: str, node_id: int, seed: int):
        self.node_name = node_name
        self.node_id = node_id
        self.links = LinkTable()
        self.faults = LinkFaults()
        self.fault_table = FaultTable()
        self.mesh = MeshNode(node_id, seed, self.links, self.faults)
        self._air = Inbox()
        self._unicast: dict[int, Publisher] = {}
        self._links_parser = DatagramParser()
        self._faults_parser = DatagramParser()
        self.bad_fault_tables = 0
        self._now = 0
        self._described: list[str] = []

    def open(self, transport: Transport, keys: Keys) -> None:
        self._transport, self._keys = transport, keys
        self._flood = transport.publisher(keys.radio(self.node_name))
        self._air = transport.inbox(keys.radio("*"), keys.radio_to("*", self.node_name))
        transport.subscribe(keys.sim_links_of(self.node_name), self._on_links)
        transport.subscribe(keys.ctl_faults, self._on_faults)

    def _transmit(self, packet: bytes) -> None:
        hop = next_hop_of(packet)
        if hop == BROADCAST:
            self._flood.put(packet)
            return
        pub = self._unicast.get(hop)
        if pub is None:
            pub = self._unicast[hop] = self._transport.publisher(self._keys.radio_to(self.node_name, radio_node_name(hop)))
        pub.put(packet)

    # --- what arrives from Zenoh ----------------------------------------------------------------
    def _on_links(self, key: str, payload: bytes) -> None:
        msgs = [m for m in self._links_parser.parse(payload) if m.get_msgId() == mav.MAVLINK_MSG_ID_SS_RADIO_LINK]
        self.links.update(msgs, msgs[0].time_usec if msgs else self._now)

    def _on_faults(self, key: str, payload: bytes) -> None:
        try:
            table = decode_table(self._faults_parser.parse(payload))
        except FaultError as exc:
            self.bad_fault_tables += 1
            log.warning("fault table ignored: %s", exc)
            return
        self.fault_table = table
        self.faults.update(table)

    # --- the node's side --------------------------------------------------------------------------
    def send(self, frames: bytes, dst: int = BROADCAST) -> bool:
        """Queue MAVLink frames for `dst` (a radio node, or BROADCAST); False when the queue is full."""
        return self.mesh.send(frames, dst, self._now)

    def poll(self, now: int) -> list[bytes]:
        """One step of the radio at simulation time `now`: hear what arrived, transmit what is due;
        returns the payloads (MAVLink frames) delivered to this node."""
        self._now = now
        delivered: list[bytes] = []
        for packet in self._air.drain():
            delivered += self.mesh.on_air(packet, now)
        delivered += self.mesh.arrivals(now)
        for packet in self.mesh.tick(now):
            self._transmit(packet)
        self._log_fault_changes(now)
        return delivered

    def _log_fault_changes(self, now: int) -> None:
        described = self.faults.describe(now)
        if described != self._described:
            log.info("active link faults: %s", "; ".join(described) or "none")
            self._described = described

    def stats(self) -> list[LinkStats]:
        return self.mesh.stats(self._now)

    def stats_frames(self, codec: Codec) -> bytes:
        return encode_link_stats(codec, self._now, self.stats())

    def active_faults(self) -> list[str]:
        return self.faults.describe(self._now)
