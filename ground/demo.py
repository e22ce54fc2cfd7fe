"""`shapeshifter demo`: launch the default swarm, fly one short MAVSDK mission with Cobot 1, and
print what happened.

The swarm is `shapeshifter launch` run as a child process group, so the demo meets it as any
ground station would: MAVSDK on Cobot 1's API port (UDP 14540). Timeline lines carry simulation
time, read from the swarm's Zenoh clock as the launcher reads it, and wall time since the start.
Every exit path (done, failure, `--timeout`, Ctrl-C) stops the swarm: SIGTERM to the launcher,
which stops its children, then SIGKILL to the whole group if anything is left after a grace period.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import signal
import socket
import sys
import time
from contextlib import aclosing, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, AsyncIterator, Callable, Iterator

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan, MissionProgress
from mavsdk.asyncio.plugins.telemetry import Battery, FlightMode, LandedState, Position, StatusText, TelemetryAsync
from mavsdk.exceptions import MavsdkError
from mavsdk.logging import log_subscribe, log_unsubscribe

from fsw.core.clock import SimClock
from fsw.core.geo import GeoOrigin
from fsw.core.keys import SIM_NODE, Keys
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.transport import Transport, TransportError
from fsw.core.ports import API_LOCAL_BASE, API_REMOTE_BASE, GCS_LOCAL_PORT

SYSID = 1
API_PORT = API_REMOTE_BASE + SYSID - 1  # MAVSDK's port for Cobot 1, as PX4 SITL's instance 0
POINTS = 5
RADIUS_M = 5.0
ALT_M = 3.0
SLOW_SPEED_M_S = 1.2
ALTITUDE_EVERY_S = 5.0  # simulation seconds between altitude lines
STOP_WAIT_S = 10.0  # the launcher's own grace (4 s) and its shutdown, before SIGKILL to the group
AUTOPILOT_WAIT_S = 30.0
MILESTONES = ("swarm in lockstep", "Cobot 1 ready to arm", "mission uploaded", "armed", "mission started",
              "took off", "every mission item reached", "landed", "disarmed")
LANDED_WORDS = {LandedState.ON_GROUND: "on the ground", LandedState.TAKING_OFF: "taking off",
                LandedState.IN_AIR: "in the air", LandedState.LANDING: "landing"}


class DemoError(RuntimeError):
    """The flight cannot go on (no autopilot, refused command); the message says why."""


# --- pure parts: plan, timeline, summary ---------------------------------------------------------

def survey_plan(lat_deg: float, lon_deg: float, *, points: int = POINTS, radius_m: float = RADIUS_M,
                alt_m: float = ALT_M, slow_item: int = 2, slow_speed_m_s: float = SLOW_SPEED_M_S) -> MissionPlan:
    """`points` stops on a circle around home (the first due north) at `alt_m` above it; item
    `slow_item` changes the speed and the last one lands: small enough for the flat pad, and it
    exercises waypoints, DO_CHANGE_SPEED and NAV_LAND in one upload."""
    origin = GeoOrigin(lat_deg, lon_deg, 0.0)
    items = []
    for k in range(points):
        a = 2 * math.pi * k / points
        lat, lon, _ = origin.to_global(radius_m * math.cos(a), radius_m * math.sin(a), 0.0)
        items.append(MissionItem(
            latitude_deg=lat, longitude_deg=lon, relative_altitude_m=alt_m,
            speed_m_s=slow_speed_m_s if k == slow_item else float("nan"), is_fly_through=False,
            acceptance_radius_m=1.0,
            vehicle_action=MissionItem.VehicleAction.LAND if k == points - 1 else MissionItem.VehicleAction.NONE))
    return MissionPlan(items)


def timeline_line(sim_s: float | None, wall_s: float, text: str) -> str:
    """One timeline line: simulation time (once the swarm's clock is heard) and wall time."""
    sim = f"{sim_s:7.1f} s" if sim_s is not None else "      - s"
    return f"[sim {sim} | wall {wall_s:6.1f} s] {text}"


def cobots(count: int) -> str:
    return f"{count} Cobot" if count == 1 else f"{count} Cobots"


def path_length(points: list[tuple[float, float, float]]) -> float:
    """Length of a polyline in metres."""
    return sum(math.dist(a, b) for a, b in zip(points, points[1:]))


@dataclass(frozen=True)
class Summary:
    items_reached: int
    items_total: int
    flight_time_s: float | None  # simulation seconds from takeoff to landing (or to the last sample)
    distance_m: float
    battery_used_pct: float | None


def summary_lines(summary: Summary, run_dir: Path, sysid: int = SYSID) -> list[str]:
    """The closing report, with where to look next."""
    flight = f"{summary.flight_time_s:.1f} s of simulation time" if summary.flight_time_s is not None else "no takeoff"
    battery = f"{summary.battery_used_pct:.1f} %" if summary.battery_used_pct is not None else "unknown"
    return ["Summary",
            f"  mission items reached  {summary.items_reached}/{summary.items_total}",
            f"  flight time            {flight}",
            f"  distance flown         {summary.distance_m:.1f} m",
            f"  battery used           {battery}",
            f"  telemetry log          {run_dir / 'logs' / f'cobot-{sysid}.tlog'}",
            f"  plots                  shapeshifter plot {run_dir}"]


class Narrator:
    """Turns what MAVSDK reports into timeline lines, milestones and the summary. Each observer
    takes the stamp `t` (simulation seconds) and one MAVSDK item, and returns the line to print
    or None; nothing here waits or prints, so the wording and the arithmetic are unit-tested."""

    def __init__(self, items_total: int):
        self.items_total = items_total
        self.items_reached = 0
        self.reached: list[str] = []
        self.mode_now: FlightMode | None = None
        self.armed_now = False
        self.landed_now: LandedState | None = None
        self.takeoff_s: float | None = None
        self.landing_s: float | None = None
        self.last_s: float | None = None
        self.track: list[tuple[float, float, float]] = []  # (north, east, up) from the first position, while armed
        self.battery_pct: list[float] = []
        self._origin: GeoOrigin | None = None
        self._next_altitude_s = -math.inf

    def mark(self, milestone: str) -> None:
        if milestone not in self.reached:
            self.reached.append(milestone)

    def missing(self) -> list[str]:
        return [m for m in MILESTONES if m not in self.reached]

    @property
    def flight_over(self) -> bool:
        """Disarmed after arming: the Cobot will do nothing more by itself."""
        return "disarmed" in self.reached

    def mode(self, t: float, mode: FlightMode) -> str | None:
        before, self.mode_now = self.mode_now, mode
        if mode == before:
            return None
        return f"flight mode {mode.name}" if before is None else f"flight mode {before.name} -> {mode.name}"

    def progress(self, t: float, p: MissionProgress) -> str | None:
        if p.current <= self.items_reached or p.current > p.total:
            return None
        self.items_reached, self.items_total = p.current, p.total
        if p.current == p.total:
            self.mark("every mission item reached")
        return f"mission item {p.current}/{p.total} reached"

    def armed(self, t: float, armed: bool) -> str | None:
        before, self.armed_now = self.armed_now, armed
        if armed == before:
            return None
        self.mark("armed" if armed else "disarmed")
        return "armed" if armed else "disarmed"

    def landed(self, t: float, state: LandedState) -> str | None:
        before, self.landed_now = self.landed_now, state
        if state in (LandedState.TAKING_OFF, LandedState.IN_AIR) and self.takeoff_s is None:
            self.takeoff_s = t
            self.mark("took off")
        elif state == LandedState.ON_GROUND and self.takeoff_s is not None and self.landing_s is None:
            self.landing_s = t
            self.mark("landed")
        if before is None or state == before or state not in LANDED_WORDS:
            return None
        return LANDED_WORDS[state]

    def status(self, t: float, text: StatusText) -> str:
        return f"Cobot {SYSID} says ({text.type.name.lower()}): {text.text}"

    def position(self, t: float, p: Position) -> str | None:
        """Keep the track while armed; an altitude line every ALTITUDE_EVERY_S while airborne."""
        self.last_s = t
        if self._origin is None:
            self._origin = GeoOrigin(p.latitude_deg, p.longitude_deg, 0.0)
        if self.armed_now:
            self.track.append(self._origin.to_local(p.latitude_deg, p.longitude_deg, p.relative_altitude_m))
        airborne = self.takeoff_s is not None and self.landing_s is None
        if not airborne or t < self._next_altitude_s:
            return None
        self._next_altitude_s = t + ALTITUDE_EVERY_S
        return f"altitude {p.relative_altitude_m:.1f} m"

    def battery(self, t: float, b: Battery) -> None:
        if math.isfinite(b.remaining_percent):
            self.battery_pct.append(b.remaining_percent)

    def summary(self) -> Summary:
        end = self.landing_s if self.landing_s is not None else self.last_s
        flight = end - self.takeoff_s if self.takeoff_s is not None and end is not None else None
        used = self.battery_pct[0] - self.battery_pct[-1] if self.battery_pct else None
        return Summary(self.items_reached, self.items_total, flight, path_length(self.track), used)


def launch_argv(args: argparse.Namespace, run_dir: Path) -> list[str]:
    """`shapeshifter launch` as the demo runs it: plain status lines, the demo's own options."""
    return [sys.executable, "-m", "fsw.cli", "launch", "--cobots", str(args.cobots), "--speed", repr(args.speed),
            "--run-dir", str(run_dir), "--swarm", args.swarm, "--router", args.router, "--no-table"]


def swarm_ports(cobots: int) -> list[int]:
    """The UDP ports the demo (MAVSDK on Cobot 1's API port) and the swarm's gateway bind."""
    return [API_PORT, GCS_LOCAL_PORT, *range(API_LOCAL_BASE, API_LOCAL_BASE + cobots)]


def busy_udp_ports(ports: list[int]) -> list[int]:
    """The ports someone else holds (another swarm, ground station or test run)."""
    busy = []
    for port in ports:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("0.0.0.0", port))
            except OSError:
                busy.append(port)
    return busy


