"""The simulator loop: lockstep HIL with every live Cobot, physics, clock, radio links and status.

Step k: sense the vehicles at t_k, host by host, and send each host on its lockstep link
(`hil/link.py`), as soon as its Cobots are sensed, one message of their HIL datagrams; while the
hosts step, publish every
SIM_RADIO_PERIOD the propagation table of t_k on `sim/links` (each radio node's share on
`sim/links/<node>`); apply each Cobot's motor commands as its answer to t_k arrives, until every
barrier member (a Cobot, whichever host runs it) has answered (or the barrier's deadline passes,
dropping the silent ones with their motors cut); let the docking faces pull, latch or part
(`sim_bridge/docking.py`), each Home-base bay's plate among the faces; feed each Cobot latched
in a bay from its charger, on the grant the Home-base last sent (`hb/chargers`), and publish
what the chargers measure on `sim/bays` at BAYS_HZ; advance pybullet by dt. The simulator's work
that needs no answer is done while it would otherwise wait: the step's critical path is the
sensing, the hosts' step, the last answers and pybullet. `speed` paces simulation time against
wall time (0 = as fast as possible). Presence tokens `hosted/<host>/cobot-<sysid>` spawn vehicles
and say which host steps them; a Cobot is in the lockstep while both its token and its host's
link are up. One that enters is waited for at its next step (as PX4's simulators wait for its
first actuator message), so no step passes before it can answer.
Simulation time holds at 0 until the `await_cobots` that the launcher started are present (or
START_TIMEOUT_S of wall time has passed): at --speed 0 a simulator stepping alone would otherwise
run seconds of simulated time before its Cobots' hosts are up.
"""

from __future__ import annotations

import json
import logging
import math
import os
import threading
import time
from pathlib import Path

from fsw.core.geo import GeoOrigin
from fsw.core.keys import HOMEBASE_SYSID, SIM_NODE, SIM_SYSID, Keys, radio_node_name, sysid_of_cobot_node
from fsw.core.mavlink import Codec, DatagramParser, mav
from fsw.core.node_status import encode_status
from fsw.core.params import ParamStore
from fsw.core.runtime import settle_heap
from fsw.core.transport import Inbox, Publisher, Transport, listen_host
from hil.barrier import LockstepBarrier
from hil.contract import actuator_answers, encode_batch, encode_step
from hil.link import SimLinks
from sim_bridge.airframe import Airframe
from sim_bridge.homebase import Bay, build_homebase, charger_limits
from sim_bridge.radio_links import RadioLinks
from sim_bridge.radio_model import RadioModel, encode_link_frames, node_shares
from sim_bridge.scene import build_scene
from sim_bridge.vehicle import SimVehicle

log = logging.getLogger("sim")

CLOCK_DIVIDER = 5  # sim/clock at SIM_RATE / 5
SPAWN_SPACING_M = 2.0
SPAWN_COLUMNS = 8
SPAWN_NORTH_M = 5.0
SPAWN_ROWS_PER_SIDE = 8  # 5..19 m from the Home-base: inside the default pad's flat square (21 m half side)
BAYS_EVERY = 25  # steps between SS_BAY_SENSE reports: 10 Hz at 250 Hz
START_TIMEOUT_S = 60.0  # wall seconds to wait for the awaited Cobots (`--await-cobots`) before starting without them


