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
    (["-m", "fsw.cli", "launch", "--spawn", "9=1,2"], "--spawn 9=1,2: system id"),
    (["-m", "fsw.cli", "launch", "--spawn", "1=east"], "EAST,NORTH"),
    (["-m", "fsw.cli", "launch", "--spawn", "1=1,nan"], "finite"),
    (["-m", "fsw.cli", "launch", "--earth", "--join", "tcp/127.0.0.1:7447"], "--earth belongs"),
    (["-m", "fsw.cli", "launch", "--earth-mtcp", "4224"], "HOST:PORT"),
    (["-m", "fsw.cli", "launch", "--pass-rate", "0"], "--pass-rate"),
    (["-m", "fsw.cli", "launch", "--pass-length", "90000"], "the passes"),
    (["-m", "fsw.cli", "launch", "--earth-distance-au", "-1"], "--earth-distance-au"),
    (["-m", "fsw.cli", "launch", "--pass-every", "inf"], "--pass-every"),
    (["-m", "fsw.cli", "earth", "--mtcp-peer", "gs1"], "NODE=HOST:PORT"),
    (["-m", "fsw.cli", "earth", "--mtcp", "host:99999"], "HOST:PORT"),
    (["-m", "fsw.cli", "earth", "--quota", "0"], "--quota"),
    (["-m", "fsw.cli", "earth", "--mtcp-peer", "a=h:1", "--mtcp-peer", "a=h:2"], "each node once"),
    (["-m", "fsw.cli", "dtn", "ls", "mars"], "a node is"),
    (["-m", "fsw.cli", "dtn", "send", "--from", "cobot-0", "dtn://earth/x", "-"], "a node is"),
    (["-m", "fsw.cli", "dtn", "send", "dtn://earth/x", "/no/such/file"], "No such file"),
    (["-m", "fsw.cli", "dtn", "send", "--lifetime", "0", "dtn://earth/x", "-"], "--lifetime"),
    (["-m", "fsw.cli", "launch", "--bays", "9"], "9 bays: use 1..8"),
    (["-m", "fsw.cli", "launch", "--hb-param", "SS_HB_NOPE=1"], "--hb-param SS_HB_NOPE=1: unknown parameter"),
    (["-m", "fsw.cli", "launch", "--hb-param", "SS_LAB_GC_T=0"], "--hb-param SS_LAB_GC_T=0"),
    (["-m", "fsw.cli", "launch", "--hb-param", "SS_HB_BAYS=2"], "give --bays"),
    (["-m", "fsw.cli", "scenario", "landing"], "invalid choice"),
    (["-m", "fsw.cli", "scenario", "sample-return", "--gc-s", "0"], "--gc-s"),
    (["-m", "fsw.homebase", "--param", "SS_HB_BAYS=0"], "SS_HB_BAYS"),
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
    (["-m", "sim_bridge", "--spawn", "1=1;2"], "EAST,NORTH"),
    (["-m", "fsw.homebase", "--cobots", "500"], "--cobots"),
    (["-m", "fsw.homebase", "--pass-every", "10", "--pass-length", "20"], "the passes"),
]


@pytest.mark.parametrize("argv,needle", CASES, ids=[" ".join(a[1:]) for a, _ in CASES])
def test_bad_argument_exits_2(argv, needle):
    result = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert needle in result.stderr
