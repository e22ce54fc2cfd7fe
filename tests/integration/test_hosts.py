"""Cobots hosted several to a process (5 Cobots on 2 hosts: cobots 1-3 on host-1, 4-5 on host-4):
killing a host reports each of its Cobots and the others fly on; a Cobot whose flight software
raises stops alone, its host and neighbour going on."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from fsw.core.runtime import YIELD_TO_SIM_NICE
from tests.integration.ground import Gcs, node_status, pid_of_cobot, wait_text

pytestmark = pytest.mark.integration
SWARM_ARGS = ["--hosts", "2"]


def _wait_members(members: int, timeout: float) -> None:
    import asyncio
    deadline = time.monotonic() + timeout
    while asyncio.run(node_status("sim")).members != members:
        assert time.monotonic() < deadline, f"the barrier never held {members} cobots"


def _nice(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        return int(f.read().rsplit(")", 1)[1].split()[16])


def _cmdline(pid: int) -> str:
    with open(f"/proc/{pid}/cmdline", "rb") as f:
        return f.read().replace(b"\0", b" ").decode()


def test_hosts_and_homebase_run_below_the_simulators_priority(swarm):
    by_role = {}
    for pid in swarm["children"]:
        for role in ("sim_bridge", "fsw.homebase", "fsw.cobot"):
            if f"-m {role} " in _cmdline(pid):
                by_role.setdefault(role, []).append(_nice(pid))
    assert by_role["fsw.cobot"] and len(by_role["sim_bridge"]) == 1, by_role
    sim = by_role["sim_bridge"][0]
    assert set(by_role["fsw.cobot"]) == set(by_role["fsw.homebase"]) == {min(19, sim + YIELD_TO_SIM_NICE)}


def test_killing_a_host_reports_each_of_its_cobots_and_the_others_fly_on(swarm):
    out, sim_log = swarm["run_dir"] / "launcher.out", swarm["run_dir"] / "logs" / "sim.log"
    pid = pid_of_cobot(swarm["children"], 4)
    assert pid == pid_of_cobot(swarm["children"], 5) != pid_of_cobot(swarm["children"], 1)
    os.kill(pid, signal.SIGKILL)
    wait_text(out, "!! host-4 exited with status -9 (cobots 4, 5)", 10)
    wait_text(out, "!! cobot-4 exited with status -9; log:", 10)
    wait_text(out, "!! cobot-5 exited with status -9; log:", 10)
    wait_text(sim_log, "cobot 4 vanished", 10)
    wait_text(sim_log, "cobot 5 vanished", 10)
    _wait_members(3, 20)
    gcs = Gcs(1)
    try:
        gcs.take_off()  # cobot 1, on the other host, flies on
        gcs.land()
    finally:
        gcs.close()
    assert swarm["proc"].poll() is None


def test_a_cobot_whose_flight_software_raises_stops_alone(swarm):
    run_dir = swarm["run_dir"]
    with open(run_dir / "logs" / "raising-host.out", "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "tests.integration.raising_host", "--sysid", "6-7",
                                 "--raise-sysid", "7", "--at", "3", "--run-dir", str(run_dir)],
                                stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        sim_log = run_dir / "logs" / "sim.log"
        wait_text(sim_log, "cobot 7 joined the lockstep barrier", 30)
        wait_text(run_dir / "logs" / "cobot-7.log", "RuntimeError: injected flight-software fault", 60)
        wait_text(sim_log, "cobot 7 vanished", 10)
        assert "cobot 6 vanished" not in sim_log.read_text()
        import asyncio
        first = asyncio.run(node_status("cobot-6")).time_usec
        assert asyncio.run(node_status("cobot-6")).time_usec > first  # its neighbour steps on
        assert proc.poll() is None, "the host stopped with its failed Cobot"
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
