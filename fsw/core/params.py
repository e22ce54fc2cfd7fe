"""Parameters: declared once, validated, served and persisted by one mechanism.

A `ParamSpec` names a parameter exactly as PX4 does where PX4 has it. A `ParamStore` holds the
values of one process, with stable indices (declaration order, which is what PARAM_REQUEST_LIST
and PARAM_REQUEST_READ by index rely on), refuses out-of-range or wrongly typed values, tells
listeners about changes, and persists non-default values to a JSON file.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

FLOAT = "float"
INT = "int"

MAX_NAME_LEN = 16  # MAVLink param_id is 16 bytes


@dataclass(frozen=True)
class ParamSpec:
    name: str
    type: str
    default: float | int  # an int for an INT parameter (compiled, a float field would make it a float)
    min: float
    max: float
    unit: str
    description: str

    def __post_init__(self) -> None:
        if len(self.name) > MAX_NAME_LEN or not self.name.isascii():
            raise ValueError(f"parameter name {self.name!r} must be at most 16 ASCII characters")
        if self.type not in (FLOAT, INT):
            raise ValueError(f"parameter {self.name}: unknown type {self.type!r}")
        if not self.min <= self.default <= self.max:
            raise ValueError(f"parameter {self.name}: default {self.default} outside [{self.min}, {self.max}]")


def fparam(name: str, default: float, lo: float, hi: float, unit: str, description: str) -> ParamSpec:
    return ParamSpec(name, FLOAT, float(default), float(lo), float(hi), unit, description)


def iparam(name: str, default: int, lo: int, hi: int, unit: str, description: str) -> ParamSpec:
    return ParamSpec(name, INT, int(default), int(lo), int(hi), unit, description)


class ParamError(ValueError):
    """A parameter set that was refused; the message says why."""


class ParamStore:
    def __init__(self, specs: Iterable[ParamSpec], path: Path | None = None):
        self._specs: dict[str, ParamSpec] = {}
        for spec in specs:
            if spec.name in self._specs:
                raise ValueError(f"parameter {spec.name} declared twice")
            self._specs[spec.name] = spec
        self._names = list(self._specs)
        self._values: dict[str, float | int] = {n: self._specs[n].default for n in self._names}
        self._listeners: list[Callable[[str, float | int], None]] = []
        self.path = path
        if path is not None and path.exists():
            self._load(path)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: str) -> bool:
        return name in self._specs

    def __getitem__(self, name: str) -> float | int:
        return self._values[name]

    def spec(self, name: str) -> ParamSpec:
        return self._specs[name]

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str:
        if not 0 <= index < len(self._names):
            raise ParamError(f"no parameter at index {index}")
        return self._names[index]

    def names(self) -> list[str]:
        return list(self._names)

    def on_change(self, listener: Callable[[str, float | int], None]) -> None:
        self._listeners.append(listener)

    def validate(self, name: str, value: float) -> float | int:
        """The value as stored, or ParamError naming the problem."""
        spec = self._specs.get(name)
        if spec is None:
            raise ParamError(f"unknown parameter {name}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ParamError(f"{name}: {value} is not a finite value")
        stored: float | int
        if spec.type == INT:
            if float(value) != int(value):
                raise ParamError(f"{name} is an integer parameter, got {value}")
            stored = int(value)
        else:
            stored = float(value)
        if not spec.min <= stored <= spec.max:
            raise ParamError(f"{name}: {stored:g} outside [{spec.min:g}, {spec.max:g}] {spec.unit}".rstrip())
        return stored

    def set(self, name: str, value: float) -> float | int:
        stored = self.validate(name, value)
        if stored != self._values[name]:
            self._values[name] = stored
            self._save()
            for listener in self._listeners:
                listener(name, stored)
        return stored

    def _load(self, path: Path) -> None:
        try:
            saved = json.loads(path.read_text())
        except (OSError, ValueError):
            return  # an unreadable file leaves the defaults in place
        if not isinstance(saved, dict):
            return
        for name, value in saved.items():
            try:
                self._values[name] = self.validate(name, value)
            except (ParamError, TypeError, ValueError):
                continue  # a parameter that no longer exists or no longer fits is ignored

    def _save(self) -> None:
        if self.path is None:
            return
        changed = {n: v for n, v in self._values.items() if v != self._specs[n].default}
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(changed, indent=1, sort_keys=True))
        os.replace(tmp, self.path)
