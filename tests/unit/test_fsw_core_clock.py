"""The swarm's clock: SYSTEM_TIME on `sim/clock`, waits in simulation time, a stalled clock noticed."""

import asyncio

from fsw.core.clock import SimClock, clock_usec
from fsw.core.keys import Keys
from fsw.core.mavlink import Codec, DatagramParser

SIM = Codec(251, 0)


def tick(ms: int) -> bytes:
    return SIM.encode(SIM.mav.system_time_encode(0, ms))


class Subscriptions:
    def __init__(self):
        self.handlers = {}

    def subscribe(self, key, handler):
        self.handlers[key] = handler


def test_clock_usec_takes_the_last_system_time():
    hb = SIM.encode(SIM.mav.heartbeat_encode(2, 12, 0, 0, 0))
    assert clock_usec(DatagramParser().parse(tick(20) + hb + tick(40))) == 40_000
    assert clock_usec(DatagramParser().parse(hb)) is None


async def test_ticks_follow_sim_clock_and_bad_frames_are_counted():
    subs, seen = Subscriptions(), []
    clock = SimClock(subs, Keys(), seen.append)
    on_clock = subs.handlers["ss/titan/sim/clock"]
    assert clock.usec is None and clock.seconds is None
    on_clock("ss/titan/sim/clock", tick(1500))
    on_clock("ss/titan/sim/clock", tick(1520)[:-1])
    assert (clock.usec, clock.seconds, seen) == (1_500_000, 1.5, [1_500_000])
    assert clock.dropped == 1


async def test_until_waits_in_simulation_time_and_notices_a_stall():
    subs = Subscriptions()
    clock = SimClock(subs, Keys())
    on_clock = subs.handlers["ss/titan/sim/clock"]
    loop = asyncio.get_running_loop()
    for n in range(1, 6):
        loop.call_later(0.01 * n, on_clock, "k", tick(n * 20))
    assert await clock.until(80_000, stall_s=1.0)
    assert clock.usec == 80_000
    assert not await clock.until(10_000_000, stall_s=0.1)  # the clock stops at 100 ms
    assert clock.usec == 100_000
