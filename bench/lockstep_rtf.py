"""Real-time factor of 250 Hz lockstep against swarm size (run with `make bench`).

For each swarm size, launch a real swarm at `--speed` (default 0: as fast as possible), wait
until every Cobot is in the lockstep barrier, then measure simulation seconds per wall second from the
`sim/clock` key over a fixed wall window. Also reports the wall time from launch until every
Cobot is in the barrier (the sim reports its members once per wall second), the CPU seconds the
whole swarm used per simulated second, and its resident memory per Cobot (every process of the
swarm, summed, over N). This is a benchmark, not a test: it prints numbers and asserts nothing.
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

from fsw.core.clock import SimClock
from fsw.core.keys import Keys
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.transport import Transport


def _cpu_seconds(pids: list[int]) -> float:
    total = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError):
            pass
    return total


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


async def measure(cobots: int, window_s: float, join_timeout_s: float, hosting: list[str], speed: float) -> dict:
    run_dir = tempfile.mkdtemp(prefix=f"bench-{cobots}-")
    launched = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "fsw.cli", "launch", "--cobots", str(cobots), "--speed", repr(speed),
                             "--run-dir", run_dir, "--no-table", *hosting], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    loop = asyncio.get_running_loop()
    parser = DatagramParser()
    state = {"members": 0}

    def on_status(key, payload):
        for msg in parser.parse(payload):
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_NODE_STATUS:
                state["members"] = msg.members

    await asyncio.sleep(1.0)  # the launcher opens the router
    transport = Transport().open(loop)
    try:
        clock = SimClock(transport, Keys())
        transport.subscribe("ss/titan/status/sim", on_status)
        deadline = time.monotonic() + join_timeout_s
        while state["members"] < cobots and time.monotonic() < deadline:
            await asyncio.sleep(0.2)
        joined, to_barrier = state["members"], time.monotonic() - launched
        await asyncio.sleep(2.0)  # let start-up transients pass
        pids = _children(proc.pid) + [proc.pid]
        sim0, wall0, cpu0 = (clock.usec or 0), time.monotonic(), _cpu_seconds(pids)
        await asyncio.sleep(window_s)
        sim1, wall1, cpu1 = (clock.usec or 0), time.monotonic(), _cpu_seconds(pids)
        rss = _rss_mb(pids)
    finally:
        transport.close()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    sim_s = (sim1 - sim0) * 1e-6
    return {"cobots": cobots, "joined": joined, "to_barrier_s": to_barrier, "rss_mb_per_cobot": rss / cobots,
            "rtf": sim_s / (wall1 - wall0),
            "cpu_per_sim_s": (cpu1 - cpu0) / sim_s if sim_s > 0 else float("nan"),
            "us_per_cobot_step": (cpu1 - cpu0) / max(sim_s * 250 * cobots, 1e-9) * 1e6}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,6,16,48", help="swarm sizes (default %(default)s)")
    parser.add_argument("--window", type=float, default=10.0, help="wall seconds measured per size")
    parser.add_argument("--speed", type=float, default=0.0, help="the swarm's --speed (default 0, as fast as possible)")
    hosting = parser.add_mutually_exclusive_group()
    hosting.add_argument("--hosts", type=int, default=None, help="host processes (default: the launcher's)")
    hosting.add_argument("--process-per-cobot", action="store_true", help="one process per Cobot")
    args = parser.parse_args()
    flags = ["--process-per-cobot"] if args.process_per_cobot else []
    flags += ["--hosts", str(args.hosts)] if args.hosts else []
    print(f"{'cobots':>6} {'joined':>6} {'to barrier s':>12} {'RTF':>6} {'CPU s / sim s':>14} {'CPU us / cobot-step':>20} "
          f"{'RSS MB / cobot':>15}")
    for n in (int(s) for s in args.sizes.split(",")):
        hosting = flags if not args.hosts else ["--hosts", str(min(args.hosts, n))]
        r = asyncio.run(measure(n, args.window, 30 + 2.0 * n, hosting, args.speed))
        print(f"{r['cobots']:>6} {r['joined']:>6} {r['to_barrier_s']:>12.1f} {r['rtf']:>6.2f} {r['cpu_per_sim_s']:>14.2f} "
              f"{r['us_per_cobot_step']:>20.0f} {r['rss_mb_per_cobot']:>15.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
