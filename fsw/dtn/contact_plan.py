"""The Home-base's link to Earth as a contact plan: scheduled passes with a declared data rate,
and a one-way light time from a declared Earth-Saturn distance (the report: more than an hour).

Routing toward Earth is on this plan, not on contacts the radio finds: `earliest_arrival` says
when a bundle sent now (behind what is queued already) would be at Earth, walking the passes'
capacity, and `Transmitter` paces what goes out during a pass at its rate. `DelayLine` holds
what is on its way (in either direction) until its light time has passed. All times are DTN
times in ms, passed in.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field

LIGHT_M_PER_S = 299_792_458.0
AU_M = 149_597_870_700.0


def light_time_ms(distance_m: float) -> int:
    """One-way light time over `distance_m`, in whole ms (rounded up: nothing arrives early)."""
    if not math.isfinite(distance_m) or distance_m <= 0:
        raise ValueError(f"distance {distance_m} m: must be positive")
    return math.ceil(distance_m / LIGHT_M_PER_S * 1000)


@dataclass(frozen=True)
class Pass:
    """The link is up from `start_ms` to `end_ms`, carrying `rate_bps`."""
    start_ms: int
    end_ms: int
    rate_bps: float

    def __post_init__(self) -> None:
        if self.end_ms <= self.start_ms or not self.rate_bps > 0:
            raise ValueError(f"pass {self.start_ms}..{self.end_ms} ms at {self.rate_bps} bit/s: empty")

    def capacity_bits(self, from_ms: int) -> float:
        """What it can still carry from `from_ms` on."""
        return max(0, self.end_ms - max(from_ms, self.start_ms)) * self.rate_bps / 1000


@dataclass(frozen=True)
class ContactPlan:
    passes: tuple[Pass, ...]
    light_ms: int

    def __post_init__(self) -> None:
        for a, b in zip(self.passes, self.passes[1:]):
            if b.start_ms < a.end_ms:
                raise ValueError(f"passes overlap: {a.start_ms}..{a.end_ms} and {b.start_ms}..{b.end_ms} ms")

    @classmethod
    def periodic(cls, first_ms: int, period_ms: int, duration_ms: int, rate_bps: float, count: int,
                 distance_m: float) -> ContactPlan:
        """`count` passes of `duration_ms` every `period_ms` from `first_ms` (a ground station's
        daily visibility of Saturn), over `distance_m`."""
        if not 0 < duration_ms <= period_ms or count < 1:
            raise ValueError(f"{count} passes of {duration_ms} ms every {period_ms} ms: impossible")
        return cls(tuple(Pass(first_ms + k * period_ms, first_ms + k * period_ms + duration_ms, rate_bps)
                         for k in range(count)), light_time_ms(distance_m))

    def shifted(self, by_ms: int) -> ContactPlan:
        """The same passes `by_ms` later (earlier when negative): the far end's view of them."""
        return ContactPlan(tuple(Pass(p.start_ms + by_ms, p.end_ms + by_ms, p.rate_bps) for p in self.passes), self.light_ms)

    def open_at(self, now_ms: int) -> Pass | None:
        return next((p for p in self.passes if p.start_ms <= now_ms < p.end_ms), None)

    def next_pass(self, now_ms: int) -> Pass | None:
        """The pass open now, or the next to open; None after the last."""
        return next((p for p in self.passes if now_ms < p.end_ms), None)

    def earliest_arrival(self, now_ms: int, size_bytes: int, queued_bytes: int = 0) -> int | None:
        """When a bundle of `size_bytes` sent at `now_ms`, behind `queued_bytes` waiting already,
        would be whole at the far end; None when the plan's passes cannot carry it."""
        need = 8 * (queued_bytes + size_bytes)
        for p in self.passes:
            if p.end_ms <= now_ms:
                continue
            capacity = p.capacity_bits(now_ms)
            if need <= capacity:
                start = max(now_ms, p.start_ms)
                return start + math.ceil(need / p.rate_bps * 1000) + self.light_ms
            need -= capacity
        return None


@dataclass
class Transmitter:
    """Paces bundles onto the link during its passes: a bundle goes once the pass has had the
    airtime for it (the bits of the bundles before it included)."""
    plan: ContactPlan
    _credit_bits: float = 0.0
    _last_ms: int | None = None

    def due(self, now_ms: int, sizes: list[int]) -> int:
        """How many of the queued bundles (their sizes in bytes, in order) have gone by `now_ms`."""
        last, self._last_ms = self._last_ms, now_ms
        current = self.plan.open_at(now_ms)
        if current is None:
            self._credit_bits = 0.0  # between passes nothing carries over
            return 0
        since = current.start_ms if last is None or last < current.start_ms else last
        self._credit_bits += (now_ms - since) * current.rate_bps / 1000
        sent = 0
        for size in sizes:
            if 8 * size > self._credit_bits:
                break
            self._credit_bits -= 8 * size
            sent += 1
        if sent == len(sizes):
            self._credit_bits = 0.0  # an idle link banks no airtime for later
        return sent


@dataclass
class DelayLine:
    """What is on its way across the light time: each item comes out `light_ms` after it went in."""
    light_ms: int
    _heap: list[tuple[int, int, bytes]] = field(default_factory=list)
    _order: itertools.count = field(default_factory=itertools.count)

    def put(self, now_ms: int, item: bytes) -> int:
        """Send `item`; when it arrives."""
        arrival = now_ms + self.light_ms
        heapq.heappush(self._heap, (arrival, next(self._order), item))
        return arrival

    def arrived(self, now_ms: int) -> list[bytes]:
        out = []
        while self._heap and self._heap[0][0] <= now_ms:
            out.append(heapq.heappop(self._heap)[2])
        return out

    def __len__(self) -> int:
        return len(self._heap)