# --- the swarm and its clock ----------------------------------------------------------------------

class SimView:
    """Simulation time and lockstep membership, read from the swarm's Zenoh router."""

    def __init__(self, keys: Keys):
        self.keys = keys
        self._clock: SimClock | None = None
        self.members = 0
        self._parser = DatagramParser()
        self._status = asyncio.Event()
        self._transport: Transport | None = None

    def open(self, router: str) -> None:
        self._transport = Transport(router).open(asyncio.get_running_loop())
        self._clock = SimClock(self._transport, self.keys)
        self._transport.subscribe(self.keys.status(SIM_NODE), self._on_status)

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()

    @property
    def seconds(self) -> float | None:
        """Simulation time (None until the clock is heard)."""
        return self._clock.seconds if self._clock is not None else None

    def _on_status(self, key: str, payload: bytes) -> None:
        for msg in self._parser.parse(payload):
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_NODE_STATUS:
                self.members = msg.members
                self._status.set()

    async def wait_members(self, count: int) -> None:
        """Until the sim reports `count` Cobots in its lockstep barrier."""
        while self.members < count:
            self._status.clear()
            await self._status.wait()


class Timeline:
    """Prints stamped lines as things happen."""

    def __init__(self, sim: SimView):
        self.sim = sim
        self._start = time.monotonic()

    def wall(self) -> float:
        return time.monotonic() - self._start

    def now(self) -> float:
        """Simulation seconds, or wall seconds until the clock is heard."""
        return self.sim.seconds if self.sim.seconds is not None else self.wall()

    def say(self, text: str) -> None:
        print(timeline_line(self.sim.seconds, self.wall(), text), flush=True)


