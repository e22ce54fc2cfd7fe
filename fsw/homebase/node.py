"""The Home-base process: its own MAVLink system (HOMEBASE_SYSID) and the ground gateway.

It heartbeats on simulation time (from `sim/clock`) on the GCS link, relays between the UDP
links and the swarm's radio keys, and answers commands addressed to it (none are implemented
yet: each gets MAV_RESULT_UNSUPPORTED).
"""

from __future__ import annotations

import asyncio
import logging

from fsw.core.keys import HOMEBASE_NODE, Keys, sysid_of_cobot_node
from fsw.core.mavlink import RESULT_UNSUPPORTED, Codec, DatagramParser, MAVLinkMessage, frame_target, mav
from fsw.core.node_status import encode_status
from fsw.core.transport import Transport
from fsw.homebase.gateway import Gateway

log = logging.getLogger("homebase")

HOMEBASE_SYSID = 200
HOMEBASE_COMPID = mav.MAV_COMP_ID_ONBOARD_COMPUTER
HEARTBEAT_US = 1_000_000
STATUS_US = 1_000_000


class HomebaseNode:
    def __init__(self, transport: Transport, keys: Keys, instances: int, port_offset: int = 0):
        self.transport = transport
        self.keys = keys
        self.codec = Codec(HOMEBASE_SYSID, HOMEBASE_COMPID)
        self.clock_parser = DatagramParser()
        self.gateway = Gateway(instances, self._to_swarm, self._on_local, port_offset=port_offset)
        self.time_usec = 0
        self._next_heartbeat = 0
        self._next_status = 0

    def _to_swarm(self, frames: bytes) -> None:
        self.radio.put(frames)

    def _on_local(self, msg: MAVLinkMessage) -> None:
        """Frames addressed to the Home-base itself."""
        system, component = frame_target(msg)
        if system != HOMEBASE_SYSID or component not in (0, HOMEBASE_COMPID):
            return
        if msg.get_msgId() in (mav.MAVLINK_MSG_ID_COMMAND_LONG, mav.MAVLINK_MSG_ID_COMMAND_INT):
            ack = self.codec.mav.command_ack_encode(msg.command, RESULT_UNSUPPORTED, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
            self.gateway.to_gcs(self.codec.encode(ack))

    def _on_radio(self, key: str, payload: bytes) -> None:
        sysid = sysid_of_cobot_node(self.keys.node_of(key))
        if sysid is not None:
            self.gateway.from_cobot(sysid, payload)

    def _on_clock(self, key: str, payload: bytes) -> None:
        for msg in self.clock_parser.parse(payload):
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_SYSTEM_TIME:
                self.time_usec = msg.time_boot_ms * 1000
        if self.time_usec >= self._next_heartbeat:
            self._next_heartbeat = self.time_usec + HEARTBEAT_US
            hb = self.codec.mav.heartbeat_encode(mav.MAV_TYPE_GENERIC, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
            self.gateway.to_gcs(self.codec.encode(hb))
        if self.time_usec >= self._next_status:
            self._next_status = self.time_usec + STATUS_US
            self.status.put(encode_status(self.codec, self.time_usec, mav.SS_NODE_KIND_HOMEBASE,
                                          dropped=self.gateway.dropped + self.clock_parser.dropped))

    async def run(self, stop: asyncio.Event) -> int:
        t = self.transport
        self.radio = t.publisher(self.keys.radio(HOMEBASE_NODE))
        self.status = t.publisher(self.keys.status(HOMEBASE_NODE))
        try:
            await self.gateway.open()
        except OSError as exc:
            log.error("cannot open the UDP links: %s", exc)
            return 4
        try:
            t.subscribe(self.keys.radio("cobot-$*"), self._on_radio)
            t.subscribe(self.keys.clock, self._on_clock)
            t.declare_presence(self.keys.alive(HOMEBASE_NODE))
            await stop.wait()
        finally:
            self.gateway.close()
        return 0
