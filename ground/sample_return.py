"""`shapeshifter scenario sample-return`: the report's mission loop, driven as a ground station.

It launches a swarm (one Cobot, the Home-base, Earth across a short light time) and, as a
pymavlink-style script on the GCS link (UDP 14550, the dialect's own codec) drives it: Cobot 1
takes off, flies SITE_EAST_M out, lands and takes a sample, flies back and docks in a charging
bay (MAV_CMD_SS_GO_BAY), charges to full; the Home-base's lab analyses the sample (PIXL and the
chromatograph, for the declared durations) and sends the results to Earth. Every command is sent
again until it is answered, as a ground station does over a lossy radio. A timeline (simulation
and wall time) prints each step with the battery, the temperatures and the Home-base's power;
the end is a summary, also written to RUN_DIR/sample-return.json. Exit status 0 when the
results reached Earth and the Cobot is full and warm in its bay, 1 if not (or after
--timeout), 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

from fsw.core.geo import GeoOrigin
from fsw.core.keys import HOMEBASE_SYSID, Keys
from fsw.core.mavlink import Codec, DatagramParser, MAVLinkMessage, mav
from fsw.core.ports import GCS_LOCAL_PORT, GCS_REMOTE_PORT
from ground.demo import SimView, Swarm, Timeline, _stop_event, busy_udp_ports

SYSID = 1
SITE_EAST_M = 100.0  # the sample site: this far east of the Cobot's spawn, off the pad
CRUISE_ALT_M = 10.0
RESEND_S = 1.0  # a command not answered within this wall time is sent again
GCS_SYSID, GCS_COMPID = 255, mav.MAV_COMP_ID_MISSIONPLANNER
SAMPLER_HOLDING = mav.SS_SAMPLER_STATE_HOLDING
LIGHT_AU = 0.01  # Earth 5 s of light away: the scenario's results arrive within its run
IDLE_A = 0.05  # below this the battery neither charges nor discharges (full, the charger carrying the loads)
REPORT_EVERY_S = 60.0  # simulation seconds between the timeline's status lines


class ScenarioError(RuntimeError):
    """A step was refused or never happened; the message says which."""


@dataclass
class Outcome:
    """What the summary reports (and the acceptance test reads)."""
    sample_id: int = 0
    ground: int = 0
    battery_pct: int = -1
    charge_state: int = 0
    bay: int = 0
    bay_state: int = -1
    electronics_c: float = math.nan
    battery_c: float = math.nan
    cold: bool = True
    results_at_earth: list[str] | None = None
    sim_s: float = 0.0
    wall_s: float = 0.0


class GroundStation(asyncio.DatagramProtocol):
    """The GCS link's other end: every message heard kept by (system, type); commands resent until
    their COMMAND_ACK comes back."""

    def __init__(self, port_offset: int = 0):
        self.codec = Codec(GCS_SYSID, GCS_COMPID)
        self.parser = DatagramParser()
        self.remote = ("127.0.0.1", GCS_LOCAL_PORT + port_offset)
        self.latest: dict[tuple[int, str], MAVLinkMessage] = {}
        self.bays: dict[int, MAVLinkMessage] = {}  # the Home-base's SS_BAY_STATUS, by bay
        self.texts: list[tuple[int, str]] = []
        self.on_text: Callable[[int, str], None] = lambda system, text: None
        self._acks: dict[tuple[int, int], asyncio.Future[int]] = {}
        self._heard = asyncio.Event()
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr) -> None:
        for msg in self.parser.parse(data):
            source, kind = msg.get_srcSystem(), msg.get_type()
            self.latest[(source, kind)] = msg
            if kind == "SS_BAY_STATUS" and source == HOMEBASE_SYSID:
                self.bays[msg.bay] = msg
            elif kind == "STATUSTEXT":
                self.texts.append((source, msg.text))
                self.on_text(source, msg.text)
            elif kind == "COMMAND_ACK" and msg.target_system == GCS_SYSID:
                waiting = self._acks.get((source, msg.command))
                if waiting is not None and not waiting.done() and msg.result != mav.MAV_RESULT_IN_PROGRESS:
                    waiting.set_result(msg.result)
            self._heard.set()

    def send(self, msg) -> None:
        if self.transport is not None:
            self.transport.sendto(self.codec.encode(msg), self.remote)

    def heartbeat(self) -> None:
        self.send(self.codec.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))

    async def command(self, target: int, command: int, *params: float, tries: int = 30,
                      position: tuple[float, float, float] | None = None) -> int:
        """Send until answered; the MAV_RESULT. With `position` a COMMAND_INT (lat, lon deg; alt m AMSL)."""
        p = (list(params) + [0.0] * 7)[:7]
        component = 0 if target == HOMEBASE_SYSID else 1
        if position is not None:
            lat, lon, alt = position
            msg = self.codec.mav.command_int_encode(target, component, mav.MAV_FRAME_GLOBAL, command, 0, 0, *p[:4],
                                                    round(lat * 1e7), round(lon * 1e7), alt)
        else:
            msg = self.codec.mav.command_long_encode(target, component, command, 0, *p)
        future: asyncio.Future[int] = asyncio.get_running_loop().create_future()
        self._acks[(target, command)] = future
        try:
            for _ in range(tries):
                self.send(msg)
                try:
                    return await asyncio.wait_for(asyncio.shield(future), RESEND_S)
                except asyncio.TimeoutError:
                    continue
        finally:
            self._acks.pop((target, command), None)
        raise ScenarioError(f"system {target} never answered command {command}")

    def get(self, system: int, kind: str) -> MAVLinkMessage | None:
        return self.latest.get((system, kind))

    async def until(self, condition: Callable[[], bool]) -> None:
        while not condition():
            self._heard.clear()
            await self._heard.wait()


class SampleReturn:
    """The scenario's steps, one after the other, each waiting for what a user would see."""

    def __init__(self, gs: GroundStation, timeline: Timeline, run_dir: Path):
        self.gs = gs
        self.timeline = timeline
        self.run_dir = run_dir
        self.outcome = Outcome()
        self._next_report = 0.0

    def say(self, text: str) -> None:
        self.timeline.say(text)

    def status_line(self) -> str:
        gs = self.gs
        bat, th, hb = gs.get(SYSID, "BATTERY_STATUS"), gs.get(SYSID, "SS_THERMAL_STATUS"), gs.get(HOMEBASE_SYSID, "SS_HOMEBASE_STATUS")
        parts = []
        if bat is not None:
            amps = bat.current_battery / 100
            state = ("charging" if bat.charge_state == mav.MAV_BATTERY_CHARGE_STATE_CHARGING
                     else "discharging" if amps > IDLE_A else "idle")
            parts.append(f"battery {bat.battery_remaining} % {amps:+.2f} A {state}")
        if th is not None:
            parts.append(f"electronics {th.electronics_temp:.1f} C, battery {th.battery_temp:.1f} C, heater {th.heater_duty * 100:.0f} %")
        if hb is not None:
            parts.append(f"Home-base supply {hb.supply:.0f} W, bays {hb.charging:.0f} W, lab {hb.lab:.0f} W, "
                         f"aux battery {hb.battery_soc * 100:.0f} %")
        return "; ".join(parts) or "no telemetry yet"

    async def watch(self) -> None:
        """A status line every REPORT_EVERY_S of simulation time, and the heartbeat each wall second."""
        while True:
            self.gs.heartbeat()
            now = self.timeline.now()
            if now >= self._next_report:
                self._next_report = now + REPORT_EVERY_S
                self.say(self.status_line())
            await asyncio.sleep(1.0)

    async def expect(self, target: int, what: str, command: int, *params: float, **kw) -> None:
        result = await self.gs.command(target, command, *params, **kw)
        if result != mav.MAV_RESULT_ACCEPTED:
            reason = next((t for s, t in reversed(self.gs.texts) if s == target), "")
            raise ScenarioError(f"{what} refused (MAV_RESULT {result}){': ' + reason if reason else ''}")
        self.say(what)

    def _position(self) -> MAVLinkMessage | None:
        return self.gs.get(SYSID, "GLOBAL_POSITION_INT")

    async def take_off(self) -> None:
        gs = self.gs
        await gs.until(lambda: self._position() is not None and gs.get(SYSID, "SYS_STATUS") is not None
                       and gs.get(SYSID, "SYS_STATUS").onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK)
        await self.expect(SYSID, "takeoff mode", mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        await self.expect(SYSID, "armed", mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        await gs.until(lambda: self._position().relative_alt > 2000)
        self.say(f"airborne: {self.status_line()}")

    async def fly_to(self, lat: float, lon: float, alt_amsl: float) -> None:
        await self.expect(SYSID, f"flying to {lat:.6f}, {lon:.6f}", mav.MAV_CMD_DO_REPOSITION, -1,
                          mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan, position=(lat, lon, alt_amsl))
        origin = GeoOrigin(lat, lon, alt_amsl)

        def arrived() -> bool:
            p = self._position()
            north, east, _ = origin.to_local(p.lat * 1e-7, p.lon * 1e-7, p.alt * 1e-3)
            return math.hypot(north, east) < 1.0
        await self.gs.until(arrived)
        self.say(f"arrived: {self.status_line()}")

    async def land(self) -> None:
        await self.expect(SYSID, "landing", mav.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        await self.gs.until(lambda: (hb := self.gs.get(SYSID, "HEARTBEAT")) is not None
                            and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        self.say("landed and disarmed")

    async def sample(self) -> None:
        await self.expect(SYSID, "sampling", mav.MAV_CMD_SS_SAMPLE, 1)
        await self.gs.until(lambda: (s := self.gs.get(SYSID, "SS_SAMPLER_STATUS")) is not None
                            and s.state == SAMPLER_HOLDING)
        s = self.gs.get(SYSID, "SS_SAMPLER_STATUS")
        self.outcome.sample_id, self.outcome.ground = s.sample_id, s.ground
        ground = mav.enums["SS_GROUND"][s.ground].name.removeprefix("SS_GROUND_")
        self.say(f"sample {s.sample_id} sealed and stowed: {ground} at {s.lat * 1e-7:.6f}, {s.lon * 1e-7:.6f}")

    async def dock(self) -> None:
        await self.expect(SYSID, "going to a bay", mav.MAV_CMD_SS_GO_BAY, 0)
        await self.gs.until(lambda: self._bay_of_cobot() is not None
                            and self._bay_of_cobot().state == mav.SS_BAY_STATE_CHARGING)
        self.say(f"docked in bay {self._bay_of_cobot().bay}, charging: {self.status_line()}")

    def _bay_of_cobot(self) -> MAVLinkMessage | None:
        return next((m for m in self.gs.bays.values() if m.cobot == SYSID), None)

    async def analyse(self) -> None:
        number = self.outcome.sample_id % 100_000
        await self.gs.until(lambda: (h := self.gs.get(HOMEBASE_SYSID, "SS_HOMEBASE_STATUS")) is not None
                            and h.samples_held >= 1)
        self.say(f"sample {self.outcome.sample_id} handed over to the lab")
        await self.expect(HOMEBASE_SYSID, "lab runs queued (PIXL, chromatograph)", mav.MAV_CMD_SS_LAB_RUN, SYSID,
                          number, 0)

    async def results_and_full(self) -> None:
        archive = self.run_dir / "earth" / "science" / "homebase"

        def at_earth() -> list[str]:
            return sorted(str(p) for p in archive.glob("*.bin")) if archive.is_dir() else []

        def full() -> bool:
            bay = self._bay_of_cobot()
            return bay is not None and bay.state == mav.SS_BAY_STATE_FULL
        said_full = said_earth = False
        while not (said_full and said_earth):
            await asyncio.sleep(0.5)
            if full() and not said_full:
                said_full = True
                self.say(f"charge complete: {self.status_line()}")
            if at_earth() and not said_earth:
                said_earth = True
                self.say(f"the lab's results are at Earth: {', '.join(at_earth())}")
        o = self.outcome
        o.results_at_earth = at_earth()
        bat, th, bay = self.gs.get(SYSID, "BATTERY_STATUS"), self.gs.get(SYSID, "SS_THERMAL_STATUS"), self._bay_of_cobot()
        o.battery_pct, o.charge_state = bat.battery_remaining, bat.charge_state
        o.electronics_c, o.battery_c, o.cold = th.electronics_temp, th.battery_temp, bool(th.cold)
        o.bay, o.bay_state = bay.bay, bay.state
        o.sim_s, o.wall_s = self.timeline.now(), self.timeline.wall()

    async def run(self) -> None:
        await self.take_off()
        start = self._position()
        home_alt = start.alt * 1e-3 - start.relative_alt * 1e-3
        origin = GeoOrigin(start.lat * 1e-7, start.lon * 1e-7, home_alt)
        lat, lon, _ = origin.to_global(0.0, SITE_EAST_M, 0.0)
        await self.fly_to(lat, lon, home_alt + CRUISE_ALT_M)
        await self.land()
        await self.sample()
        await self.take_off()
        await self.fly_to(start.lat * 1e-7, start.lon * 1e-7, home_alt + CRUISE_ALT_M)
        await self.dock()
        await self.analyse()
        await self.results_and_full()


def launch_argv(args: argparse.Namespace, run_dir: Path) -> list[str]:
    return [sys.executable, "-m", "fsw.cli", "launch", "--cobots", "1", "--speed", repr(args.speed), "--run-dir",
            str(run_dir), "--swarm", args.swarm, "--router", args.router, "--no-table", "--earth",
            "--earth-distance-au", repr(LIGHT_AU), "--pass-first", "0", "--pass-length", "86400", "--pass-rate", "64000",
            "--hb-param", f"SS_LAB_PIXL_T={args.pixl_s!r}", "--hb-param", f"SS_LAB_GC_T={args.gc_s!r}"]


async def _scenario(args: argparse.Namespace, run_dir: Path) -> int:
    busy = busy_udp_ports([GCS_REMOTE_PORT, GCS_LOCAL_PORT])
    if busy:
        print(f"shapeshifter scenario: UDP port(s) {', '.join(map(str, busy))} already in use: is another swarm "
              "or ground station running?", file=sys.stderr)
        return 1
    stop = _stop_event()
    sim = SimView(Keys(args.swarm))
    timeline = Timeline(sim)
    swarm = Swarm(launch_argv(args, run_dir), run_dir, timeline.say)
    loop = asyncio.get_running_loop()
    transport, gs = await loop.create_datagram_endpoint(GroundStation, local_addr=("127.0.0.1", GCS_REMOTE_PORT))
    gs.on_text = lambda system, text: timeline.say(f"[{'homebase' if system == HOMEBASE_SYSID else f'cobot-{system}'}] {text}")
    scenario = SampleReturn(gs, timeline, run_dir)
    timeline.say(f"sample-return: launching one Cobot, the Home-base and Earth; run folder {run_dir}")
    problem = None
    try:
        await swarm.start()
        await swarm.router_up.wait()
        sim.open(args.router)
        watcher = asyncio.ensure_future(scenario.watch())
        steps = asyncio.ensure_future(scenario.run())
        stopped = asyncio.ensure_future(stop.wait())
        done, _ = await asyncio.wait([steps, stopped, swarm.failed], timeout=args.timeout,
                                     return_when=asyncio.FIRST_COMPLETED)
        for task in (steps, stopped, watcher):
            task.cancel()
        await asyncio.gather(steps, stopped, watcher, return_exceptions=True)
        if steps in done:
            try:
                steps.result()
            except ScenarioError as exc:
                problem = str(exc)
        elif stopped in done:
            problem = "interrupted"
        elif swarm.failed in done:
            problem = f"the swarm failed: {swarm.failed.result()}"
        else:
            problem = f"timed out after {args.timeout:g} s"
    finally:
        timeline.say("stopping the swarm")
        await swarm.stop()
        sim.close()
        transport.close()
    return _report(scenario.outcome, run_dir, problem)


def _report(o: Outcome, run_dir: Path, problem: str | None) -> int:
    (run_dir / "sample-return.json").write_text(json.dumps(asdict(o), indent=2, sort_keys=True) + "\n")
    full = o.bay_state == mav.SS_BAY_STATE_FULL
    warm = not o.cold and o.electronics_c >= 0.0
    print(f"Summary: sample {o.sample_id or '-'}; battery {o.battery_pct} % in bay {o.bay or '-'} "
          f"({'full' if full else 'not full'}); electronics {o.electronics_c:.1f} C, battery {o.battery_c:.1f} C; "
          f"results at Earth: {len(o.results_at_earth or [])}; {o.sim_s:.0f} s simulated in {o.wall_s:.0f} s")
    if problem is None and full and warm and o.results_at_earth:
        print("Sample return complete: the sample's results are at Earth, the Cobot full and warm in its bay.")
        return 0
    if problem == "interrupted":
        print("shapeshifter scenario: interrupted; the swarm is stopped", file=sys.stderr)
        return 130
    print(f"shapeshifter scenario: {problem or 'the scenario did not finish'}; logs in {run_dir / 'logs'}",
          file=sys.stderr)
    return 1


def run(args: argparse.Namespace, run_dir: Path) -> int:
    try:
        return asyncio.run(_scenario(args, run_dir))
    except KeyboardInterrupt:
        return 130
