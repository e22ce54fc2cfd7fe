"""Supervision of a running swarm of one process per Cobot: a silent Cobot leaves the lockstep
barrier with its motors cut and rejoins when it answers again; a Cobot that dies is reported and
the rest keep running."""

from __future__ import annotations

import os
import signal
import time

import pytest

from tests.integration.ground import node_status, pid_of_cobot, wait_text

pytestmark = pytest.mark.integration
SWARM_ARGS = ["--process-per-cobot"]


async def test_silent_cobot_leaves_and_rejoins_the_barrier(swarm):
    sim_log = swarm["run_dir"] / "logs" / "sim.log"
    pid = pid_of_cobot(swarm["children"], 2)
    os.kill(pid, signal.SIGSTOP)
    try:
        wait_text(sim_log, "cobot 2 silent", 10)
        # the others go on: simulation time advances without cobot 2
        first = (await node_status("cobot-1")).time_usec
        assert (await node_status("cobot-1")).time_usec > first
        # counted while it is stopped: once it runs again it may rejoin before any read of the log
        assert sim_log.read_text().count("cobot 2 joined the lockstep barrier") == 1
    finally:
        os.kill(pid, signal.SIGCONT)
    deadline = time.monotonic() + 10
    while sim_log.read_text().count("cobot 2 joined the lockstep barrier") < 2:
        assert time.monotonic() < deadline, "cobot 2 did not rejoin"
        time.sleep(0.1)


async def test_dead_cobot_is_reported_and_the_rest_keep_running(swarm):
    members = (await node_status("sim")).members
    pid = pid_of_cobot(swarm["children"], 3)
    os.kill(pid, signal.SIGKILL)
    out = swarm["run_dir"] / "launcher.out"
    wait_text(out, "cobot-3 exited with status -9; log:", 10)
    wait_text(swarm["run_dir"] / "logs" / "sim.log", "cobot 3 vanished", 10)
    assert swarm["proc"].poll() is None
    before = (await node_status("sim")).time_usec
    status = await node_status("sim")
    assert status.time_usec > before and status.members == members - 1