def spawn_point(sysid: int) -> tuple[float, float]:
    """(east, north) of a Cobot's spawn: rows of 8, 2 m apart; 8 rows northward from 5 m north of
    the Home-base (Cobots 1-64), the next 8 southward from 5 m south of it (65-128), both on the
    pad, then northward again beyond the first. A Cobot resting on the pad's box costs pybullet
    about half what one on the hills' heightfield does (100 Cobots: 9.3 -> 6.1 us a step each)."""
    i = sysid - 1
    col, row = i % SPAWN_COLUMNS, i // SPAWN_COLUMNS
    east = (col - (SPAWN_COLUMNS - 1) / 2) * SPAWN_SPACING_M
    if row < SPAWN_ROWS_PER_SIDE:  # north of the Home-base
        return east, SPAWN_NORTH_M + row * SPAWN_SPACING_M
    if row < 2 * SPAWN_ROWS_PER_SIDE:  # south of it
        return east, -(SPAWN_NORTH_M + (row - SPAWN_ROWS_PER_SIDE) * SPAWN_SPACING_M)
    return east, SPAWN_NORTH_M + (row - SPAWN_ROWS_PER_SIDE) * SPAWN_SPACING_M  # north again, past the first rows


class SimBridge:
    def __init__(self, params: ParamStore, transport: Transport, keys: Keys, *, speed: float,
                 duration: float | None, initial_soc: dict[int, float], await_cobots: int = 0,
                 spawn_at: dict[int, tuple[float, float]] | None = None, run_dir: Path | None = None):
        self.p = params
        self.transport = transport
        self.keys = keys
        self.speed = speed
        self.duration = duration
        self.initial_soc = initial_soc
        self.await_cobots = await_cobots
        self.rate = params["SIM_RATE"]
        self.dt = 1.0 / self.rate
        self.dt_usec = int(round(1e6 / self.rate))
        self.origin = GeoOrigin(params["SIM_ORIGIN_LAT"], params["SIM_ORIGIN_LON"], params["SIM_ORIGIN_ALT"])
        scene = build_scene(params, self.dt)
        self.terrain, self.world = scene.terrain, scene.world
        self.spawn_at = dict(spawn_at or {})  # declared spawns, (east, north) by system id; the others their row
        for sysid, (east, north) in self.spawn_at.items():
            if max(abs(east), abs(north)) > self.terrain.half:
                raise ValueError(f"--spawn {sysid}={east:g},{north:g}: outside the {2 * self.terrain.half:g} m terrain")
        self.airframe = Airframe.from_params(params)
        homebase_antenna = (0.0, 0.0, self.terrain.height_at(0.0, 0.0) + params["SIM_RADIO_HB_H"])
        self.radio = RadioLinks(self.world, RadioModel(params), scene.cave, homebase_antenna, self.airframe.size[2] / 2)
        self.links_period_usec = int(round(params["SIM_RADIO_PERIOD"] * 1e6))
        self.barrier = LockstepBarrier(params["SIM_LOCK_TMO"])
        self.vehicles: dict[int, SimVehicle] = {}
        self.docking = scene.docking
        half_height = self.airframe.size[2] / 2
        self.bays: list[Bay] = build_homebase(self.world, self.terrain, int(params["SIM_HB_BAYS"]), params["SIM_HB_BAY_R"],
                                              half_height)
        self.plates = {bay.partner_id: bay.plate for bay in self.bays}
        self.faces: dict = dict(self.plates)  # the docking model's faces: the plates and every spawned Cobot
        self.ground = scene.ground
        self.charger = charger_limits(params)
        self.run_dir = run_dir
        self._was_full: dict[int, bool] = {}
        self.grant_parser = DatagramParser()  # SS_BAY_CHARGE from the Home-base; anything else is counted and dropped
        self._grants: Inbox | None = None
        self.present: dict[int, str] = {}  # Cobot whose presence token is up -> its host
        self.host_of: dict[int, str] = {}  # Cobot in the lockstep (present, its host linked) -> its host
        self.links = SimLinks(self._on_actuator, self._on_link, (listen_host(transport.endpoint), 0))
        self._share_pubs: dict[int, Publisher] = {}  # sim/links/<node> by radio node
        self.codec = Codec(SIM_SYSID, 0)
        self.dropped = 0  # actuator frames refused: malformed, or for a Cobot the host does not step
        self.time_usec = 0
        self._applied: set[int] = set()  # vehicles whose motor commands for this step are applied
        self._next_links = 0
        self._presence = Inbox(keyed=True, wake=self.links.wake)

    # --- what arrived ----------------------------------------------------------------------------
    def _wait(self, timeout_s: float) -> None:
        """Until a host's message or a presence change arrives (handled here) or `timeout_s` passes."""
        self.links.wait(timeout_s)
        for key, alive in self._presence.drain():
            self._on_presence(key, alive)

    def _on_presence(self, key: str, alive: bool) -> None:
        sysid = sysid_of_cobot_node(self.keys.node_of(key))
        if sysid is None:
            return
        host = self.keys.host_of(key)
        if alive:
            self.present[sysid] = host
            log.info("cobot %d present on %s", sysid, host)
            if host in self.links.hosts:
                self._enter(sysid, host)
        elif self.present.get(sysid) == host:  # not a Cobot that has moved to another host since
            del self.present[sysid]
            self._leave(sysid, "vanished")

    def _on_link(self, host: str, up: bool) -> None:
        log.info("%s %s its lockstep link", host, "opened" if up else "lost")
        for sysid, on in list(self.present.items()):
            if on == host:
                if up:
                    self._enter(sysid, host)
                else:
                    self._leave(sysid, "lost its host's link")

    def _enter(self, sysid: int, host: str) -> None:
        """The Cobot enters the lockstep: waited for from the next step on."""
        self.host_of[sysid] = host
        if sysid not in self.vehicles:
            self._spawn(sysid)
        self.barrier.expect(sysid)

    def _leave(self, sysid: int, why: str) -> None:
        if self.host_of.pop(sysid, None) is None:
            log.info("cobot %d %s (out of the lockstep already)", sysid, why)
            return
        self.barrier.remove(sysid)
        self.vehicles[sysid].cut_motors()
        log.warning("cobot %d %s: removed from the barrier, motors cut", sysid, why)

    # --- the Home-base's bays -------------------------------------------------------------------
    def _step_bays(self) -> None:
        """Before the vehicles' power step: which Cobot is latched on each plate, and its grant."""
        if self._grants is not None:
            for payload in self._grants.drain():
                self._on_grants(payload)
        latched = {b: a for a, b in self.docking.joints if b in self.plates}
        for bay in self.bays:
            cobot = latched.get(bay.partner_id, 0)
            if bay.full and not self._was_full.get(bay.pose.bay):
                self._write_charge(bay)  # the charge ended at its cut-off
            self._was_full[bay.pose.bay] = bay.full
            if cobot != bay.cobot:
                previous = self.vehicles.get(bay.cobot)
                if previous is not None:
                    self._write_charge(bay)
                    previous.bay = None
                vehicle = self.vehicles.get(cobot)
                bay.latch(cobot, vehicle.battery.soc if vehicle is not None else math.nan, self.time_usec)
                log.info("bay %d: %s", bay.pose.bay, f"cobot {cobot} latched, contacts closed" if cobot else "contacts open")
                if vehicle is not None:
                    vehicle.bay = bay
            bay.granted_now = bay.grant(self.time_usec)

    def _write_charge(self, bay: Bay) -> None:
        """A charge's books at its end (full, or the contacts opened), in RUN_DIR/bays: whole, by a rename."""
        vehicle = self.vehicles.get(bay.cobot)
        if self.run_dir is None or vehicle is None:
            return
        record = bay.record(vehicle.battery.soc, self.time_usec)
        log.info("bay %d: charge of cobot %d: %s", bay.pose.bay, bay.cobot, record)
        folder = self.run_dir / "bays"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"bay-{bay.pose.bay}-cobot-{bay.cobot}-{bay.latched_at_us // 1000}.json"
        part = path.with_suffix(".part")
        part.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
        os.replace(part, path)

    def _on_grants(self, payload: bytes) -> None:
        for msg in self.grant_parser.parse(payload):
            bay = msg.bay if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_BAY_CHARGE else 0
            if not 1 <= bay <= len(self.bays) or not msg.granted >= 0.0:
                self.dropped += 1
                continue
            target = self.bays[bay - 1]
            target.granted_w, target.granted_at_us = min(msg.granted, 1e4), self.time_usec

    def _bay_frames(self) -> bytes:
        """SS_BAY_SENSE of every bay: what its charger measures."""
        frames = []
        for bay in self.bays:
            flow, vehicle = bay.flow, self.vehicles.get(bay.cobot)
            closed = bay.cobot != 0 and vehicle is not None
            voltage = vehicle.battery.voltage if closed else float("nan")
            power, wanted = (flow.input_w, flow.wanted_w) if closed and flow is not None else (0.0, 0.0)
            # what the charger puts out, into the Cobot (its loads and its battery): the charger's own reading
            current = power * self.charger.efficiency / voltage if closed and voltage > 0.0 else 0.0
            frames.append(self.codec.encode(self.codec.mav.ss_bay_sense_encode(
                self.time_usec, voltage, current, power, wanted, bay.books.taken, bay.pose.bay, bay.cobot, int(bay.full))))
        return b"".join(frames)

    def _spawn(self, sysid: int) -> None:
        east, north = self.spawn_at.get(sysid) or spawn_point(sysid)
        z = self.terrain.height_at(east, north) + self.airframe.size[2] / 2 + 0.01
        soc = self.initial_soc.get(sysid, 1.0)
        self.vehicles[sysid] = SimVehicle(sysid, self.world, self.airframe, self.p, self.origin, (east, north, z), soc,
                                          self.ground)
        self.faces[sysid] = self.vehicles[sysid]
        log.info("spawned cobot %d at E %.1f N %.1f (battery %.0f %%)", sysid, east, north, soc * 100)

    def _on_actuator(self, host: str, payload: bytes) -> None:
        """One host's answers: a HIL_ACTUATOR_CONTROLS frame per Cobot it steps."""
        answers, dropped = actuator_answers(payload)
        self.dropped += dropped
        for sysid, time_usec, controls, armed in answers:
            if self.host_of.get(sysid) != host:  # not present, or stepped by another host
                self.dropped += 1
                continue
            joined = self.barrier.answer(sysid, time_usec)
            if joined:
                log.info("cobot %d joined the lockstep barrier", sysid)
            if not (joined or time_usec == self.time_usec):
                continue
            vehicle = self.vehicles[sysid]
            vehicle.set_controls(controls, armed)
            if time_usec == self.time_usec and sysid not in self._applied:
                vehicle.apply_controls(self.dt)
                self._applied.add(sysid)

    # --- the loop ----------------------------------------------------------------------------
    def run(self, stop: threading.Event) -> int:
        t = self.transport
        t.offer(self.keys.sim_lockstep, str(self.links.port).encode())
        t.presence_inbox(self.keys.hosted("*", "cobot-$*"), self._presence)
        t.declare_presence(self.keys.alive(SIM_NODE))
        clock = t.publisher(self.keys.clock)
        links = t.publisher(self.keys.sim_links)
        status = t.publisher(self.keys.status(SIM_NODE))
        bays = t.publisher(self.keys.sim_bays)
        self._grants = t.inbox(self.keys.hb_chargers)
        next_status = 0.0
        step = 0
        try:
            self._await_start(stop, status)
            settle_heap()
            pace_wall, pace_sim = time.monotonic(), 0.0
            while not stop.is_set():
                sim_t = self.time_usec * 1e-6
                if self.duration is not None and sim_t >= self.duration:
                    log.info("duration %.1f s reached", self.duration)
                    break
                self._step_bays()
                self._lockstep(links)
                for sysid, vehicle in self.vehicles.items():
                    if sysid not in self._applied:
                        vehicle.apply_controls(self.dt)
                self.docking.step(self.faces)
                self.world.step()
                step += 1
                self.time_usec = step * self.dt_usec
                if self.bays and step % BAYS_EVERY == 0:
                    bays.put(self._bay_frames())
                if step % CLOCK_DIVIDER == 0:
                    clock.put(self.codec.encode(self.codec.mav.system_time_encode(0, self.time_usec // 1000)))
                now = time.monotonic()
                if now >= next_status:
                    next_status = now + 1.0
                    status.put(self._status_frame())
                if self.speed > 0:
                    ahead = pace_wall + (self.time_usec * 1e-6 - pace_sim) / self.speed - now
                    if ahead > 0:
                        stop.wait(ahead)
                    elif ahead < -0.5:  # far behind: do not sprint to catch up, re-anchor
                        pace_wall, pace_sim = now, self.time_usec * 1e-6
        finally:
            self.links.close()
            self.world.close()
        return 0

    def _await_start(self, stop: threading.Event, status: Publisher) -> None:
        """Hold simulation time at 0 until `await_cobots` Cobots are present (START_TIMEOUT_S at most)."""
        if self.await_cobots:
            log.info("waiting for %d cobots before the first step", self.await_cobots)
        deadline = time.monotonic() + START_TIMEOUT_S
        while not stop.is_set() and len(self.host_of) < self.await_cobots:
            now = time.monotonic()
            if now >= deadline:
                log.warning("%d of %d cobots present after %.0f s: starting without the others",
                            len(self.host_of), self.await_cobots, START_TIMEOUT_S)
                return
            status.put(self._status_frame())
            self._wait(min(1.0, deadline - now))

    def _lockstep(self, links: Publisher) -> None:
        """Send step k to each host as soon as its Cobots are sensed, publish the propagation
        table when due, then wait until every member answered or the deadline."""
        self._applied.clear()
        self._wait(0.0)
        by_host: dict[str, list[int]] = {}
        for sysid, host in self.host_of.items():
            by_host.setdefault(host, []).append(sysid)
        for host, sysids in by_host.items():
            self.links.send(host, encode_batch(
                (sysid, encode_step(self.codec, self.vehicles[sysid].sense(self.time_usec, self.dt))) for sysid in sysids))
        for sysid, vehicle in self.vehicles.items():
            if sysid not in self.host_of:
                vehicle.refresh()
        if self.time_usec >= self._next_links:
            self._next_links += self.links_period_usec
            self._publish_links(links)
        barrier = self.barrier
        barrier.begin_step(self.time_usec, time.monotonic())
        while not barrier.complete:
            remaining = barrier.deadline - time.monotonic()
            if remaining <= 0:
                break
            self._wait(remaining)
        for sysid in barrier.expire(time.monotonic()):
            self.vehicles[sysid].cut_motors()
            log.warning("cobot %d silent for %.2f s: dropped from the barrier, motors cut", sysid, barrier.timeout_s)

    def _publish_links(self, whole: Publisher) -> None:
        """The propagation table at the current step, from every spawned Cobot and the Home-base:
        whole on `sim/links`, and each radio node's share on `sim/links/<node>`."""
        bodies = {sysid: vehicle.state[0] for sysid, vehicle in self.vehicles.items()}
        frames = encode_link_frames(self.codec, self.time_usec, self.radio.table(bodies))
        whole.put(b"".join(frame for _, frame in frames))
        for node, share in node_shares(frames, [*bodies, HOMEBASE_SYSID]).items():
            pub = self._share_pubs.get(node)
            if pub is None:
                pub = self._share_pubs[node] = self.transport.publisher(self.keys.sim_links_of(radio_node_name(node)))
            pub.put(share)

    def _status_frame(self) -> bytes:
        links = self.links
        return encode_status(self.codec, self.time_usec, mav.SS_NODE_KIND_SIM, members=len(self.barrier.members),
                             dropped=self.dropped + links.bad_links + links.dropped_steps)
