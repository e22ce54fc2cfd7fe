"""Issue 11's acceptance: `shapeshifter scenario sample-return` as a user runs it, to its end.

The scenario launches its own swarm (one Cobot, the Home-base, Earth) and drives it as a ground
station; here it must end with the sample's results at Earth and the Cobot full and warm in its
bay, and the charge's books must balance: what the bay's charger took, less the declared losses
(the charger's, the pack's I^2 R, the Cobot's own loads it carried), is what the battery stored,
and that is the chemical energy of the state of charge it gained (cells x capacity x the
integral of the cell's open-circuit voltage), each within 2 %.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from fsw.core.mavlink import mav
from sim_bridge.battery import cell_ocv
from sim_bridge.params import ALL as SIM_PARAMS

TIMEOUT_S = 900.0


def chemical_energy_j(soc_start: float, soc_end: float) -> float:
    """cells x capacity (C) x the integral of the cell's OCV over the state of charge gained."""
    defaults = {p.name: p.default for p in SIM_PARAMS}
    cells, capacity_c = defaults["SIM_BAT_CELLS"], defaults["SIM_BAT_CAP"] * 3.6
    steps = 2000
    width = (soc_end - soc_start) / steps
    integral = sum(cell_ocv(soc_start + (i + 0.5) * width) for i in range(steps)) * width
    return cells * capacity_c * integral


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("sample-return")
    proc = subprocess.run([sys.executable, "-m", "fsw.cli", "scenario", "sample-return", "--run-dir", str(run_dir),
                           "--timeout", str(TIMEOUT_S)], capture_output=True, text=True, timeout=TIMEOUT_S + 60)
    return proc, run_dir


def test_the_scenario_ends_with_the_results_at_earth_and_the_cobot_full_and_warm(scenario):
    proc, run_dir = scenario
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "Sample return complete" in proc.stdout
    for step in ("sampling", "going to a bay", "charging", "Home-base supply", "lab runs queued",
                 "the lab's results are at Earth"):
        assert step in proc.stdout, step
    outcome = json.loads((run_dir / "sample-return.json").read_text())
    assert outcome["bay_state"] == mav.SS_BAY_STATE_FULL and outcome["battery_pct"] >= 99
    assert not outcome["cold"] and outcome["electronics_c"] >= 0.0
    sample = outcome["sample_id"]
    assert sample == 100_001  # Cobot 1's first
    assert outcome["ground"] not in (mav.SS_GROUND_NONE, mav.SS_GROUND_PAD)  # taken off the pad, the ground read
    results = [json.loads(Path(p).read_bytes()) for p in outcome["results_at_earth"]]
    result = next(r for r in results if r["sample"]["id"] == sample)
    assert set(result["instruments"]) == {"pixl", "gc"}
    assert abs(sum(result["instruments"]["pixl"]["values"].values()) - 100.0) < 0.1
    assert result["sample"]["ground"] == outcome["ground"] and result["sample"]["bay"] == outcome["bay"]
    assert json.loads((run_dir / "lab" / f"{sample}.json").read_bytes()) == result  # the lab's copy, the same


def test_the_charge_books_balance(scenario):
    proc, run_dir = scenario
    records = [json.loads(p.read_text()) for p in (run_dir / "bays").glob("*.json")]
    charge = next(r for r in records if r["full"])
    assert charge["soc_end"] > charge["soc_start"] and charge["taken_j"] > 0.0
    losses = charge["charger_loss_j"] + charge["pack_heat_j"] + charge["loads_j"]
    assert charge["taken_j"] - losses == pytest.approx(charge["stored_j"], rel=0.02)
    assert charge["stored_j"] == pytest.approx(chemical_energy_j(charge["soc_start"], charge["soc_end"]), rel=0.02)
