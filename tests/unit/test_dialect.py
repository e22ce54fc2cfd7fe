"""The committed dialect module is exactly what pymavlink's generator makes of the XML."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

DIALECT = Path(__file__).resolve().parents[2] / "fsw" / "core" / "dialect"


def test_regenerating_the_dialect_reproduces_the_committed_module(tmp_path):
    out = tmp_path / "shapeshifter.py"
    subprocess.run([sys.executable, "-m", "pymavlink.tools.mavgen", "--lang=Python3", "--wire-protocol=2.0",
                    f"--output={out}", str(DIALECT / "shapeshifter.xml")], check=True, capture_output=True)
    assert out.read_text() == (DIALECT / "shapeshifter.py").read_text()


def test_dialect_ids_are_in_the_documented_free_range():
    from fsw.core.mavlink import mav

    assert mav.MAVLINK_MSG_ID_SS_NODE_STATUS == 53000
    own = [name for name in dir(mav) if name.startswith("MAVLINK_MSG_ID_SS_")]
    assert own and all(53000 <= getattr(mav, name) <= 53099 for name in own)
