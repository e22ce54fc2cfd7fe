"""The lockstep link between real processes. A host outlives its simulator: when the simulator's
process dies, the host asks Zenoh for the next simulator's link and its Cobot joins that
simulator's barrier (as a joined machine's hosts do when the first machine's swarm restarts).
Garbage on the simulator's port closes that connection, is counted in the simulator's status,
and the lockstep goes on."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from fsw.core.keys import SIM_NODE, Keys
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.transport import Inbox, Transport
from hil.link import HEADER, MAX_FRAME
from tests.integration.ground import wait_text

pytestmark = pytest.mark.integration
SWARM = "link-test"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(module: str, args: list[str], endpoint: str, run_dir: Path) -> subprocess.Popen:
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / f"{module}.out", "wb") as out:
        return subprocess.Popen([sys.executable, "-m", module, *args, "--swarm", SWARM, "--router", endpoint,
                                 "--run-dir", str(run_dir)], stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)


def _stop(proc: subprocess.Popen) -> int | None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            return proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return None
    return proc.returncode


def test_a_host_links_to_the_next_simulator_when_its_simulator_dies(tmp_path):
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = Transport(endpoint, router=True).open()
    host = _start("fsw.cobot", ["--sysid", "3"], endpoint, tmp_path / "host")
    first = second = None
    try:
        first = _start("sim_bridge", ["--speed", "0", "--await-cobots", "1"], endpoint, tmp_path / "first")
        wait_text(tmp_path / "first" / "logs" / "sim.log", "cobot 3 joined the lockstep barrier", 60)
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=10)
        wait_text(tmp_path / "host" / "logs" / "host-3.log", "host-3 lost its lockstep link; connecting again", 20)
        second = _start("sim_bridge", ["--speed", "0", "--await-cobots", "1"], endpoint, tmp_path / "second")
        wait_text(tmp_path / "second" / "logs" / "sim.log", "cobot 3 joined the lockstep barrier", 60)
        assert host.poll() is None, "the host stopped with its simulator"
    finally:
        for proc in (second, first):
            if proc is not None:
                _stop(proc)
        assert _stop(host) == 0
        router.close()


class SimStatus:
    """The simulator's SS_NODE_STATUS as it puts them (once per wall second), on a ground session."""

    def __init__(self, transport: Transport, keys: Keys):
        self._arrived = threading.Event()
        self._inbox = transport.inbox(keys.status(SIM_NODE), into=Inbox(wake=self._arrived.set))

    def next(self, timeout_s: float):
        """The newest status that arrived since the last call, waiting for one if none did."""
        deadline = time.monotonic() + timeout_s
        while True:
            statuses = [msg for payload in self._inbox.drain() for msg in DatagramParser().parse(payload)
                        if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_NODE_STATUS]
            if statuses:
                return statuses[-1]
            assert self._arrived.wait(deadline - time.monotonic()), f"no status from the simulator within {timeout_s} s"
            self._arrived.clear()


def test_garbage_on_the_lockstep_port_is_counted_and_the_lockstep_goes_on(tmp_path):
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    keys = Keys(SWARM)
    router = Transport(endpoint, router=True).open()
    ground = Transport(endpoint).open()
    sim_status = SimStatus(ground, keys)
    host = _start("fsw.cobot", ["--sysid", "5"], endpoint, tmp_path / "host")
    sim = _start("sim_bridge", ["--speed", "0", "--await-cobots", "1"], endpoint, tmp_path / "sim")
    try:
        sim_log = tmp_path / "sim" / "logs" / "sim.log"
        wait_text(sim_log, "cobot 5 joined the lockstep barrier", 60)
        assert sim_status.next(10).dropped == 0
        port = ground.ask(keys.sim_lockstep, 5.0)
        assert port is not None
        with socket.create_connection(("127.0.0.1", int(port))) as stranger:
            stranger.sendall(HEADER.pack(MAX_FRAME + 1))
            stranger.settimeout(10)
            assert stranger.recv(10) == b""  # closed by the simulator
        wait_text(sim_log, "closed: frame of", 10)
        deadline = time.monotonic() + 10
        while (status := sim_status.next(10)).dropped != 1:
            assert status.dropped == 0 and time.monotonic() < deadline, status
        first = status.time_usec
        while (status := sim_status.next(10)).time_usec <= first:  # the lockstep goes on
            assert time.monotonic() < deadline, "simulation time stopped"
        assert status.members == 1 and host.poll() is None
    finally:
        _stop(sim)
        assert _stop(host) == 0
        ground.close()
        router.close()
