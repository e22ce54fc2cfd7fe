"""The Home-base process: its own MAVLink system (HOMEBASE_SYSID), its radio, the ground gateway.

It heartbeats on simulation time (from `sim/clock`) on the GCS link, relays between the UDP
links and its radio (radio node 200 of the mesh), opens the API link of every Cobot that appears
(`alive/cobot-K`, hosts joining from another machine included), runs its end of the link to
Earth (fsw/dtn/space_link.py) for its bundle agent, keeps the swarm's fault table (republishes
`ctl/faults` every second and drops faults whose time is up), and is the lander's own system
(`fsw.homebase.station`): the commands addressed to it, from ground control or from a Cobot over
the radio, are answered where they came from; its bays' chargers report on `sim/bays` and get
their grants on `hb/chargers` (GRANTS_US); each lab result is written to RUN_DIR/lab and sent to
dtn://earth/science; its HEARTBEAT (a charging station), BATTERY_STATUS (the auxiliary battery),
SS_HOMEBASE_STATUS and each bay's SS_BAY_STATUS go to the GCS link once a second.
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
from pathlib import Path

from fsw.core.clock import SimClock
from fsw.core.faults import encode_table
from fsw.core.keys import EARTH_NODE, HOMEBASE_NODE, HOMEBASE_SYSID, Keys, sysid_of_cobot_node
from fsw.core.mavlink import Codec, DatagramParser, MAVLinkMessage, command_params, frame_target, mav, statustext_messages
from fsw.core.node_status import encode_status
from fsw.core.params import ParamStore
from fsw.core.radio_port import Air, RadioPort
from fsw.core.tlog import TlogWriter
from fsw.core.transport import Transport
from fsw.dtn.contact_plan import ContactPlan
from fsw.dtn.radio_cl import DEFAULT_QUOTA_KB, open_node, status_message
from fsw.dtn.bundle import endpoint
from fsw.dtn.space_link import CarriedTerminal
from fsw.dtn.store import QuotaFull
from fsw.homebase.gateway import Gateway, UdpLink
from fsw.homebase.lab import LabResult
from fsw.homebase.station import ALL_PARAMS, Station

log = logging.getLogger("homebase")

HOMEBASE_COMPID = mav.MAV_COMP_ID_ONBOARD_COMPUTER
HEARTBEAT_US = 1_000_000
STATUS_US = 1_000_000
FAULTS_US = 1_000_000  # the fault table is republished this often
GRANTS_US = 100_000  # the chargers' grants, as often as they report (their grant lapses after 1 s without)
RESULT_LIFETIME_MS = 30 * 24 * 3600 * 1000  # a lab result waits a month for its way to Earth
COMMANDS = (mav.MAVLINK_MSG_ID_COMMAND_LONG, mav.MAVLINK_MSG_ID_COMMAND_INT)


class HomebaseNode:
    def __init__(self, transport: Transport, keys: Keys, instances: int, port_offset: int = 0,
                 run_dir: Path | None = None, plan: ContactPlan | None = None, params: ParamStore | None = None):
        self.transport = transport
        self.run_dir = run_dir
        self.keys = keys
        self.codec = Codec(HOMEBASE_SYSID, HOMEBASE_COMPID)
        self.radio_parser = DatagramParser()
        self.bay_parser = DatagramParser()  # the chargers' SS_BAY_SENSE; anything malformed counted and dropped
        self.instances = instances
        self.gateway = Gateway(self._to_swarm, self._on_local, port_offset=port_offset)
        self.air = Air(HOMEBASE_NODE)
        self.radio = RadioPort(HOMEBASE_NODE, HOMEBASE_SYSID, HOMEBASE_SYSID, self.air)
        self.dtn = open_node(HOMEBASE_NODE, self.radio.mesh, run_dir, DEFAULT_QUOTA_KB * 1024)
        self.plan = plan  # the link to Earth's; None: no link
        self.space: CarriedTerminal | None = None
        # what it reports once a second, for `shapeshifter plot`
        self.tlog = TlogWriter(run_dir / "logs" / "homebase.tlog", time.time_ns() // 1000) if run_dir else None
        self.station = Station(params if params is not None else ParamStore(ALL_PARAMS), self._statustext)
        self.time_usec = 0
        self.radio_queue_full = 0
        self.lab_results = 0
        self._text_id = 0
        self._next_grants = 0
        self._next_heartbeat = 0
        self._next_status = 0
        self._next_faults = 0

    def _to_swarm(self, frames: bytes, dst: int) -> None:
        if not self.radio.send(frames, dst):
            self.radio_queue_full += 1

    def _statustext(self, severity: int, text: str) -> None:
        log.info("STATUSTEXT %d %s", severity, text)
        self._text_id = self._text_id % 65535 + 1
        self.gateway.to_gcs(b"".join(self.codec.encode(m) for m in statustext_messages(self.codec.mav, severity, text,
                                                                                        self._text_id)))

    def _on_local(self, link: UdpLink, msg: MAVLinkMessage) -> None:
        """Frames from ground control addressed to the Home-base itself: answered on their link
        (a refusal's STATUSTEXT goes to the GCS link, and to the asking link too)."""
        reply = self._command(msg, with_reason=link is not self.gateway.gcs)
        if reply:
            link.send(reply)

    def _command(self, msg: MAVLinkMessage, with_reason: bool = False) -> bytes:
        """A command for the Home-base: its COMMAND_ACK (and, for an assigned bay, the bay's
        SS_BAY_STATUS; `with_reason`, a refusal's STATUSTEXT) for the sender; nothing for any other frame."""
        system, component = frame_target(msg)
        if system != HOMEBASE_SYSID or component not in (0, HOMEBASE_COMPID) or msg.get_msgId() not in COMMANDS:
            return b""
        source = msg.get_srcSystem()
        answer, bay = self.station.command(msg.command, command_params(msg), source, self.time_usec)
        m = self.codec.mav
        reply = self.codec.encode(m.command_ack_encode(msg.command, answer.result, 0, 0, source, msg.get_srcComponent()))
        if bay:
            reply += self.codec.encode(self.station.bay_status(m, bay, self.time_usec))
        if with_reason and answer.reason and not answer.ok:
            reply += b"".join(self.codec.encode(t) for t in statustext_messages(m, mav.MAV_SEVERITY_WARNING, answer.reason, 0))
        return reply

    def _on_radio(self, payload: bytes) -> None:
        """Frames the radio delivered: checked (a corrupted one is counted and dropped here),
        then relayed to the ground, each to its Cobot's API link and to the GCS link."""
        by_source: dict[int, list[bytes]] = {}
        for msg in self.radio_parser.parse(payload):
            reply = self._command(msg)
            if reply:  # a Cobot's command to the Home-base (a bay, a charge, a sample): answered on the radio
                self._to_swarm(reply, msg.get_srcSystem())
                continue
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
        self._step_station()
        if self.space is not None:
            self.space.step(self.dtn.dtn_time(self.time_usec))
        self.dtn.step(self.time_usec)
        self.air.flush()
        self._keep_faults()
        if self.time_usec >= self._next_heartbeat:
            self._next_heartbeat = self.time_usec + HEARTBEAT_US
            m, station = self.codec.mav, self.station
            hb = m.heartbeat_encode(mav.MAV_TYPE_CHARGING_STATION, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
            frames = [hb, station.battery_status(m), station.homebase_status(m, usec)]
            frames += [station.bay_status(m, bay, usec) for bay in range(1, station.bays.count + 1)]
            packed = [self.codec.encode(f) for f in frames]
            if self.tlog is not None:
                for frame in packed:
                    self.tlog.write(usec, frame)
            self.gateway.to_gcs(b"".join(packed))
        if self.time_usec >= self._next_status:
            self._next_status = self.time_usec + STATUS_US
            dropped = (self.gateway.dropped + self.clock.dropped + self.radio_parser.dropped + self.air.dropped
                       + self.bay_parser.dropped)
            dropped += self.space.malformed if self.space is not None else 0
            self.status.put(encode_status(self.codec, self.time_usec, mav.SS_NODE_KIND_HOMEBASE, dropped=dropped)
                            + self.radio.stats_frames(self.codec)
                            + self.codec.encode(status_message(self.codec.mav, self.dtn.agent, self.time_usec)))

    def _step_station(self) -> None:
        """The chargers' reports in, the power manager's step, the grants out, the lab's results."""
        station = self.station
        for payload in self.bay_sense.drain():
            for msg in self.bay_parser.parse(payload):
                if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_BAY_SENSE:
                    station.on_bay_sense(msg)
        for result in station.step(self.time_usec):
            self._send_result(result)
        if self.time_usec >= self._next_grants:
            self._next_grants = self.time_usec + GRANTS_US
            m = self.codec.mav
            self.chargers.put(b"".join(self.codec.encode(m.ss_bay_charge_encode(self.time_usec, w, bay))
                                       for bay, w in station.grants()))

    def _send_result(self, result: LabResult) -> None:
        """A sample's results: into RUN_DIR/lab (whole, through a rename) and to Earth as a bundle."""
        data, sid = result.to_json(), result.record.id
        self.lab_results += 1
        if self.run_dir is not None:
            folder = self.run_dir / "lab"
            folder.mkdir(parents=True, exist_ok=True)
            part = folder / f"{sid}.json.part"
            part.write_bytes(data)
            os.replace(part, folder / f"{sid}.json")
        try:
            self.dtn.agent.submit("lab", endpoint(EARTH_NODE, "science"), data, self.dtn.dtn_time(self.time_usec),
                                  RESULT_LIFETIME_MS)
        except QuotaFull:
            self._statustext(mav.MAV_SEVERITY_WARNING, f"Lab: results of sample {sid} not sent, the DTN store is full")
            return
        self._statustext(mav.MAV_SEVERITY_INFO, f"Lab: results of sample {sid} sent to Earth")

    async def run(self, stop: asyncio.Event) -> int:
        t = self.transport
        self.air.open(t, self.keys)
        self.status = t.publisher(self.keys.status(HOMEBASE_NODE))
        self.faults = t.publisher(self.keys.ctl_faults)
        self.chargers = t.publisher(self.keys.hb_chargers)
        self.bay_sense = t.inbox(self.keys.sim_bays)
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
            if self.tlog is not None:
                self.tlog.close()
        return 0
