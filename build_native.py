"""Compile the hot modules of a Cobot-step with mypyc (`make` runs this before `run` and `test`).

A lockstep step runs each Cobot's estimator and controllers and the simulator's sensor, motor
and battery models 250 times a simulated second; as CPython bytecode they are most of a step's
cost. mypyc compiles these modules (plain typed Python, unchanged) to C extension modules placed
beside their sources, and `fsw/native.json` records the source each was compiled from, so that
`fsw.core.native` falls back to the sources when one has been edited since. Nothing is compiled
again while the manifest matches. Without a C compiler, or when mypy finds a type error in one
of them, the build says why and the swarm runs as plain Python (exit status 0 either way).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import warnings

os.environ["SHAPESHIFTER_NATIVE"] = "0"  # this script reads the sources it compiles: no warning that they changed
from fsw.core.native import MANIFEST, ROOT, compiled_beside, digest, stale

MODULES = [
    "fsw/core/rotation.py",
    "fsw/core/geo.py",
    "fsw/core/mavlink.py",
    "fsw/core/radio.py",
    "fsw/core/radio_port.py",
    "fsw/core/bus.py",
    "hil/contract.py",
    "fsw/cobot/topics.py",
    "fsw/cobot/commander.py",
    "fsw/cobot/estimator.py",
    "fsw/cobot/control/rate.py",
    "fsw/cobot/control/attitude.py",
    "fsw/cobot/control/allocation.py",
    "fsw/cobot/control/position.py",
    "fsw/cobot/control/trajectory.py",
    "fsw/cobot/land_detector.py",
    "fsw/cobot/failure_detector.py",
    "fsw/cobot/power.py",
    "fsw/cobot/flight.py",
    "fsw/cobot/telemetry.py",
    "sim_bridge/sensors.py",
    "sim_bridge/airframe.py",
    "sim_bridge/battery.py",
    "sim_bridge/vehicle.py",
    "sim_bridge/radio_model.py",
    "sim_bridge/radio_links.py",
    "fsw/cobot/failure_injection.py",
    "fsw/cobot/mission_runner.py",
    "fsw/core/params.py",
    "fsw/core/log_context.py",
    "fsw/cobot/node.py",
    "fsw/cobot/host.py",
    "fsw/cobot/failsafe.py",
    "fsw/cobot/navigator.py",
    "fsw/core/schedule.py",
    "fsw/cobot/modules.py",
    "fsw/cobot/flight_modes.py",
    "fsw/cobot/docking.py",
    "fsw/cobot/dock_control.py",
    "fsw/cobot/control/turtle.py",
    "fsw/cobot/control/pair.py",
    "fsw/cobot/control/roll.py",
    "fsw/cobot/pair_control.py",
    "fsw/cobot/approach.py",
    "fsw/cobot/bay_control.py",
    "fsw/cobot/sampler.py",
    "fsw/cobot/sampler_control.py",
    "fsw/cobot/thermal_control.py",
    "sim_bridge/thermal.py",
    "sim_bridge/homebase.py",
]
PACKAGES = ("fsw", "hil", "sim_bridge")  # where the compiled modules live (no other extensions there)
GROUP = "fsw.native"  # the shared library of the group: fsw/native__mypyc.*.so
MYPY_FLAGS = ["--ignore-missing-imports", "--follow-imports=silent"]
BUILD_DIR = ROOT / "build" / "native"


def module_name(source: str) -> str:
    return source.removesuffix(".py").replace("/", ".")


def wanted() -> dict[str, dict[str, str]]:
    return {module_name(s): {"source": s, "sha256": digest(ROOT / s)} for s in MODULES}


def remove_built() -> None:
    """The manifest first (the sources win from then on), then every extension in the packages:
    those of a module dropped from MODULES too, which Python would still import before its source."""
    MANIFEST.unlink(missing_ok=True)
    for package in PACKAGES:
        for built in (ROOT / package).rglob("*.so"):
            built.unlink()


def build() -> None:
    from mypyc.build import mypycify
    from setuptools import setup

    warnings.filterwarnings("ignore", module="setuptools")  # it reads our pyproject.toml, which it need not
    setup(name="shapeshifter-native", ext_modules=mypycify(MYPY_FLAGS + MODULES, group_name=GROUP, opt_level="3"),
          script_args=["--quiet", "build_ext", "--inplace", "--build-temp", str(BUILD_DIR / "temp"),
                       "--build-lib", str(BUILD_DIR / "lib")])


def main() -> int:
    modules = wanted()
    try:
        if json.loads(MANIFEST.read_text())["modules"] == modules and not stale(modules, ROOT):
            return 0  # compiled from these very sources
    except (OSError, ValueError, KeyError):
        pass
    remove_built()
    print(f"build_native: compiling {len(MODULES)} modules with mypyc (about a minute)...", flush=True)
    try:
        build()
    except (Exception, SystemExit) as exc:  # setuptools reports a failed compile as SystemExit
        remove_built()
        why = f"exit status {exc.code}, its errors above" if isinstance(exc, SystemExit) else str(exc)
        print(f"build_native: not compiled ({why}); the swarm runs as plain Python", file=sys.stderr)
        return 0
    finally:
        shutil.rmtree(BUILD_DIR, ignore_errors=True)
    missing = [s for s in MODULES if not compiled_beside(ROOT / s)]
    if missing:
        remove_built()
        print(f"build_native: no extension for {', '.join(missing)}; the swarm runs as plain Python", file=sys.stderr)
        return 0
    MANIFEST.write_text(json.dumps({"modules": modules}, indent=1) + "\n")
    print(f"build_native: compiled into {GROUP} ({MANIFEST.relative_to(ROOT)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
