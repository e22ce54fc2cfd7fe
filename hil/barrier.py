"""The lockstep barrier: the simulator advances only when every live vehicle has answered.

Pure logic, driven by the simulator's loop with wall-clock readings it passes in. A vehicle that
does not answer a step within `timeout_s` of wall time is dropped (the caller cuts its motors);
it rejoins as soon as it answers again. A vehicle whose presence vanished is removed at once.
A vehicle that has just appeared (`expect`) is waited for at its first step as a member would
be, so that no step passes before it can answer; one silent through that step joins only when
it answers, as a dropped member does.
"""

from __future__ import annotations


class LockstepBarrier:
    def __init__(self, timeout_s: float):
        if timeout_s <= 0:
            raise ValueError("barrier timeout must be positive")
        self.timeout_s = timeout_s
        self.members: set[int] = set()
        self.step_time: int | None = None
        self._expected: set[int] = set()  # appeared, not answered yet: waited for at their first step
        self._waiting: set[int] = set()
        self._deadline = 0.0

    def begin_step(self, time_usec: int, now: float) -> None:
        self.step_time = time_usec
        self._waiting = self.members | self._expected
        self._deadline = now + self.timeout_s

    @property
    def complete(self) -> bool:
        return not self._waiting

    @property
    def deadline(self) -> float:
        return self._deadline

    def expect(self, sysid: int) -> None:
        """The vehicle appeared: wait for it at the next step, though it is no member yet."""
        if sysid not in self.members:
            self._expected.add(sysid)

    def answer(self, sysid: int, time_usec: int) -> bool:
        """Record an answer; True when it (re)joined the barrier. Stale answers of members are ignored."""
        joined = sysid not in self.members
        if joined:
            self.members.add(sysid)
            self._expected.discard(sysid)
        if time_usec == self.step_time:
            self._waiting.discard(sysid)
        return joined

    def expire(self, now: float) -> list[int]:
        """At the deadline, drop the members still silent and stop waiting for the vehicles that
        appeared and never answered; returns the dropped members (sorted)."""
        if now < self._deadline or not self._waiting:
            return []
        self._expected -= self._waiting
        dropped = sorted(self._waiting & self.members)
        self.members.difference_update(dropped)
        self._waiting.clear()
        return dropped

    def remove(self, sysid: int) -> None:
        """The vehicle vanished (its presence token went away)."""
        self.members.discard(sysid)
        self._expected.discard(sysid)
        self._waiting.discard(sysid)
