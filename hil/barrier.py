"""The lockstep barrier: the simulator advances only when every live vehicle has answered.

Pure logic, driven by the simulator's loop with wall-clock readings it passes in. A vehicle that
does not answer a step within `timeout_s` of wall time is dropped (the caller cuts its motors);
it rejoins as soon as it answers again. A vehicle whose presence vanished is removed at once.
"""

from __future__ import annotations


class LockstepBarrier:
    def __init__(self, timeout_s: float):
        if timeout_s <= 0:
            raise ValueError("barrier timeout must be positive")
        self.timeout_s = timeout_s
        self.members: set[int] = set()
        self.step_time: int | None = None
        self._waiting: set[int] = set()
        self._deadline = 0.0

    def begin_step(self, time_usec: int, now: float) -> None:
        self.step_time = time_usec
        self._waiting = set(self.members)
        self._deadline = now + self.timeout_s

    @property
    def complete(self) -> bool:
        return not self._waiting

    @property
    def deadline(self) -> float:
        return self._deadline

    def answer(self, sysid: int, time_usec: int) -> bool:
        """Record an answer; True when it (re)joined the barrier. Stale answers of members are ignored."""
        if sysid not in self.members:
            self.members.add(sysid)  # joins from the next step on
            return True
        if time_usec == self.step_time:
            self._waiting.discard(sysid)
        return False

    def expire(self, now: float) -> list[int]:
        """Drop the members still silent at the deadline; returns them (sorted)."""
        if now < self._deadline or not self._waiting:
            return []
        dropped = sorted(self._waiting)
        self.members.difference_update(dropped)
        self._waiting.clear()
        return dropped

    def remove(self, sysid: int) -> None:
        """The vehicle vanished (its presence token went away)."""
        self.members.discard(sysid)
        self._waiting.discard(sysid)
