"""A host outlives its simulator: when the simulator's process dies, its host's Cobot leaves no
lockstep behind, the host asks Zenoh for the next simulator's link and its Cobot joins that
simulator's barrier (as a joined machine's hosts do when the first machine's swarm restarts)."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from fsw.core.transport import Transport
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
