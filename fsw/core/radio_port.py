"""The radios of one process on the swarm's air: `Air` carries transmissions, `RadioPort` is one
node's radio around `radio.MeshNode`.

A process holds one `Air` and one `RadioPort` per radio node it runs (a Cobot host many, the
homebase one). A transmission reaches the other nodes of the same process directly, never through
Zenoh, and the other processes through Zenoh: what the process's nodes transmitted in a step goes
out as one message on `radio/<process>` (`flush`), and every process takes in every other's. The
air is shared, so every transmission occupies the air of every node in range of its transmitter
(carrier sense), a unicast too, though only its next hop receives it. What a node hears of what
reaches it is its mesh layer's decision (`RadioRx`), from the simulator's propagation table (the
node's share, `sim/links/<node>`) and the injected faults (`ctl/faults`), the same for a neighbour
in the process as for one across the network. What arrives from other processes (packets,
tables) waits in inboxes (no wake-up of the loop per packet) and is taken when a node polls.
"""

from __future__ import annotations

import logging
from typing import Any

from fsw.core.faults import FaultError, FaultTable, decode_table
from fsw.core.keys import Keys
from fsw.core.mavlink import Codec, DatagramParser, mav, split_frames
from fsw.core.radio import (
    BROADCAST, RADIO_LINK, BeaconCache, Link, LinkFaults, LinkStats, LinkTable, MeshNode, Packet, decode_packet, decode_packets,
    encode_link_stats,
)
from fsw.core.transport import Inbox, Latest, Publisher, Transport

log = logging.getLogger("radio")

_LINK_ORDER = tuple(RADIO_LINK.at[name] for name in Link._fields)  # wire tuple -> radio.Link


class Air:
    """What the radios of one process hear: each other directly, other processes over Zenoh.
    `name` (the process's) names its key, `radio/<name>`."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._ports: dict[int, RadioPort] = {}
        self._transport: Transport | None = None
        self._keys: Keys | None = None
        self._remote = Inbox()
        self._fault_table = Latest()
        self._faults = FaultTable()  # the table in force, as taken last
        self._publisher: Publisher | None = None
        self._outgoing: list[bytes] = []  # transmitted since the last flush, for other processes
        self._faults_parser = DatagramParser()
        self.beacons = BeaconCache()  # decoded once for all its nodes
        self.malformed = 0  # packets from other processes that are not mesh packets
        self.bad_fault_tables = 0

    @property
    def dropped(self) -> int:
        """What this process's air refused: malformed packets, bad frames and invalid fault tables."""
        return self.malformed + self.bad_fault_tables + self._faults_parser.dropped

    def open(self, transport: Transport, keys: Keys) -> None:
        """Take in what other processes transmit, and the fault table, for every attached node."""
        self._transport, self._keys = transport, keys
        self._publisher = transport.publisher(keys.radio(self.name))
        transport.inbox(keys.radio("*"), into=self._remote)  # floods and unicast: all occupy the air
        # not its own puts: a keeper that took back the table it republished would undo a change
        # crossing its republish on the wire, for good (it republishes what it holds)
        transport.latest(keys.ctl_faults, into=self._fault_table, remote_only=True)
        for port in self._ports.values():
            self._subscribe(port)

    def attach(self, port: RadioPort) -> None:
        if port.node_id in self._ports:
            raise ValueError(f"radio node {port.node_id} is already on this process's air")
        self._ports[port.node_id] = port
        port.set_faults(self._faults)
        if self._transport is not None:
            self._subscribe(port)

    def detach(self, port: RadioPort) -> None:
        """The node stopped: it neither transmits nor hears any more."""
        self._ports.pop(port.node_id, None)

    def _subscribe(self, port: RadioPort) -> None:
        t, keys = self._transport, self._keys
        assert t is not None and keys is not None, "subscribed only once open"
        t.latest(keys.sim_links_of(port.node_name), into=port.link_table)

    def _take_faults(self, payload: bytes) -> None:
        try:
            table = decode_table(self._faults_parser.parse(payload))
        except FaultError as exc:
            self.bad_fault_tables += 1
            log.warning("fault table ignored: %s", exc)
            return
        if table == self._faults:
            return  # the keeper's republish (every second) of the table in force
        self._faults = table
        for port in self._ports.values():
            port.set_faults(table)

    def transmit(self, sender: RadioPort, packet: bytes) -> None:
        """Put one of `sender`'s packets on the air: every other node of the process hears it now,
        the other processes at the next `flush`."""
        if len(self._ports) > 1:
            decoded = decode_packet(packet)  # once for all the process's receivers
            for port in self._ports.values():
                if port is not sender:
                    port.heard.append(decoded)
        if self._publisher is not None:
            self._outgoing.append(packet)

    def flush(self) -> None:
        """Send the step's transmissions to the other processes, as one message (a Zenoh put costs
        far more than the bytes of a packet)."""
        if self._outgoing and self._publisher is not None:
            self._publisher.put(b"".join(self._outgoing))
            self._outgoing.clear()

    def pump(self) -> None:
        """Hand what other processes transmitted, and the latest fault table, to every node."""
        table = self._fault_table.take()
        if table is not None:
            self._take_faults(table)
        for data in self._remote.drain():
            packets, error = decode_packets(data)  # once for all the process's receivers
            if error is not None:
                self.malformed += 1
                log.warning("radio batch from another process cut short: %s", error)
            for packet in packets:
                for port in self._ports.values():
                    port.heard.append(packet)


