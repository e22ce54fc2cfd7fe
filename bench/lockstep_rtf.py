"""Real-time factor of 250 Hz lockstep against swarm size (run with `make bench`).

For each swarm size, launch a real swarm at `--speed` (default 0: as fast as possible), wait
until every Cobot is in the lockstep barrier, then measure simulation seconds per wall second from the
`sim/clock` key over a fixed wall window. Also reports the wall time from launch until every
Cobot is in the barrier (the sim reports its members once per wall second), the CPU seconds the
whole swarm used per simulated second, and its resident memory per Cobot (every process of the
swarm, summed, over N). With `--hover ALT` every Cobot first takes off to ALT metres over the GCS
link, as a ground station would (MIS_TAKEOFF_ALT, arm, NAV_TAKEOFF, each resent until
acknowledged), and the window starts once all hover within 0.3 m of it. This is a benchmark,
not a test: it prints numbers and asserts nothing.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import signal
import subprocess
import sys
import tempfile
import time

from pymavlink import mavutil

from fsw.core.clock import SimClock
from fsw.core.keys import Keys
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.transport import Transport
from fsw.core.ports import GCS_REMOTE_PORT

RESEND_S = 2.0  # a command lost on the radio (or its answer) is sent again after this


def _cpu_seconds(pids: list[int]) -> dict[int, float]:
    """CPU seconds (user + system) each process has used so far."""
    used = {}
    tick = os.sysconf("SC_CLK_TCK")
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            used[pid] = (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError):
            pass
    return used


def _role(pid: int) -> str:
    """What a process of the swarm is, from its command line: the module and its first option."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = f.read().decode(errors="replace").split("\0")
    except OSError:
        return str(pid)
    if "-m" not in argv:
        return argv[0]
    at = argv.index("-m")
    return " ".join([argv[at + 1].removeprefix("fsw."), *argv[at + 2:at + 4]])


def _rss_mb(pids: list[int]) -> float:
    """Resident memory of the processes, MB."""
    total = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/status") as f:
                total += next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
        except (OSError, StopIteration):
            pass
    return total / 1024


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def _acknowledged(conn, cobots: int, send, answered, timeout_s: float) -> None:
    """`send(k)` to every Cobot k, again every RESEND_S to those whose answer (a frame of theirs
    that `answered` accepts) has not come, until all answered."""
    pending = set(range(1, cobots + 1))
    deadline = time.monotonic() + timeout_s
    while pending and time.monotonic() < deadline:
        for k in sorted(pending):
            send(k)
        resend = time.monotonic() + RESEND_S
        while pending and time.monotonic() < resend:
            msg = conn.recv_match(blocking=True, timeout=0.2)
            if msg is not None and answered(msg):
                pending.discard(msg.get_srcSystem())
    if pending:
        raise RuntimeError(f"cobots {sorted(pending)} did not answer within {timeout_s} s")


def take_off(cobots: int, altitude: float, timeout_s: float) -> None:
    """Every Cobot to `altitude` metres: MIS_TAKEOFF_ALT, arm, NAV_TAKEOFF, over the GCS link."""
    conn = mavutil.mavlink_connection(f"udpin:0.0.0.0:{GCS_REMOTE_PORT}", source_system=255, source_component=190)
    m = conn.mav
    try:
        _acknowledged(conn, cobots, lambda k: m.param_set_send(k, 1, b"MIS_TAKEOFF_ALT", altitude, mav.MAV_PARAM_TYPE_REAL32),
                      lambda msg: msg.get_type() == "PARAM_VALUE" and msg.param_id == "MIS_TAKEOFF_ALT", timeout_s)
        for command, params in ((mav.MAV_CMD_COMPONENT_ARM_DISARM, [1.0] + [0.0] * 6),
                                (mav.MAV_CMD_NAV_TAKEOFF, [float("nan")] * 7)):
            _acknowledged(conn, cobots, lambda k, command=command, params=params: m.command_long_send(k, 1, command, 0, *params),
                          lambda msg, command=command: msg.get_type() == "COMMAND_ACK" and msg.command == command, timeout_s)
        print(f"{cobots} Cobots taking off", file=sys.stderr, flush=True)
    finally:
        conn.close()


