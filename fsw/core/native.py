"""The compiled hot modules, used only while they match their sources.

`build_native.py` (run by `make`) compiles the modules a Cobot-step spends its time in with mypyc
into extension modules beside their sources, and writes `fsw/native.json`: each module's name,
source file and the SHA-256 of the source it was compiled from. Python prefers an extension
module to the source beside it, so a source edited after the build would silently not run. On
its first import (every process imports `fsw`, `sim_bridge` or `hil` first, and each calls
`ensure_fresh`), this module compares the sources with the manifest; when any differs or an
extension is missing, every module of the manifest is loaded from its source instead (they were
compiled as one group and call each other directly, so none may stay compiled), and it says so
once on stderr. Extensions without a manifest (it was deleted) are never used either, and
`SHAPESHIFTER_NATIVE=0` in the environment runs everything as plain Python, silently: for a
debugger or a profiler that must see inside these modules.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the checkout: fsw/, sim_bridge/, hil/ below it
MANIFEST = ROOT / "fsw" / "native.json"
PACKAGES = ("fsw", "sim_bridge", "hil")
SWITCH = "SHAPESHIFTER_NATIVE"

_checked = False


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def compiled_beside(source: Path) -> bool:
    """Whether an extension module sits beside `source` (what the import system would load)."""
    return any(source.with_suffix(suffix).exists() for suffix in importlib.machinery.EXTENSION_SUFFIXES)


def stale(modules: dict[str, dict[str, str]], root: Path) -> list[str]:
    """The sources (relative to `root`) among the manifest's `modules` that differ from what was
    compiled, are gone, or have no extension beside them."""
    out = []
    for entry in modules.values():
        source = root / entry["source"]
        if not source.exists() or digest(source) != entry["sha256"] or not compiled_beside(source):
            out.append(entry["source"])
    return out


class SourceFirst(importlib.abc.MetaPathFinder):
    """Loads the named modules from their Python sources, whatever lies beside them."""

    def __init__(self, sources: dict[str, Path]):
        self.sources = sources

    def find_spec(self, name, path=None, target=None):
        source = self.sources.get(name)
        return None if source is None else importlib.util.spec_from_file_location(name, source)


def extensions_with_sources(root: Path) -> dict[str, Path]:
    """Every extension module under the packages that has a Python source beside it."""
    found = {}
    for package in PACKAGES:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            for ext in (root / package).rglob("*" + suffix):
                source = ext.with_name(ext.name.removesuffix(suffix) + ".py")
                if source.exists():
                    found[".".join(source.relative_to(root).with_suffix("").parts)] = source
    return found


def ensure_fresh(manifest: Path = MANIFEST, root: Path = ROOT) -> None:
    """Run the compiled modules only if all match their sources (once per process)."""
    global _checked
    if _checked:
        return
    _checked = True
    try:
        modules = json.loads(manifest.read_text())["modules"]
    except (OSError, ValueError, KeyError):  # not built (or the manifest was lost): no extension runs
        sources = extensions_with_sources(root)
        if sources:
            sys.meta_path.insert(0, SourceFirst(sources))
        return
    sources = {name: root / e["source"] for name, e in modules.items()}
    if os.environ.get(SWITCH) == "0":
        sys.meta_path.insert(0, SourceFirst(sources))
        return
    changed = stale(modules, root)
    if changed:
        sys.meta_path.insert(0, SourceFirst(sources))
        print(f"shapeshifter: the compiled modules are older than their sources ({', '.join(changed)}): "
              "running them as Python; `make` compiles them again", file=sys.stderr)
