"""Bad command-line arguments get a clear message and exit status 2, and start nothing."""

from __future__ import annotations

import subprocess
import sys

import pytest

CASES = [
    (["-m", "fsw.cli", "launch", "--cobots", "0"], "cobots"),
    (["-m", "fsw.cli", "launch", "--speed", "-1"], "--speed"),
    (["-m", "fsw.cli", "launch", "--duration", "soon"], "--duration"),
    (["-m", "fsw.cli", "launch", "--battery", "9=0.5"], "--battery"),
    (["-m", "fsw.cli", "launch", "--battery", "1=2"], "fraction"),
    (["-m", "fsw.cli", "launch", "--swarm", "a/b"], "swarm"),
    (["-m", "fsw.cli", "launch", "--cobots", "4", "--hosts", "5"], "--hosts 5"),
    (["-m", "fsw.cli", "launch", "--hosts", "2", "--process-per-cobot"], "not allowed with"),
    (["-m", "fsw.cli", "launch", "--cobots", "8", "--first-sysid", "195"], "at most 199"),
    (["-m", "fsw.cli", "launch", "--join", "localhost:7447"], "Zenoh endpoint"),
    (["-m", "fsw.cli", "launch", "--join", "tcp/127.0.0.1:7447", "--battery", "1=0.5"], "--join runs Cobot hosts only"),
    (["-m", "fsw.cli", "launch", "--first-sysid", "5", "--battery", "1=0.5"], "5..7"),
    (["-m", "fsw.cli", "fly"], "invalid choice"),
    (["-m", "fsw.cobot"], "--sysid"),
    (["-m", "fsw.cobot", "--sysid", "0"], "system id"),
    (["-m", "fsw.cobot", "--sysid", "5-3"], "runs backwards"),
    (["-m", "fsw.cobot", "--sysid", "1-4,3"], "given twice"),
    (["-m", "fsw.cobot", "--sysid", "1-x"], "not an integer"),
    (["-m", "sim_bridge", "--param", "SIM_RHO=-1"], "SIM_RHO"),
    (["-m", "sim_bridge", "--param", "NOPE=1"], "unknown parameter"),
    (["-m", "sim_bridge", "--await-cobots", "-1"], "--await-cobots"),
    (["-m", "sim_bridge", "--await-cobots", "many"], "--await-cobots"),
    (["-m", "fsw.homebase", "--cobots", "500"], "--cobots"),
]


@pytest.mark.parametrize("argv,needle", CASES, ids=[" ".join(a[1:]) for a, _ in CASES])
def test_bad_argument_exits_2(argv, needle):
    result = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert needle in result.stderr
