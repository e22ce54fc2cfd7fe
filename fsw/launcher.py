"""The launcher: Zenoh router, child processes, live status table, orderly shutdown.

Children (the sim, the homebase and the Cobot hosts, each host running a share of the Cobots) are
started with `asyncio.create_subprocess_exec` (never fork after Zenoh is open), each with its own
log file in the run folder. A host that dies is reported with its exit status, and so is each of
its Cobots; a Cobot that stops inside a host that runs on (its flight software raised) is
reported when its presence token vanishes. The others keep running. Ctrl-C, SIGTERM or the end of
`--duration` (simulation seconds) stop every child: SIGTERM first, SIGKILL for any still alive
after the grace period.
"""

from __future__ import annotations

import asyncio
import datetime as dt
import logging
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from fsw.core.clock import SimClock
from fsw.core.faults import FaultError, decode_table, describe
from fsw.core.keys import EARTH_NODE, HOMEBASE_NODE, SIM_NODE, Keys, cobot_node, host_name, sysid_of_cobot_node
from fsw.core.mavlink import DatagramParser, mav, px4_mode_parts
from fsw.core.router import READY as ROUTER_READY
from fsw.core.transport import Transport, TransportError

log = logging.getLogger("launcher")

STOP_GRACE_S = 4.0
ROUTER_WAIT_S = 15.0  # for the router process to listen
VANISHED_GRACE_S = 1.0  # a Cobot gone this long while its host runs on has stopped inside the host
MODE_NAMES = {(1, 0): "MANUAL", (2, 0): "ALTCTL", (3, 0): "POSCTL", (4, 1): "READY", (4, 2): "TAKEOFF",
              (4, 3): "HOLD", (4, 4): "MISSION", (4, 5): "RTL", (4, 6): "LAND", (5, 0): "ACRO",
              (6, 0): "OFFBOARD", (7, 0): "STAB"}


# Below this many Cobots a host of its own costs more than the core it adds: a lockstep step waits
# for every host's answer, and each adds processes that share the two cores (with the lockstep link,
# alternating runs: 6 Cobots 7.0-7.1x on one host, 5.2-7.0x on two; 16: 3.3-3.4x on one, 2.6-2.7x on
# two; 32: 1.75x on one, 2.25x on two; 48: 0.72-0.82x on one, 1.09-1.13x on two).
COBOTS_PER_HOST_MIN = 16


