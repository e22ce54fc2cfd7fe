"""Fault scenarios: a timed list of changes to the fault table, checked whole before any is applied.

A scenario is TOML (`.toml`, Python's tomllib) or YAML (`.yaml`/`.yml`, only when PyYAML is
importable). It holds `steps` (YAML may also be a bare list of steps); steps are numbered from
1 in messages and must be in time order. `at` is in simulation seconds from the start of the
scenario. A step adds one fault or clears every fault:

    steps:
      - {at: 5.0, fault: loss, link: homebase-cobot-1, percent: 30, duration: 20}
      - {at: 8, fault: latency, node: cobot-2, ms: 200, jitter: 50}
      - {at: 10, fault: partition, groups: ["homebase,cobot-1", [cobot-2, cobot-3]]}
      - {at: 30, clear: all}

    [[steps]]
    at = 5.0
    fault = "loss"
    link = "homebase-cobot-1"
    percent = 30
    duration = 20

Fault steps use the names of `shapeshifter fault`: loss/duplicate `percent`, latency `ms`
(+ `jitter`), bandwidth `bits_per_s`, corrupt `ber`, each with `link` or `node` (`node: all`
for every link); blackout `node`; partition `groups`. `duration` (simulation seconds, 0 or
absent: until cleared) may follow any fault.
"""

from __future__ import annotations

import importlib.util
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fsw.core.faults import SCOPED, VALUE_NAMES, Fault, FaultError, FaultTable, describe, fault_from, timed

YAML_SUFFIXES = (".yaml", ".yml")


class ScenarioError(ValueError):
    """A scenario file is unreadable or has a bad step; the message names the file and the step."""


@dataclass(frozen=True)
class Step:
    """At `at_s`, add `fault` for `duration_s` (0: until cleared), or clear every fault (`fault` None)."""

    at_s: float
    fault: Fault | None
    duration_s: float = 0.0

    def apply(self, table: FaultTable, now_usec: int) -> str:
        """Change the table at simulation time `now_usec`; what was done, for the user."""
        if self.fault is None:
            removed = table.clear()
            return f"cleared {len(removed)} fault(s)"
        fault_id = table.add(timed(self.fault, self.duration_s, now_usec))
        return f"added #{fault_id} {describe(table[fault_id])}"


def yaml_available() -> bool:
    return importlib.util.find_spec("yaml") is not None


# --- reading -------------------------------------------------------------------------------------

def _load_yaml(path: Path, text: str) -> Any:
    try:
        import yaml
    except ImportError:
        raise ScenarioError(f"{path}: YAML needs PyYAML, which is not installed; write the scenario in TOML") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None


def _load(path: Path) -> Any:
    """The file's data, by its suffix."""
    if path.suffix != ".toml" and path.suffix not in YAML_SUFFIXES:
        raise ScenarioError(f"{path}: unknown scenario format {path.suffix!r}: use .toml, .yaml or .yml")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    if path.suffix in YAML_SUFFIXES:
        return _load_yaml(path, text)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None


def _raw_steps(path: Path, data: Any) -> list:
    if isinstance(data, dict) and set(data) == {"steps"}:
        data = data["steps"]
    if not isinstance(data, list) or not data:
        raise ScenarioError(f"{path}: a scenario is a non-empty list of steps under 'steps'")
    return data


# --- one step ------------------------------------------------------------------------------------

def _number(raw: dict, key: str, default: float | None = None) -> float:
    value = raw.get(key, default)
    if value is None:
        raise FaultError(f"'{key}' is missing")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FaultError(f"'{key}' must be a number, not {value!r}")
    return float(value)


def _name(raw: dict, key: str) -> str | None:
    """A node or link name; YAML and TOML may give a bare system id as a number."""
    value = raw.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise FaultError(f"'{key}' must be a node name, not {value!r}")
    return str(value)


def _groups(raw: dict) -> list[str]:
    """Partition groups, each a comma list or a list of names, as comma lists."""
    groups = raw.get("groups")
    if not isinstance(groups, list):
        raise FaultError("'groups' must be a list of groups (comma lists or lists of nodes)")
    return [",".join(map(str, g)) if isinstance(g, list) else str(g) for g in groups]


def _allowed_keys(name: str) -> set[str]:
    keys = {"at", "fault", "duration", *VALUE_NAMES[name]}
    if name in SCOPED:
        keys |= {"link", "node"}
    return keys | ({"node"} if name == "blackout" else set()) | ({"groups"} if name == "partition" else set())


def _check_keys(raw: dict, allowed: set[str]) -> None:
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise FaultError(f"unknown key(s) {', '.join(map(repr, unknown))}: expected {', '.join(sorted(allowed))}")


def _clear_step(raw: dict, at_s: float) -> Step:
    _check_keys(raw, {"at", "clear"})
    if raw["clear"] != "all":
        raise FaultError(f"'clear' must be all, not {raw['clear']!r}")
    return Step(at_s, None)


def _fault_step(raw: dict, at_s: float) -> Step:
    name = raw.get("fault")
    if not isinstance(name, str) or name not in VALUE_NAMES:
        raise FaultError(f"'fault' must be one of {', '.join(VALUE_NAMES)}, not {name!r}")
    _check_keys(raw, _allowed_keys(name))
    required = VALUE_NAMES[name][:1]
    values = {key: _number(raw, key, None if key in required else 0.0) for key in VALUE_NAMES[name]}
    if name == "blackout" and "node" not in raw:
        raise FaultError("'node' is missing")
    groups = _groups(raw) if name == "partition" else []
    fault = fault_from(name, values, link=_name(raw, "link"), node=_name(raw, "node"), groups=groups)
    duration = _number(raw, "duration", 0.0)
    if duration < 0:
        raise FaultError(f"duration {duration:g} s is negative")
    return Step(at_s, fault, duration)


def parse_step(raw: Any) -> Step:
    """One step from its mapping; FaultError names the problem."""
    if not isinstance(raw, dict):
        raise FaultError(f"a step is a mapping of keys, not {raw!r}")
    at_s = _number(raw, "at")
    if at_s < 0:
        raise FaultError(f"at {at_s:g} s is negative")
    if ("clear" in raw) == ("fault" in raw):
        raise FaultError("a step has exactly one of 'fault' or 'clear'")
    return _clear_step(raw, at_s) if "clear" in raw else _fault_step(raw, at_s)


# --- the file ------------------------------------------------------------------------------------

def parse_scenario(path: Path | str) -> list[Step]:
    """Every step of a scenario file, or ScenarioError for the first bad one (nothing partial)."""
    path = Path(path)
    steps: list[Step] = []
    for number, raw in enumerate(_raw_steps(path, _load(path)), start=1):
        try:
            step = parse_step(raw)
        except FaultError as exc:
            raise ScenarioError(f"{path}: step {number}: {exc}") from None
        if steps and step.at_s < steps[-1].at_s:
            raise ScenarioError(f"{path}: step {number}: at {step.at_s:g} s is before step {number - 1} (at {steps[-1].at_s:g} s)")
        steps.append(step)
    return steps
