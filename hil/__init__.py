"""The HIL contract between the simulator and flight software, its lockstep barrier, and the lockstep link that carries it."""

from fsw.core.native import ensure_fresh

ensure_fresh()  # before any compiled module can be imported
