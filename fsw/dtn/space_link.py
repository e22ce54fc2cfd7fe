"""The Home-base's link to Earth as a convergence layer: frames cross it only during the contact
plan's passes, paced at the pass's rate, and arrive one light time after they left.

The plan's passes are the ground station's: while one is open Earth sends, and hears what the
Home-base sent one light time earlier. So Earth transmits during the passes, and the Home-base
during the same passes one light time earlier (its signal arrives while Earth listens). Each
direction has its own transmitter and delay line. Earth is a contact of the homebase agent while
the homebase may transmit, and the homebase one of Earth's while Earth may; a bundle's
acknowledgement comes back a light time after the bundle arrived, so each agent waits twice the
light time and the longest pass (a bundle may wait that long for its airtime) before it sends a
bundle again (its `round_trip_ms`), and keeps every bundle in flight meanwhile (its `window`).
What is queued when a window closes waits for the next; a bundle that waited past its window may
then go twice, and the far end acknowledges the duplicate.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from fsw.dtn.agent import Agent
from fsw.dtn.contact_plan import ContactPlan, DelayLine, Transmitter

WINDOW = 1_000_000  # bundles in flight to the far end: all that are held (a light time of them)
QUEUE_MARGIN_MS = 60_000


@dataclass
class Direction:
    """One way across the link: what waits to go, the pacing, and what is on its way."""
    plan: ContactPlan
    queue: deque[bytes] = field(default_factory=deque)
    tx: Transmitter = field(init=False)
    line: DelayLine = field(init=False)

    def __post_init__(self) -> None:
        self.tx = Transmitter(self.plan)
        self.line = DelayLine(self.plan.light_ms)

    def step(self, now_ms: int) -> list[bytes]:
        """Put on the link what its airtime allows; what arrives at the far end by `now_ms`."""
        for _ in range(self.tx.due(now_ms, [len(f) for f in self.queue])):
            self.line.put(now_ms, self.queue.popleft())
        return self.line.arrived(now_ms)


class SpaceLink:
    def __init__(self, plan: ContactPlan, homebase: Agent, earth: Agent):
        self.plan = plan
        longest = max(p.end_ms - p.start_ms for p in plan.passes)  # a bundle may wait that long for its airtime
        self.ends = {homebase.node: homebase, earth.node: earth}
        # by sender: the homebase transmits a light time ahead of Earth's passes
        self.ways = {homebase.node: Direction(plan.shifted(-plan.light_ms)), earth.node: Direction(plan)}
        for near, far in ((homebase, earth), (earth, homebase)):
            near.round_trip_ms[far.node] = 2 * plan.light_ms + longest + QUEUE_MARGIN_MS
            near.window[far.node] = WINDOW  # the link paces them; acknowledgements are hours away
            near.send = self._sender(near.node, far.node, near.send)

    def _sender(self, near: str, far: str, other):
        """The agent's send: to the far end across this link, to anyone else as before (the radio)."""
        def send(peer: str, frame: bytes) -> None:
            if peer == far:
                self.ways[near].queue.append(frame)
            else:
                other(peer, frame)
        return send

    def step(self, now_ms: int) -> None:
        """Each agent's contact with the other while it may transmit, and what arrived handed over."""
        (a, agent_a), (b, agent_b) = self.ends.items()
        for near, far_name, agent in ((a, b, agent_a), (b, a, agent_b)):
            if self.ways[near].plan.open_at(now_ms) is not None:
                agent.contacts.add(far_name)
            elif far_name in agent.contacts:
                agent.contacts.discard(far_name)  # the pass closed: what is in flight is still on its way
            for frame in self.ways[near].step(now_ms):
                self.ends[far_name].on_frame(near, frame, now_ms)
