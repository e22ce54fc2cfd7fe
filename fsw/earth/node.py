"""The Earth ground-station process: a bundle agent whose contacts are the Home-base, across the
link of the declared contact plan (carried over Zenoh, delayed by the light time on simulation
time), and the DTN daemons that reach it over MTCP. What it receives is archived under the run
folder (`earth/`, fsw/earth/archive.py); what it uplinks comes from `shapeshifter dtn send
--from earth` (fsw/dtn/requests.py) or from an MTCP peer.

It follows the swarm's simulation time (`sim/clock`) as the homebase does, on DTN time from the
mission's epoch, and puts its node status and SS_DTN_STATUS on `status/earth` once a simulated
second. Earth is not a MAVLink system on the ground links; its status frames carry EARTH_SYSID.
"""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path

from fsw.core.clock import SimClock
from fsw.core.keys import EARTH_NODE, HOMEBASE_NODE, Keys
from fsw.core.mavlink import Codec, mav
from fsw.core.node_status import encode_status
from fsw.core.transport import Transport
from fsw.dtn.agent import Agent
from fsw.dtn.bundle import Bundle
from fsw.dtn.contact_plan import ContactPlan
from fsw.dtn.mtcp_cl import MtcpConvergence
from fsw.dtn.radio_cl import MISSION_EPOCH_MS, TICK_US, status_message
from fsw.dtn.requests import serve
from fsw.dtn.space_link import CarriedTerminal
from fsw.dtn.store import open_store
from fsw.earth.archive import Archive

log = logging.getLogger("earth")

EARTH_SYSID = 254  # the source of Earth's status frames on Zenoh (never on a MAVLink link)
STATUS_US = 1_000_000


class EarthNode:
    def __init__(self, transport: Transport, keys: Keys, plan: ContactPlan, run_dir: Path | None, quota_bytes: int,
                 mtcp: tuple[str, int] | None, peers: dict[str, tuple[str, int]]):
        self.transport, self.keys, self.plan = transport, keys, plan
        self.codec = Codec(EARTH_SYSID, mav.MAV_COMP_ID_MISSIONPLANNER)
        self.archive = Archive(run_dir / EARTH_NODE) if run_dir is not None else None
        self.agent = Agent(EARTH_NODE, open_store(run_dir, EARTH_NODE, quota_bytes), lambda peer, frame: None, self._deliver)
        self.mtcp_address = mtcp
        self.mtcp = MtcpConvergence(self.agent, lambda: self.now_ms, peers)
        self.now_ms = MISSION_EPOCH_MS
        self._next_tick = 0
        self._next_status = 0

    def _deliver(self, bundle: Bundle) -> None:
        p = bundle.primary
        log.info("received %s from %s, %d bytes, created %d ms ago", p.destination, p.source, len(bundle.payload),
                 self.now_ms - p.creation.time)
        if self.archive is not None:
            self.archive.put(bundle, self.now_ms)

    def _on_tick(self, usec: int) -> None:
        self.now_ms = MISSION_EPOCH_MS + usec // 1000
        self.space.step(self.now_ms)
        if usec >= self._next_tick:
            self._next_tick = usec + TICK_US
            self.agent.tick(self.now_ms)
            serve(self.requests, self.agent, self.now_ms)
        if usec >= self._next_status:
            self._next_status = usec + STATUS_US
            dropped = self.clock.dropped + self.space.malformed + self.mtcp.server.rejected
            self.status.put(encode_status(self.codec, usec, mav.SS_NODE_KIND_EARTH, dropped=dropped)
                            + self.codec.encode(status_message(self.codec.mav, self.agent, usec)))

    async def run(self, stop: asyncio.Event) -> int:
        t = self.transport
        if self.mtcp_address is not None:
            try:
                port = await self.mtcp.start(*self.mtcp_address)
            except OSError as exc:
                log.error("cannot listen for MTCP on %s:%d: %s", *self.mtcp_address, exc)
                return 4
            log.info("MTCP on %s:%d", self.mtcp_address[0], port)
        self.space = CarriedTerminal(t, self.keys, self.plan, self.agent, HOMEBASE_NODE)
        self.requests = t.requests(self.keys.dtn(EARTH_NODE))
        self.status = t.publisher(self.keys.status(EARTH_NODE))
        first = self.plan.passes[0]
        log.info("link to the homebase: light time %.1f min, passes of %.0f s every %.0f s at %g bit/s from sim %.0f s",
                 self.plan.light_ms / 60_000, (first.end_ms - first.start_ms) / 1000,
                 (self.plan.passes[1].start_ms - first.start_ms) / 1000 if len(self.plan.passes) > 1 else 0,
                 first.rate_bps, (first.start_ms - MISSION_EPOCH_MS) / 1000)
        try:
            self.clock = SimClock(t, self.keys, self._on_tick)
            t.declare_presence(self.keys.alive(EARTH_NODE))
            await stop.wait()
        finally:
            await self.mtcp.close()
            self.agent.store.close()
        return 0
