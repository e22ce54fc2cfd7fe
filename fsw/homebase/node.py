"""The Home-base process: its own MAVLink system (HOMEBASE_SYSID), its radio, the ground gateway.

It heartbeats on simulation time (from `sim/clock`) on the GCS link, relays between the UDP
links and its radio (radio node 200 of the mesh), opens the API link of every Cobot that appears
(`alive/cobot-K`, hosts joining from another machine included), runs its end of the link to
Earth (fsw/dtn/space_link.py) for its bundle agent, keeps the swarm's fault table (republishes
`ctl/faults` every second and drops faults whose time is up), and answers commands addressed to
it (none are implemented yet: each gets MAV_RESULT_UNSUPPORTED).
"""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path

from fsw.core.clock import SimClock
from fsw.core.faults import encode_table
from fsw.core.keys import EARTH_NODE, HOMEBASE_NODE, HOMEBASE_SYSID, Keys, sysid_of_cobot_node
from fsw.core.mavlink import RESULT_UNSUPPORTED, Codec, DatagramParser, MAVLinkMessage, frame_target, mav
from fsw.core.node_status import encode_status
from fsw.core.radio_port import Air, RadioPort
from fsw.core.transport import Transport
from fsw.dtn.contact_plan import ContactPlan
from fsw.dtn.radio_cl import DEFAULT_QUOTA_KB, open_node, status_message
from fsw.dtn.space_link import CarriedTerminal
from fsw.homebase.gateway import Gateway

log = logging.getLogger("homebase")

HOMEBASE_COMPID = mav.MAV_COMP_ID_ONBOARD_COMPUTER
HEARTBEAT_US = 1_000_000
STATUS_US = 1_000_000
FAULTS_US = 1_000_000  # the fault table is republished this often


class HomebaseNode:
    def __init__(self, transport: Transport, keys: Keys, instances: int, port_offset: int = 0,
                 run_dir: Path | None = None, plan: ContactPlan | None = None):
        self.transport = transport
        self.keys = keys
        self.codec = Codec(HOMEBASE_SYSID, HOMEBASE_COMPID)
        self.radio_parser = DatagramParser()
        self.instances = instances
        self.gateway = Gateway(self._to_swarm, self._on_local, port_offset=port_offset)
        self.air = Air(HOMEBASE_NODE)
        self.radio = RadioPort(HOMEBASE_NODE, HOMEBASE_SYSID, HOMEBASE_SYSID, self.air)
        self.dtn = open_node(HOMEBASE_NODE, self.radio.mesh, run_dir, DEFAULT_QUOTA_KB * 1024)
        self.plan = plan  # the link to Earth's; None: no link
        self.space: CarriedTerminal | None = None
        self.time_usec = 0
        self.radio_queue_full = 0
        self._next_heartbeat = 0
        self._next_status = 0
        self._next_faults = 0

    def _to_swarm(self, frames: bytes, dst: int) -> None:
        if not self.radio.send(frames, dst):
            self.radio_queue_full += 1

    def _on_local(self, msg: MAVLinkMessage) -> None:
        """Frames addressed to the Home-base itself."""
        system, component = frame_target(msg)
        if system != HOMEBASE_SYSID or component not in (0, HOMEBASE_COMPID):
            return
        if msg.get_msgId() in (mav.MAVLINK_MSG_ID_COMMAND_LONG, mav.MAVLINK_MSG_ID_COMMAND_INT):
            ack = self.codec.mav.command_ack_encode(msg.command, RESULT_UNSUPPORTED, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
            self.gateway.to_gcs(self.codec.encode(ack))

    def _on_radio(self, payload: bytes) -> None:
        """Frames the radio delivered: checked (a corrupted one is counted and dropped here),
        then relayed to the ground, each to its Cobot's API link and to the GCS link."""
        by_source: dict[int, list[bytes]] = {}
        for msg in self.radio_parser.parse(payload):
            by_source.setdefault(msg.get_srcSystem(), []).append(msg.get_msgbuf())
        for sysid, frames in by_source.items():
            self.gateway.from_cobot(sysid, b"".join(frames))

    def _on_presence(self, key: str, alive: bool) -> None:
        sysid = sysid_of_cobot_node(self.keys.node_of(key))
        if alive and sysid is not None and sysid not in self.gateway.cobots:
            asyncio.ensure_future(self._add_cobot(sysid))

    async def _add_cobot(self, sysid: int) -> None:
        try:
            await self.gateway.add_cobot(sysid)
            log.info("cobot %d joined: API link open", sysid)
        except OSError as exc:
            log.error("cobot %d joined, but its API link cannot open: %s (it is still on the GCS link)", sysid, exc)

    def _keep_faults(self) -> None:
        """The keeper of `ctl/faults`: expire by simulation time, republish the latest table."""
        table = self.radio.fault_table
        expired = table.expire(self.time_usec)
        if expired or self.time_usec >= self._next_faults:
            self._next_faults = self.time_usec + FAULTS_US
            self.faults.put(encode_table(self.codec, table))

    def _on_tick(self, usec: int) -> None:
        self.time_usec = usec
        for delivered in self.radio.poll(self.time_usec):
            self._on_radio(delivered)
        if self.space is not None:
            self.space.step(self.dtn.dtn_time(self.time_usec))
        self.dtn.step(self.time_usec)
        self.air.flush()
        self._keep_faults()
        if self.time_usec >= self._next_heartbeat:
            self._next_heartbeat = self.time_usec + HEARTBEAT_US
            hb = self.codec.mav.heartbeat_encode(mav.MAV_TYPE_GENERIC, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
            self.gateway.to_gcs(self.codec.encode(hb))
        if self.time_usec >= self._next_status:
            self._next_status = self.time_usec + STATUS_US
            dropped = self.gateway.dropped + self.clock.dropped + self.radio_parser.dropped + self.air.dropped
            dropped += self.space.malformed if self.space is not None else 0
            self.status.put(encode_status(self.codec, self.time_usec, mav.SS_NODE_KIND_HOMEBASE, dropped=dropped)
                            + self.radio.stats_frames(self.codec)
                            + self.codec.encode(status_message(self.codec.mav, self.dtn.agent, self.time_usec)))

    async def run(self, stop: asyncio.Event) -> int:
        t = self.transport
        self.air.open(t, self.keys)
        self.status = t.publisher(self.keys.status(HOMEBASE_NODE))
        self.faults = t.publisher(self.keys.ctl_faults)
        self.dtn.requests = t.requests(self.keys.dtn(HOMEBASE_NODE))
        if self.plan is not None:
            self.space = CarriedTerminal(t, self.keys, self.plan, self.dtn.agent, EARTH_NODE)
        try:
            await self.gateway.open(range(1, self.instances + 1))
        except OSError as exc:
            log.error("cannot open the UDP links: %s", exc)
            return 4
        try:
            t.watch_presence(self.keys.alive("cobot-$*"), self._on_presence)
            self.clock = SimClock(t, self.keys, self._on_tick)
            t.declare_presence(self.keys.alive(HOMEBASE_NODE))
            await stop.wait()
        finally:
            self.gateway.close()
            self.dtn.close()
        return 0
