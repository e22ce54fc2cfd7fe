"""A real swarm for integration tests: `shapeshifter launch` as a user runs it.

Each test module gets a swarm of its own (so no module depends on what another did to its
Cobots), started with the module's `SWARM_ARGS` (default: the launcher's hosts), faster than
real time. Cobot 3 has a nearly empty battery (refused arming, bad input). The teardown checks
what a user relies on: SIGTERM stops every process within the grace period with exit status 0
and leaves no orphan.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from tests.integration.ground import wait_text

LOW_BATTERY_SYSID = 3
COBOTS = 5
SPEED = "3"


def _children_of(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


@pytest.fixture(scope="module")
def swarm(tmp_path_factory, request):
    run_dir = tmp_path_factory.mktemp("swarm")
    out = run_dir / "launcher.out"
    with open(out, "wb") as f:
        proc = subprocess.Popen(
            [sys.executable, "-m", "fsw.cli", "launch", "--cobots", str(COBOTS), "--speed", SPEED, "--run-dir", str(run_dir),
             "--battery", f"{LOW_BATTERY_SYSID}=0.1", "--no-table", *getattr(request.module, "SWARM_ARGS", [])],
            stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    extra: list[subprocess.Popen] = []  # processes a test restarted by hand, outside the launcher
    children: list[int] = []
    try:
        # the status table shows every cobot in the barrier once the sim reports all members
        wait_text(out, f"lockstep      {COBOTS}", 60)
        children = _children_of(proc.pid)
        yield {"proc": proc, "run_dir": run_dir, "children": children, "extra": extra}
    finally:
        for p in extra:
            p.send_signal(signal.SIGTERM)
            assert p.wait(timeout=10) == 0, f"restarted process {p.args} did not stop cleanly"
        proc.send_signal(signal.SIGTERM)
        try:
            code = proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise AssertionError("launcher did not stop within 10 s of SIGTERM") from None
        alive = [pid for pid in children if _alive(pid)]
        assert code == 0, out.read_text(errors="replace")[-3000:]
        assert not alive, f"orphan processes after shutdown: {alive}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is gone for our purposes
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False
