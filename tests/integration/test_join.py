"""Two machines on one: network namespaces `a` and `b` joined by a veth pair (as root; traffic
only between the namespaces this test makes, on 192.0.2.0/24, a documentation range). A swarm
runs in `a` with its router on a's address; `shapeshifter launch --join` in `b` adds Cobots 3 and
4 on hosts of their own. They appear in the simulator, in the first launcher's status table and
on its ground-control ports: MAVSDK in `a` flies Cobot 3, hosted in `b`."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys

import pytest

from tests.integration.ground import wait_text

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                       reason="needs root and iproute2 for network namespaces (.ci/run installs iproute2)"),
]

TAG = f"ss{os.getpid() % 100000}"
NS_A, NS_B = f"{TAG}a", f"{TAG}b"
ADDR_A, ADDR_B = "192.0.2.1", "192.0.2.2"


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


@pytest.fixture
def namespaces():
    for ns in (NS_A, NS_B):
        _ip("netns", "add", ns)
    try:
        _ip("link", "add", f"{TAG}va", "type", "veth", "peer", "name", f"{TAG}vb")
        for ns, dev, addr in ((NS_A, f"{TAG}va", ADDR_A), (NS_B, f"{TAG}vb", ADDR_B)):
            _ip("link", "set", dev, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
        yield
    finally:
        for ns in (NS_A, NS_B):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)


def _in(ns: str, argv: list[str], out) -> subprocess.Popen:
    return subprocess.Popen(["ip", "netns", "exec", ns, sys.executable, *argv], stdout=out, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, cwd=os.getcwd())


def _stop(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError(f"{proc.args} did not stop within 15 s of SIGTERM") from None


def test_a_second_machine_joins_and_mavsdk_on_the_first_flies_its_cobot(namespaces, tmp_path):
    run_a, run_b = tmp_path / "a", tmp_path / "b"
    run_a.mkdir()
    run_b.mkdir()
    out_a, out_b = run_a / "launcher.out", run_b / "launcher.out"
    with open(out_a, "wb") as fa:
        first = _in(NS_A, ["-m", "fsw.cli", "launch", "--cobots", "2", "--speed", "3", "--no-table",
                           "--router", f"tcp/{ADDR_A}:7447", "--run-dir", str(run_a)], fa)
    second = None
    try:
        wait_text(run_a / "logs" / "sim.log", "cobot 2 joined the lockstep barrier", 60)
        with open(out_b, "wb") as fb:
            second = _in(NS_B, ["-m", "fsw.cli", "launch", "--join", f"tcp/{ADDR_A}:7447", "--cobots", "2",
                                "--first-sysid", "3", "--no-table", "--run-dir", str(run_b)], fb)
        wait_text(out_b, "joined at tcp/192.0.2.1:7447, 2 cobots on", 30)
        for sysid in (3, 4):
            wait_text(run_a / "logs" / "sim.log", f"cobot {sysid} joined the lockstep barrier", 60)
            wait_text(run_a / "logs" / "homebase.log", f"cobot {sysid} joined: API link open", 30)
        wait_text(out_a, "cobot-3     yes", 30)  # a row in the first machine's status table
        assert not (run_a / "logs" / "host-3.log").exists() and (run_b / "logs" / "host-3.log").exists()
        with open(run_a / "fly.out", "wb") as fo:
            flyer = _in(NS_A, ["-m", "tests.integration.fly_joined", "3"], fo)
            try:
                code = flyer.wait(timeout=300)
            except subprocess.TimeoutExpired:
                flyer.kill()
                code = None
        assert code == 0, (run_a / "fly.out").read_text(errors="replace")[-3000:]
        assert "cobot 3 landed and disarmed" in (run_a / "fly.out").read_text()
        assert "ARMED" in (run_b / "logs" / "cobot-3.log").read_text()
    finally:
        codes = [_stop(p) for p in (second, first) if p is not None]
    assert codes == [0] * len(codes), out_a.read_text(errors="replace")[-2000:]