class RadioPort:
    """One node's radio: the latest propagation table and fault table, the mesh layer, and what
    the air brought since the last poll."""

    def __init__(self, node_name: str, node_id: int, seed: int, air: Air):
        self.node_name = node_name
        self.node_id = node_id
        self.links = LinkTable()
        self.faults = LinkFaults()
        self.fault_table = FaultTable()
        self.mesh = MeshNode(node_id, seed, self.links, self.faults, beacons=air.beacons)
        self.heard: list[Packet] = []  # transmissions that reached this node (decoded), filled by the air
        self.link_table = Latest()  # its share of the propagation table, as the simulator last put it
        self._air = air
        self._links_parser = DatagramParser()
        self._now = 0
        self._faults_version = self.faults.version
        air.attach(self)

    def _take_links(self, payload: bytes) -> None:
        """Its share of the propagation table: read from the wire tuples (a few times a second, tens
        of frames, for every node), through the dialect's parser only when something in it is
        not a clean SS_RADIO_LINK frame, so that it is counted."""
        frames, bad, end = split_frames(payload)
        if bad or end != len(payload) or any(f.msg_id != RADIO_LINK.id for f in frames):
            msgs: list[Any] = [m for m in self._links_parser.parse(payload)
                               if m.get_msgId() == mav.MAVLINK_MSG_ID_SS_RADIO_LINK]
            self.links.update(msgs, msgs[0].time_usec if msgs else self._now)
            return
        entries = [RADIO_LINK.values(f.payload) for f in frames]
        self.links.update([tuple(v[i] for i in _LINK_ORDER) for v in entries],
                          entries[0][RADIO_LINK.at["time_usec"]] if entries else self._now)

    def set_faults(self, table: FaultTable) -> None:
        self.fault_table = table
        self.faults.update(table)

    def send(self, frames: bytes, dst: int = BROADCAST) -> bool:
        """Queue MAVLink frames for `dst` (a radio node, or BROADCAST); False when the queue is full."""
        return self.mesh.send(frames, dst, self._now)

    def poll(self, now: int) -> list[bytes]:
        """One step of the radio at simulation time `now`: hear what arrived, transmit what is due;
        returns the payloads (MAVLink frames) delivered to this node."""
        self._now = now
        table = self.link_table.take()
        if table is not None:
            self._take_links(table)
        self._air.pump()
        if self.heard:
            heard, self.heard = self.heard, []
            for packet in heard:
                self.mesh.hear(packet, now)
        delivered = self.mesh.arrivals(now)
        for data in self.mesh.tick(now):
            self._air.transmit(self, data)
        self._log_fault_changes(now)
        return delivered

    def close(self) -> None:
        self._air.detach(self)

    def _log_fault_changes(self, now: int) -> None:
        version = self.faults.version_at(now)
        if version != self._faults_version:  # a new table, or a fault that ended
            self._faults_version = version
            log.info("%s: active link faults: %s", self.node_name, "; ".join(self.faults.describe(now)) or "none")

    def stats(self) -> list[LinkStats]:
        return self.mesh.stats(self._now)

    def stats_frames(self, codec: Codec) -> bytes:
        return encode_link_stats(codec, self._now, self.stats())
