"""Explicit state machines: a transition table and one `_set_state` that logs and reports.

A table maps (state, event) to the next state; an event with no row is refused, and the refusal
is part of the answer (the caller turns it into a MAV_RESULT and a STATUSTEXT). Tests walk every
row through `rows()`.
"""

from __future__ import annotations

import logging
from enum import Enum
from typing import Callable, Generic, TypeVar

S = TypeVar("S", bound=Enum)
E = TypeVar("E", bound=Enum)


class StateMachine(Generic[S, E]):
    def __init__(
        self,
        name: str,
        table: dict[tuple[S, E], S],
        initial: S,
        on_change: Callable[[S, S, E], None] | None = None,
    ):
        self.name = name
        self._table = dict(table)
        self.state = initial
        self._on_change = on_change
        self._log = logging.getLogger(name)

    def rows(self) -> list[tuple[S, E, S]]:
        return [(s, e, n) for (s, e), n in self._table.items()]

    def allows(self, event: E) -> bool:
        return (self.state, event) in self._table

    def handle(self, event: E) -> bool:
        """Apply `event`; False (and no change) when the table has no row for it."""
        nxt = self._table.get((self.state, event))
        if nxt is None:
            return False
        if nxt is not self.state:
            self._set_state(nxt, event)
        return True

    def _set_state(self, new: S, event: E) -> None:
        old, self.state = self.state, new
        self._log.info("%s -> %s on %s", old.name, new.name, event.name)
        if self._on_change is not None:
            self._on_change(old, new, event)