async def measure(cobots: int, window_s: float, join_timeout_s: float, hosting: list[str], speed: float,
                  hover: float | None) -> dict:
    run_dir = tempfile.mkdtemp(prefix=f"bench-{cobots}-")
    launched = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "fsw.cli", "launch", "--cobots", str(cobots), "--speed", repr(speed),
                             "--run-dir", run_dir, "--no-table", *hosting], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    loop = asyncio.get_running_loop()
    parser = DatagramParser()
    state = {"members": 0}
    altitudes: dict[int, float] = {}

    def on_status(key, payload):
        for msg in parser.parse(payload):
            if msg.get_msgId() != mav.MAVLINK_MSG_ID_SS_NODE_STATUS:
                continue
            if msg.kind == mav.SS_NODE_KIND_SIM:
                state["members"] = msg.members
            elif msg.kind == mav.SS_NODE_KIND_COBOT:
                altitudes[msg.get_srcSystem()] = msg.altitude

    await asyncio.sleep(1.0)  # the launcher opens the router
    transport = Transport().open(loop)
    try:
        clock = SimClock(transport, Keys())
        transport.subscribe(Keys().status("*"), on_status)
        deadline = time.monotonic() + join_timeout_s
        while state["members"] < cobots and time.monotonic() < deadline:
            await asyncio.sleep(0.2)
        joined, to_barrier = state["members"], time.monotonic() - launched
        if hover is not None:
            await asyncio.to_thread(take_off, cobots, hover, join_timeout_s)
            deadline = time.monotonic() + join_timeout_s  # then measure with those that got there
            while time.monotonic() < deadline and not (
                    len(altitudes) == cobots and all(abs(a - hover) < 0.3 for a in altitudes.values())):
                await asyncio.sleep(0.5)
        await asyncio.sleep(2.0)  # let start-up transients pass
        pids = _children(proc.pid) + [proc.pid]
        roles = {pid: _role(pid) for pid in pids}
        sim0, wall0, used0 = (clock.usec or 0), time.monotonic(), _cpu_seconds(pids)
        await asyncio.sleep(window_s)
        sim1, wall1, used1 = (clock.usec or 0), time.monotonic(), _cpu_seconds(pids)
        rss = _rss_mb(pids)
        hovering = sum(1 for a in altitudes.values() if hover is not None and abs(a - hover) < 0.3)
    finally:
        transport.close()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    sim_s = (sim1 - sim0) * 1e-6
    cobot_steps = max(sim_s * 250 * cobots, 1e-9)
    by_process = {roles[pid]: used1[pid] - used0.get(pid, 0.0) for pid in used1}
    cpu = sum(by_process.values())
    return {"us_by_process": {role: s / cobot_steps * 1e6 for role, s in by_process.items()}, "cobots": cobots, "joined": joined, "hovering": hovering, "to_barrier_s": to_barrier, "rss_mb_per_cobot": rss / cobots,
            "rtf": sim_s / (wall1 - wall0),
            "cpu_per_sim_s": cpu / sim_s if sim_s > 0 else float("nan"),
            "us_per_cobot_step": cpu / cobot_steps * 1e6}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,6,16,48", help="swarm sizes (default %(default)s)")
    parser.add_argument("--window", type=float, default=10.0, help="wall seconds measured per size")
    parser.add_argument("--speed", type=float, default=0.0, help="the swarm's --speed (default 0, as fast as possible)")
    parser.add_argument("--hover", type=float, default=None, metavar="ALT",
                        help="measure with every Cobot hovering at ALT m (default: on the ground, disarmed)")
    hosting = parser.add_mutually_exclusive_group()
    hosting.add_argument("--hosts", type=int, default=None, help="host processes (default: the launcher's)")
    hosting.add_argument("--process-per-cobot", action="store_true", help="one process per Cobot")
    parser.add_argument("--by-process", action="store_true", help="also print each process's CPU us per Cobot-step")
    args = parser.parse_args()
    flags = ["--process-per-cobot"] if args.process_per_cobot else []
    flags += ["--hosts", str(args.hosts)] if args.hosts else []
    print(f"{'cobots':>6} {'joined':>6} {'hovering':>8} {'to barrier s':>12} {'RTF':>6} {'CPU s / sim s':>14} {'CPU us / cobot-step':>20} "
          f"{'RSS MB / cobot':>15}")
    for n in (int(s) for s in args.sizes.split(",")):
        hosting = flags if not args.hosts else ["--hosts", str(min(args.hosts, n))]
        r = asyncio.run(measure(n, args.window, 30 + 2.0 * n, hosting, args.speed, args.hover))
        print(f"{r['cobots']:>6} {r['joined']:>6} {r['hovering']:>8} {r['to_barrier_s']:>12.1f} {r['rtf']:>6.2f} {r['cpu_per_sim_s']:>14.2f} "
              f"{r['us_per_cobot_step']:>20.0f} {r['rss_mb_per_cobot']:>15.1f}", flush=True)
        if args.by_process:
            for role, us in sorted(r["us_by_process"].items(), key=lambda item: -item[1]):
                print(f"{'':>8}{role:<40} {us:8.0f} us per Cobot-step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
