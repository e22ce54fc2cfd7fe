"""The HIL contract between the simulator and flight software, and its lockstep barrier."""

from fsw.core.native import ensure_fresh

ensure_fresh()  # before any compiled module can be imported