def default_hosts(cobots: int, cpus: int | None = None) -> int:
    """One host process per core while each gets COBOTS_PER_HOST_MIN Cobots or more, at least one:
    while the simulator waits at the barrier every core can step Cobots, and more processes than
    cores only add wake-ups."""
    return max(1, min(cobots // COBOTS_PER_HOST_MIN, cpus or os.cpu_count() or 1))


def spread(sysids: list[int], hosts: int) -> list[list[int]]:
    """Consecutive system ids in `hosts` groups whose sizes differ by one at most."""
    if not 1 <= hosts <= len(sysids):
        raise ValueError(f"{hosts} hosts for {len(sysids)} Cobots: use 1..{len(sysids)}")
    size, extra = divmod(len(sysids), hosts)
    groups, at = [], 0
    for h in range(hosts):
        n = size + (h < extra)
        groups.append(sysids[at:at + n])
        at += n
    return groups


@dataclass
class Child:
    name: str
    argv: list[str]
    log_path: Path
    cobots: list[int] = field(default_factory=list)  # the Cobots a host process runs
    proc: asyncio.subprocess.Process | None = None
    exit_reported: bool = False


@dataclass
class NodeView:
    """What the status table shows of one node."""
    alive: bool = False
    time_usec: int = 0
    rtf: float = math.nan
    armed: bool = False
    custom_mode: int = 0
    altitude: float = math.nan
    battery: int = -1
    members: int = 0
    dropped: int = 0
    vanished_at: float | None = None  # wall time its presence token vanished, until reported
    links: dict[int, object] = field(default_factory=dict)  # peer -> latest SS_LINK_STATS
    dtn: object | None = None  # latest SS_DTN_STATUS
    _last: tuple[float, int] | None = field(default=None, repr=False)

    def radio(self) -> str:
        """The node's radio in a few characters: peers heard, share of their frames lost, bytes/s
        sent (a transmission reaches every peer, so it is the largest per-peer rate)."""
        heard = [m for m in self.links.values() if m.delivered]  # out-of-range nodes are not peers
        if not heard:
            return "-"
        delivered = sum(m.delivered for m in heard)
        lost = sum(m.lost for m in heard)
        queued = max(m.queued for m in self.links.values())
        tx = max(m.tx_rate for m in self.links.values())
        share = 100 * lost / (delivered + lost) if delivered + lost else 0.0
        return f"{len(self.links)} peers {share:3.0f}% lost {tx / 1000:5.1f} kB/s q{queued}"

    def bundles(self) -> str:
        """The node's DTN store in a few characters: bundles held and their size."""
        d = self.dtn
        if d is None:
            return "-"
        return f"{d.stored} {d.stored_bytes / 1e6:.1f}MB"

    def update(self, msg, wall: float) -> None:
        if self._last is not None and wall > self._last[0]:
            self.rtf = (msg.time_usec - self._last[1]) * 1e-6 / (wall - self._last[0])
        self._last = (wall, msg.time_usec)
        self.time_usec = msg.time_usec
        self.armed = bool(msg.armed)
        self.custom_mode = msg.custom_mode
        self.altitude = msg.altitude
        self.battery = msg.battery_remaining
        self.members = msg.members
        self.dropped = msg.dropped


def _read(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except OSError:
        return ""


def default_run_dir(swarm: str) -> Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{stamp}-{swarm}"


class Launcher:
    def __init__(self, *, cobots: int, speed: float, duration: float | None, run_dir: Path, keys: Keys,
                 router: str, batteries: list[str], table: bool, hosts: int | None = None, spawns: list[str] = (),
                 process_per_cobot: bool = False, first_sysid: int = 1, join: bool = False,
                 space: list[str] = (), earth: list[str] | None = None, bays: int = 4,
                 homebase_params: list[str] = ()):
        self.cobots = cobots
        self.join = join  # hosts only, for the swarm whose router is `router` (on another machine)
        self.speed = speed
        self.duration = duration
        self.run_dir = run_dir
        self.keys = keys
        self.router = router
        self.table = table
        self.children: list[Child] = []
        self.views: dict[str, NodeView] = {}  # by node: sim, homebase, cobot-K
        self._process_of: dict[str, Child] = {}  # node -> the process that runs it
        self.parser = DatagramParser()
        self.faults: list[str] = []  # the active link faults, described
        common = ["--swarm", keys.swarm, "--router", router, "--run-dir", str(run_dir)]
        py = [sys.executable, "-m"]
        if not join:
            # simulation time starts once the Cobots launched here are up (not those joining later)
            sim_args = py + ["sim_bridge", "--speed", repr(speed), "--await-cobots", str(cobots)] + common
            for b in batteries:
                sim_args += ["--battery", b]
            for at in spawns:
                sim_args += ["--spawn", at]
            self._add(SIM_NODE, sim_args + ["--param", f"SIM_HB_BAYS={bays}"])  # the bays built and the bays known
            hb_params = [arg for setting in (f"SS_HB_BAYS={bays}", *homebase_params) for arg in ("--param", setting)]
            self._add(HOMEBASE_NODE, py + ["fsw.homebase", "--cobots", str(cobots)] + hb_params + list(space) + common)
            if earth is not None:  # the link's other end, on the same plan
                self._add(EARTH_NODE, py + ["fsw.earth"] + earth + list(space) + common)
        sysids = list(range(first_sysid, first_sysid + cobots))
        groups = spread(sysids, cobots if process_per_cobot else hosts or default_hosts(cobots))
        for group in groups:
            ids = f"{group[0]}-{group[-1]}" if len(group) > 1 else str(group[0])
            self._add(host_name(group), py + ["fsw.cobot", "--sysid", ids] + common, group)
        self.hosts = len(groups)

    def _add(self, name: str, argv: list[str], cobots: list[int] = ()) -> None:
        child = Child(name, argv, self.run_dir / "logs" / f"{name}.out", list(cobots))
        self.children.append(child)
        for node in [cobot_node(k) for k in cobots] or [name]:
            self.views[node] = NodeView()
            self._process_of[node] = child

    # --- Zenoh handlers ------------------------------------------------------------------------
    def _on_status(self, key: str, payload: bytes) -> None:
        name = self.keys.node_of(key)
        view = self.views.get(name)
        if view is None:
            return
        links = {}
        for msg in self.parser.parse(payload):
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_NODE_STATUS:
                view.update(msg, time.monotonic())
            elif msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_LINK_STATS:
                links[msg.peer] = msg
            elif msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_DTN_STATUS:
                view.dtn = msg
        view.links = links

    def _on_faults(self, key: str, payload: bytes) -> None:
        try:
            self.faults = [describe(f) for _, f in decode_table(self.parser.parse(payload))]
        except FaultError as exc:
            self.faults = [f"(unreadable fault table: {exc})"]

    def _on_presence(self, key: str, alive: bool) -> None:
        node = self.keys.node_of(key)
        view = self.views.get(node)
        if view is None and alive and sysid_of_cobot_node(node) is not None:
            view = self.views[node] = NodeView()  # a Cobot another machine's launcher joined to the swarm
        if view is not None:
            view.alive = alive
            view.vanished_at = None if alive else time.monotonic()

    def _on_tick(self, usec: int) -> None:
        assert self.duration is not None, "the clock is followed only for a duration"
        if usec >= self.duration * 1e6 and not self._stop.is_set():
            log.info("simulation time %.1f s reached the duration", usec * 1e-6)
            self._stop.set()

    # --- lifecycle -------------------------------------------------------------------------------
    async def run(self) -> int:
        (self.run_dir / "logs").mkdir(parents=True, exist_ok=True)
        loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, self._stop.set)
        router = None
        if not self.join:
            router = Child("router", [sys.executable, "-m", "fsw.core.router", "--listen", self.router],
                           self.run_dir / "logs" / "router.out")
            await self._start(router)
        transport = await self._connect(loop, router)
        if transport is None:
            if router is not None:
                await self._stop_all([router])
            return 1
        try:
            transport.subscribe(self.keys.status("*"), self._on_status)
            if self.duration is not None:  # sim/clock comes hundreds of times a wall second
                SimClock(transport, self.keys, self._on_tick)
            transport.subscribe(self.keys.ctl_faults, self._on_faults)
            transport.watch_presence(self.keys.alive("*"), self._on_presence)
            verb = "joined at" if self.join else "router"
            print(f"Swarm '{self.keys.swarm}': {verb} {self.router}, {self.cobots} cobots on {self.hosts} hosts, "
                  f"run folder {self.run_dir}", flush=True)
            for child in self.children:
                await self._start(child)
            await self._supervise([router] if router is not None else [])
        finally:
            await self._stop_all(self.children)  # the children first: they close their sessions on the router
            transport.close()
            if router is not None:
                await self._stop_all([router])
        print("All processes stopped.", flush=True)
        return 0

    async def _connect(self, loop: asyncio.AbstractEventLoop, router: Child | None) -> Transport | None:
        """The launcher's own client session, once the router (its child, or the joined swarm's)
        answers. Its own router must say it listens first: a client would otherwise reach whatever
        router holds the endpoint, another swarm's say."""
        deadline = time.monotonic() + ROUTER_WAIT_S
        while router is not None and ROUTER_READY not in _read(router.log_path):
            if router.proc.returncode is not None or time.monotonic() >= deadline:
                print(f"shapeshifter: the Zenoh router did not start on {self.router}: "
                      f"{_read(router.log_path).strip() or 'no word from it'}", file=sys.stderr, flush=True)
                return None
            await asyncio.sleep(0.05)
        try:
            return Transport(self.router).open(loop)
        except TransportError as exc:
            print(f"shapeshifter: {exc}", file=sys.stderr, flush=True)
            return None

    async def _start(self, child: Child) -> None:
        out = open(child.log_path, "wb")
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        child.proc = await asyncio.create_subprocess_exec(*child.argv, stdout=out, stderr=out, stdin=asyncio.subprocess.DEVNULL, env=env)
        out.close()

    async def _supervise(self, also: list[Child]) -> None:
        """Report exits (of the children and of `also`, the router) and vanished Cobots; draw the table."""
        next_draw = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            for child in [*self.children, *also]:
                code = child.proc.returncode if child.proc else None
                if code is not None and not child.exit_reported:
                    self._report_exit(child, code)
            for node, view in self.views.items():
                process = self._process_of.get(node)
                if view.vanished_at is not None and now - view.vanished_at >= VANISHED_GRACE_S and process is not None \
                        and process.name != node and not process.exit_reported:
                    view.vanished_at = None
                    print(f"!! {node} stopped while {process.name} runs on; log: {self._node_log(node)}", flush=True)
            if now >= next_draw:
                next_draw = now + (1.0 if self.table else 5.0)
                self._draw()
            try:
                await asyncio.wait_for(self._stop.wait(), 0.2)
            except asyncio.TimeoutError:
                pass

    def _report_exit(self, child: Child, code: int) -> None:
        child.exit_reported = True
        if not child.cobots:
            if child.name in self.views:  # the router has no row
                self.views[child.name].alive = False
            print(f"!! {child.name} exited with status {code}; log: {child.log_path}", flush=True)
            return
        print(f"!! {child.name} exited with status {code} (cobots {', '.join(map(str, child.cobots))}); "
              f"log: {child.log_path}", flush=True)
        for sysid in child.cobots:
            view = self.views[cobot_node(sysid)]
            view.alive, view.vanished_at = False, None
            print(f"!! {cobot_node(sysid)} exited with status {code}; log: {self._node_log(cobot_node(sysid))}", flush=True)

    def _node_log(self, node: str) -> Path:
        return self.run_dir / "logs" / f"{node}.log"

    async def _stop_all(self, children: list[Child]) -> None:
        running = [c for c in children if c.proc is not None and c.proc.returncode is None]
        for child in running:
            try:
                child.proc.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass
        waits = [asyncio.wait_for(c.proc.wait(), STOP_GRACE_S) for c in running]
        results = await asyncio.gather(*waits, return_exceptions=True)
        for child, result in zip(running, results):
            if isinstance(result, asyncio.TimeoutError):
                print(f"!! {child.name} did not stop within {STOP_GRACE_S:.0f} s: killed", flush=True)
                child.proc.kill()
                await child.proc.wait()

    # --- status table ----------------------------------------------------------------------------
    def rows(self) -> list[str]:
        lines = [f"{'process':<11} {'alive':<5} {'sim time':>9} {'RTF':>5}  {'armed':<5} {'mode':<8} {'alt m':>6} {'batt':>5} {'drop':>5} {'bundles':>10}  radio"]
        for name, v in self.views.items():
            sysid = sysid_of_cobot_node(name)
            child = self._process_of.get(name)  # None: a Cobot joined from another machine
            running = child is None or child.proc is None or child.proc.returncode is None
            alive = "yes" if v.alive and running else "NO"
            rtf = f"{v.rtf:5.2f}" if math.isfinite(v.rtf) else "    -"
            sim = f"{v.time_usec * 1e-6:8.1f}s"
            if sysid is not None:
                mode = MODE_NAMES.get(px4_mode_parts(v.custom_mode), "?")
                alt = f"{v.altitude:6.2f}" if math.isfinite(v.altitude) else "     -"
                bat = f"{v.battery:4d}%" if v.battery >= 0 else "    -"
                extra = f"{'yes' if v.armed else 'no':<5} {mode:<8} {alt} {bat}"
            elif name == SIM_NODE:
                extra = f"{'':<5} {'lockstep':<8} {v.members:>6} {'':>5}"
            else:
                extra = f"{'':<5} {'':<8} {'':>6} {'':>5}"
            radio, bundles = (v.radio(), v.bundles()) if name != SIM_NODE else ("", "")
            lines.append(f"{name:<11} {alive:<5} {sim} {rtf}  {extra} {v.dropped:>5} {bundles:>10}  {radio}".rstrip())
        lines.append("link faults: " + ("; ".join(self.faults) if self.faults else "none"))
        return lines

    def _draw(self) -> None:
        text = "\n".join(self.rows())
        if self.table:
            sys.stdout.write("\x1b[H\x1b[2J" + f"Shapeshifter swarm '{self.keys.swarm}' ({self.run_dir})\n" + text + "\n")
        else:
            sys.stdout.write(text + "\n")
        sys.stdout.flush()