class Swarm:
    """`shapeshifter launch` in its own process group; its output goes to RUN_DIR/logs/launcher.out,
    and its alerts (a child that died, an error) to the timeline."""

    def __init__(self, argv: list[str], run_dir: Path, say: Callable[[str], None]):
        self.argv = argv
        self.out_path = run_dir / "logs" / "launcher.out"
        self.say = say
        self.router_up = asyncio.Event()
        self.failed: asyncio.Future[str] = asyncio.get_running_loop().create_future()
        self.proc: asyncio.subprocess.Process | None = None
        self._reader: asyncio.Task | None = None

    async def start(self) -> None:
        self.out_path.parent.mkdir(parents=True, exist_ok=True)
        self.proc = await asyncio.create_subprocess_exec(
            *self.argv, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT,
            stdin=asyncio.subprocess.DEVNULL, start_new_session=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        self._reader = asyncio.ensure_future(self._read())

    async def _read(self) -> None:
        """Copy the launcher's output; the first alert or the launcher's exit is the swarm's failure."""
        last_error = ""
        with open(self.out_path, "wb") as out:
            async for raw in self.proc.stdout:
                out.write(raw)
                out.flush()
                line = raw.decode(errors="replace").rstrip()
                if line.startswith("Swarm '"):
                    self.router_up.set()
                elif line.startswith("!!"):
                    self.say(f"launcher: {line[2:].strip()}")
                    self._fail(line[2:].strip())
                elif line.startswith("shapeshifter:"):
                    last_error = line.removeprefix("shapeshifter:").strip()
        code = await self.proc.wait()
        self._fail(f"the launcher exited with status {code}" + (f": {last_error}" if last_error else ""))

    def _fail(self, reason: str) -> None:
        if not self.failed.done():
            self.failed.set_result(reason)

    async def stop(self) -> None:
        """SIGTERM to the launcher (it stops its children), SIGKILL to the group after STOP_WAIT_S."""
        if self.proc is None:
            return
        if self.proc.returncode is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                await asyncio.wait_for(self.proc.wait(), STOP_WAIT_S)
            except asyncio.TimeoutError:
                self.say(f"the launcher did not stop within {STOP_WAIT_S:.0f} s: killing its process group")
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # anything of the swarm still left
        except ProcessLookupError:
            pass
        await self.proc.wait()
        await self._reader


# --- the flight ----------------------------------------------------------------------------------

async def _first(subscription: AsyncIterator[Any], accept: Callable[[Any], bool]) -> Any:
    async with aclosing(subscription) as items:
        async for item in items:
            if accept(item):
                return item


async def _follow(subscription: AsyncIterator[Any], observe: Callable[[float, Any], str | None],
                  timeline: Timeline, changed: asyncio.Event) -> None:
    """Feed every item of a MAVSDK subscription to `observe`, print the lines it makes."""
    async with aclosing(subscription) as items:
        async for item in items:
            line = observe(timeline.now(), item)
            if line:
                timeline.say(line)
            changed.set()


def _ready_to_arm(health) -> bool:
    return health.is_global_position_ok and health.is_home_position_ok and health.is_armable


async def _fly(drone, narrator: Narrator, timeline: Timeline) -> None:
    """Upload the survey, arm, start it, and narrate until the Cobot has landed and disarmed."""
    telemetry, action, mission = TelemetryAsync(drone), ActionAsync(drone), MissionAsync(drone)
    changed = asyncio.Event()
    follows = [(telemetry.subscribe_flight_mode(), narrator.mode), (telemetry.subscribe_armed(), narrator.armed),
               (telemetry.subscribe_landed_state(), narrator.landed), (telemetry.subscribe_status_text(), narrator.status),
               (telemetry.subscribe_position(), narrator.position), (telemetry.subscribe_battery(), narrator.battery),
               (mission.subscribe_mission_progress(), narrator.progress)]
    watchers = [asyncio.ensure_future(_follow(sub, observe, timeline, changed)) for sub, observe in follows]
    try:
        await _first(telemetry.subscribe_health(), _ready_to_arm)
        narrator.mark("Cobot 1 ready to arm")
        timeline.say(f"Cobot {SYSID} is ready to arm: sensors, position and home are good")
        home = await _first(telemetry.subscribe_home(), lambda h: True)
        await mission.set_return_to_launch_after_mission(False)
        await mission.upload_mission(survey_plan(home.latitude_deg, home.longitude_deg))
        narrator.mark("mission uploaded")
        timeline.say(f"mission uploaded: {POINTS} stops {RADIUS_M:g} m around home at {ALT_M:g} m, "
                     f"{SLOW_SPEED_M_S:g} m/s from the third, landing at the last")
        await action.arm()
        await mission.start_mission()
        narrator.mark("mission started")
        timeline.say("mission started")
        while not narrator.flight_over:
            changed.clear()
            await changed.wait()
    finally:
        for w in watchers:
            w.cancel()
        await asyncio.gather(*watchers, return_exceptions=True)


async def _demo_flight(args: argparse.Namespace, swarm: Swarm, sim: SimView, narrator: Narrator,
                       timeline: Timeline) -> None:
    """From the launcher's first line to the Cobot's disarm after landing."""
    await swarm.router_up.wait()
    sim.open(args.router)
    await sim.wait_members(args.cobots)
    narrator.mark("swarm in lockstep")
    timeline.say(f"the lockstep barrier holds {cobots(args.cobots)}")
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://0.0.0.0:{API_PORT}")
        drone = await mavsdk.first_autopilot(timeout_s=AUTOPILOT_WAIT_S)
        if drone is None:
            raise DemoError(f"no autopilot on UDP {API_PORT} within {AUTOPILOT_WAIT_S:.0f} s")
        timeline.say(f"MAVSDK connected to Cobot {SYSID} on udpin://0.0.0.0:{API_PORT}")
        await _fly(drone, narrator, timeline)


@contextmanager
def _mavsdk_log(path: Path) -> Iterator[None]:
    """MAVSDK's own log lines go to a file instead of interleaving with the timeline."""
    with open(path, "a", buffering=1) as out:
        log_subscribe(lambda level, message, file, line: out.write(f"{time.strftime('%H:%M:%S')} {level.name} {message}\n") > 0)
        try:
            yield
        finally:
            log_unsubscribe()


def _stop_event() -> asyncio.Event:
    """Set by Ctrl-C or SIGTERM, so that the swarm is stopped on the way out."""
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    return stop


async def _race(flight: asyncio.Future, stop: asyncio.Event, swarm: Swarm, timeout: float) -> str | None:
    """Run the flight until it ends, the swarm fails, a signal comes or `timeout` passes; None if
    the flight ended by itself, else why it was cut short."""
    stopped = asyncio.ensure_future(stop.wait())
    done, _ = await asyncio.wait([flight, stopped, swarm.failed], timeout=timeout, return_when=asyncio.FIRST_COMPLETED)
    for task in (flight, stopped):
        task.cancel()
    await asyncio.gather(flight, stopped, return_exceptions=True)
    if flight in done:
        try:
            flight.result()
        except (MavsdkError, TransportError, DemoError) as exc:
            return str(exc) or type(exc).__name__
        return None
    if stopped in done:
        return "interrupted"
    if swarm.failed in done:
        return f"the swarm failed: {swarm.failed.result()}"
    return f"timed out after {timeout:g} s"


async def _demo(args: argparse.Namespace, run_dir: Path) -> int:
    busy = busy_udp_ports(swarm_ports(args.cobots))
    if busy:
        _complain(f"UDP port(s) {', '.join(map(str, busy))} already in use: is another swarm, ground station or "
                  "test run going? Stop it and try again.")
        return 1
    stop = _stop_event()
    sim = SimView(Keys(args.swarm))
    timeline = Timeline(sim)
    narrator = Narrator(POINTS)
    swarm = Swarm(launch_argv(args, run_dir), run_dir, timeline.say)
    timeline.say(f"launching {cobots(args.cobots)} at speed {args.speed:g}; run folder {run_dir}")
    try:
        await swarm.start()
    except OSError as exc:
        _complain(f"cannot start the swarm: {exc}")
        return 1
    try:
        with _mavsdk_log(swarm.out_path.with_name("mavsdk.log")):
            flight = asyncio.ensure_future(_demo_flight(args, swarm, sim, narrator, timeline))
            problem = await _race(flight, stop, swarm, args.timeout)
    finally:
        timeline.say("stopping the swarm")
        await swarm.stop()
        sim.close()
    return report(narrator, run_dir, problem)


def report(narrator: Narrator, run_dir: Path, problem: str | None) -> int:
    """The summary (once the Cobot has armed) and the verdict; the exit status of the demo."""
    if "armed" in narrator.reached:
        print("\n".join(summary_lines(narrator.summary(), run_dir)))
    missing = narrator.missing()
    if problem is None and not missing:
        print("Demo complete: the mission was flown and the swarm stopped.")
        return 0
    if problem == "interrupted":
        _complain("interrupted; the swarm is stopped")
        return 130
    if not narrator.reached:
        _complain(f"{problem}; the launcher's output is in {run_dir / 'logs' / 'launcher.out'}")
        return 1
    what = problem or "the flight ended early"
    _complain(f"{what}; did not happen: {', '.join(missing)}" if missing else what)
    return 1


def _complain(message: str) -> None:
    print(f"shapeshifter demo: {message}", file=sys.stderr)


def run(args: argparse.Namespace, run_dir: Path) -> int:
    """`shapeshifter demo`: the exit status is 0 only if every milestone of the flight happened."""
    try:
        return asyncio.run(_demo(args, run_dir))
    except KeyboardInterrupt:  # before the signal handlers are installed: nothing is started yet
        return 130
