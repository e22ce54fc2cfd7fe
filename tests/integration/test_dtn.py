"""DTN in a real swarm: every Cobot and the homebase run a bundle agent on the radio, and
`shapeshifter dtn status` lists each, as a user runs it, while the swarm flies."""

from __future__ import annotations

import subprocess
import sys

from tests.integration.conftest import COBOTS

def test_dtn_status_lists_every_node_s_bundle_agent(swarm):
    out = subprocess.run([sys.executable, "-m", "fsw.cli", "dtn", "status", "--wait", "6"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    rows = {line.split()[0]: line.split() for line in out.stdout.splitlines()[1:]}
    assert set(rows) == {f"cobot-{k}" for k in range(1, COBOTS + 1)} | {"homebase"}
    for name, row in rows.items():
        assert row[1:4] == ["0", "0.00", "0.0%"], row  # nothing stored yet
        assert int(row[-1]) >= 1, f"{name} hears no other node"  # its radio contacts
    assert (swarm["run_dir"] / "dtn" / "homebase.sqlite").exists() and (swarm["run_dir"] / "dtn" / "cobot-1.sqlite").exists()
