"""The schedule table of a flight software: which module runs, in what order and how often.

PX4 runs its modules on work queues, each on an interval or when a topic it subscribes to is
published; F' wires its components in a topology. Here one table does both for a lockstep
flight software: every HIL step the schedule walks its rows in order and runs each module whose
divider the step falls on, or that a topic woke since (`waker`), with the time since its last
run. PX4's modules bound their dt (mc_rate_control 0.125-20 ms, mc_pos_control 2-40 ms) so that
a module left idle does not integrate the gap: a row gives its nominal period instead of an
elapsed time beyond twice that period.
"""

from __future__ import annotations

from typing import Callable

from mypy_extensions import mypyc_attr


@mypyc_attr(allow_interpreted_subclasses=True)  # tests drive the schedule with modules of their own
class Module:
    """A part of the flight software: it reads the latest values of its input topics and
    publishes its outputs. It never calls another module's step."""

    name = "module"

    def update(self, now: int, dt: float) -> None:
        raise NotImplementedError


class Row:
    __slots__ = ("module", "divider", "period", "woken", "last_run")

    def __init__(self, module: Module, divider: int, period: float):
        self.module = module
        self.divider = divider
        self.period = period
        self.woken = False
        self.last_run = -1


class Schedule:
    def __init__(self, rate_hz: float, rows: list[tuple[Module, int]]):
        names = [m.name for m, _ in rows]
        if len(set(names)) != len(names):
            raise ValueError(f"a module appears twice in the schedule: {names}")
        if any(divider < 1 for _, divider in rows):
            raise ValueError("a divider must be at least 1")
        self.rate_hz = rate_hz
        self.rows = [Row(m, d, d / rate_hz) for m, d in rows]
        self._by_name = {row.module.name: row for row in self.rows}
        self.steps = 0

    def table(self) -> list[tuple[str, float]]:
        """(module, rate in Hz) in the order they run: the documentation's schedule."""
        return [(row.module.name, self.rate_hz / row.divider) for row in self.rows]

    def waker(self, name: str) -> Callable[[object], None]:
        """A topic callback that makes module `name` run in the next pass that reaches it."""
        row = self._by_name[name]

        def wake(_value: object) -> None:
            row.woken = True
        return wake

    def run(self, now: int) -> None:
        """One pass; the first runs every module."""
        step = self.steps
        self.steps = step + 1
        for row in self.rows:
            if row.woken or step % row.divider == 0:
                row.woken = False
                elapsed = (now - row.last_run) * 1e-6
                dt = elapsed if row.last_run >= 0 and 0.0 < elapsed <= 2.0 * row.period else row.period
                row.last_run = now
                row.module.update(now, dt)
