"""`shapeshifter launch --duration S` runs the swarm for S simulated seconds, then stops every
process and exits 0 (the launcher follows the simulation clock only then)."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration


def test_a_launch_with_a_duration_stops_everything_when_the_simulated_time_is_up(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "fsw.cli", "launch", "--cobots", "2", "--speed", "0", "--duration", "4",
                           "--run-dir", str(tmp_path), "--no-table"],
                          capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "simulation time 4.0 s reached the duration" in out
    assert "All processes stopped." in out
