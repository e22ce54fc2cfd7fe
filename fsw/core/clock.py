"""Simulation time as the swarm's `sim/clock` key tells it: the one reader of it for every
program that follows the swarm's time (launcher, homebase, fault command, demo, bench, tests).

The simulator puts SYSTEM_TIME (`time_boot_ms` = simulation time) every fifth step, 50 Hz of
simulation time. `SimClock` keeps the latest value; `until` waits in
simulation time, with a wall-clock bound only to notice a clock that has stopped (a stalled or
gone simulator), never to time the event itself.
"""

from __future__ import annotations

import asyncio
from typing import Callable

from fsw.core.keys import Keys
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.transport import Transport


def clock_usec(msgs) -> int | None:
    """The simulation time in the last SYSTEM_TIME among `msgs`, or None."""
    usec = None
    for msg in msgs:
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_SYSTEM_TIME:
            usec = msg.time_boot_ms * 1000
    return usec


class SimClock:
    """The swarm's simulation time, kept current by the asyncio loop of `transport`.

    `on_tick(usec)` runs in the loop at every tick. `usec` is None until the first tick."""

    def __init__(self, transport: Transport, keys: Keys, on_tick: Callable[[int], None] | None = None):
        self.usec: int | None = None
        self._on_tick = on_tick
        self._parser = DatagramParser()
        self._tick = asyncio.Event()
        transport.subscribe(keys.clock, self._on_clock)

    @property
    def dropped(self) -> int:
        return self._parser.dropped

    @property
    def seconds(self) -> float | None:
        return None if self.usec is None else self.usec * 1e-6

    def _on_clock(self, key: str, payload: bytes) -> None:
        usec = clock_usec(self._parser.parse(payload))
        if usec is None:
            return
        self.usec = usec
        self._tick.set()
        if self._on_tick is not None:
            self._on_tick(usec)

    async def next_tick(self, stall_s: float) -> bool:
        """Wait for the next tick; False if none comes within `stall_s` wall seconds."""
        self._tick.clear()
        try:
            await asyncio.wait_for(self._tick.wait(), stall_s)
            return True
        except asyncio.TimeoutError:
            return False

    async def until(self, usec: int, stall_s: float) -> bool:
        """Wait until simulation time reaches `usec`; False if the clock stops for `stall_s` wall
        seconds on the way (however long the whole wait takes in wall time)."""
        while self.usec is None or self.usec < usec:
            if not await self.next_tick(stall_s):
                return False
        return True
