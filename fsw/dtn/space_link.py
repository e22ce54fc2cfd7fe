"""The Home-base's link to Earth as a convergence layer: frames cross it only during the contact
plan's passes, paced at the pass's rate, and arrive one light time after they left.

The plan's passes are the ground station's: while one is open Earth sends, and hears what the
Home-base sent one light time earlier. So Earth transmits during the passes, and the Home-base
during the same passes one light time earlier (its signal arrives while Earth listens). Each end
is a `SpaceTerminal` in its own process: it paces what its agent sends onto the link and hands
each frame to `transmit` with the DTN time it left; the far terminal `receive`s it and holds it
until a light time after that (the two processes share simulation time, so what carries the
frame between them adds nothing). The far end is a contact of the agent while its terminal may
transmit; a bundle's acknowledgement comes back a light time after the bundle arrived, so the
agent waits twice the light time and the longest pass (a bundle may wait that long for its
airtime) before it sends a bundle again (its `round_trip_ms`), and keeps every bundle in flight
meanwhile (its `window`). What is queued when a window closes waits for the next; a bundle that
waited past its window may then go twice, and the far end acknowledges the duplicate.

Routing across the link is on the plan, not opportunistic: the Home-base hands Earth only the
bundles for nodes beyond the swarm, Earth the Home-base only those for the swarm's nodes, and
each hands a bundle over whole (it is released once acknowledged, not kept as an epidemic copy).
"""

from __future__ import annotations

import argparse
import struct
from collections import deque
from typing import Callable

from fsw.core.cli_args import non_negative_float, positive_float
from fsw.core.keys import EARTH_NODE, HOMEBASE_NODE, Keys, sysid_of_cobot_node
from fsw.core.transport import Transport
from fsw.dtn.agent import Agent
from fsw.dtn.contact_plan import AU_M, ContactPlan, DelayLine, Transmitter

WINDOW = 1_000_000  # bundles in flight to the far end: all that are held (a light time of them)
QUEUE_MARGIN_MS = 60_000
DEPARTURE = struct.Struct(">Q")  # a frame between the terminals' processes: when it left, then the frame

Transmit = Callable[[int, bytes], None]


def in_swarm(node: str) -> bool:
    return node == HOMEBASE_NODE or sysid_of_cobot_node(node) is not None


class SpaceTerminal:
    """One end of the link: `agent`'s contact with `far` on the ground station's `plan`."""

    def __init__(self, plan: ContactPlan, agent: Agent, far: str, transmit: Transmit):
        self.agent = agent
        self.far = far
        self.transmit = transmit
        earth_end = agent.node == EARTH_NODE
        self.tx_plan = plan if earth_end else plan.shifted(-plan.light_ms)
        self.tx = Transmitter(self.tx_plan)
        self.queue: deque[bytes] = deque()
        self.line = DelayLine(plan.light_ms)
        longest = max(p.end_ms - p.start_ms for p in plan.passes)
        agent.round_trip_ms[far] = 2 * plan.light_ms + longest + QUEUE_MARGIN_MS
        agent.window[far] = WINDOW  # the link paces them; acknowledgements are hours away
        agent.routes[far] = in_swarm if earth_end else (lambda node: not in_swarm(node))
        agent.max_bundle[far] = int(min(p.capacity_bits(p.start_ms) for p in plan.passes) // 8)  # what one pass carries
        agent.links[far] = self.queue.append

    def receive(self, departed_ms: int, frame: bytes) -> None:
        """A frame the far terminal put on the link at `departed_ms`."""
        self.line.put(departed_ms, frame)

    def step(self, now_ms: int) -> None:
        """The agent's contact while this end may transmit, what its airtime allows put on the
        link, and what has arrived handed to the agent."""
        if self.tx_plan.open_at(now_ms) is not None:
            self.agent.contacts.add(self.far)
        else:
            self.agent.contacts.discard(self.far)  # the pass closed: what is in flight is still on its way
        for _ in range(self.tx.due(now_ms, [len(f) for f in self.queue])):
            self.transmit(now_ms, self.queue.popleft())
        for frame in self.line.arrived(now_ms):
            self.agent.on_frame(self.far, frame, now_ms)


def encode_departure(departed_ms: int, frame: bytes) -> bytes:
    return DEPARTURE.pack(departed_ms) + frame


def decode_departure(payload: bytes) -> tuple[int, bytes] | None:
    """(departed_ms, frame), or None for a payload too short to carry one."""
    if len(payload) <= DEPARTURE.size:
        return None
    return DEPARTURE.unpack_from(payload)[0], payload[DEPARTURE.size:]


class CarriedTerminal:
    """A terminal in its own process, its frames carried over Zenoh (`Keys.space` of each end)."""

    def __init__(self, transport: Transport, keys: Keys, plan: ContactPlan, agent: Agent, far: str):
        out = transport.publisher(keys.space(agent.node))
        self.terminal = SpaceTerminal(plan, agent, far, lambda departed, frame: out.put(encode_departure(departed, frame)))
        self.inbox = transport.inbox(keys.space(far))
        self.malformed = 0

    def step(self, now_ms: int) -> None:
        for payload in self.inbox.drain():
            carried = decode_departure(payload)
            if carried is None:
                self.malformed += 1
            else:
                self.terminal.receive(*carried)
        self.terminal.step(now_ms)


class SpaceLink:
    """Both ends in one process (tests, benches): each terminal transmits into the other."""

    def __init__(self, plan: ContactPlan, homebase: Agent, earth: Agent):
        self.plan = plan
        self.homebase = SpaceTerminal(plan, homebase, earth.node, lambda t, f: self.earth.receive(t, f))
        self.earth = SpaceTerminal(plan, earth, homebase.node, self.homebase.receive)

    def step(self, now_ms: int) -> None:
        self.homebase.step(now_ms)
        self.earth.step(now_ms)


# --- the link's declared parameters, the same for the Home-base's and Earth's processes --------------
DEFAULT_DISTANCE_AU = 9.5  # Earth-Saturn, about 8-11 AU: a light time of some 79 minutes
DEFAULT_PASS_FIRST_S = 600.0
DEFAULT_PASS_EVERY_S = 24 * 3600.0
DEFAULT_PASS_LENGTH_S = 8 * 3600.0  # a Deep Space Network station's daily track of Saturn
DEFAULT_PASS_RATE_BPS = 2000.0
PASS_COUNT = 400  # a year of daily passes: longer than any run


def add_space_link_args(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("the Home-base's link to Earth (the same for both ends)")
    group.add_argument("--earth-distance-au", type=positive_float, default=DEFAULT_DISTANCE_AU,
                       help="Earth-Saturn distance in AU, giving the one-way light time (default %(default)g)")
    group.add_argument("--pass-first", type=non_negative_float, default=DEFAULT_PASS_FIRST_S,
                       help="simulated second at which Earth's first pass opens (default %(default)g)")
    group.add_argument("--pass-every", type=positive_float, default=DEFAULT_PASS_EVERY_S,
                       help="simulated seconds from one pass to the next (default %(default)g)")
    group.add_argument("--pass-length", type=positive_float, default=DEFAULT_PASS_LENGTH_S,
                       help="simulated seconds a pass lasts (default %(default)g)")
    group.add_argument("--pass-rate", type=positive_float, default=DEFAULT_PASS_RATE_BPS,
                       help="data rate during a pass, bit/s, each way (default %(default)g)")


def space_link_argv(args: argparse.Namespace) -> list[str]:
    """The options of `add_space_link_args` as a command line, for the processes a launcher starts."""
    return ["--earth-distance-au", repr(args.earth_distance_au), "--pass-first", repr(args.pass_first),
            "--pass-every", repr(args.pass_every), "--pass-length", repr(args.pass_length),
            "--pass-rate", repr(args.pass_rate)]


def plan_from(parser: argparse.ArgumentParser, args: argparse.Namespace, epoch_ms: int) -> ContactPlan:
    """The contact plan the options declare, on DTN time from `epoch_ms` (simulation time 0);
    a bad option is the parser's error."""
    if args.earth_distance_au >= 100:
        parser.error(f"--earth-distance-au {args.earth_distance_au}: within 0..100 AU")
    try:
        return ContactPlan.periodic(epoch_ms + round(args.pass_first * 1000), round(args.pass_every * 1000),
                                    round(args.pass_length * 1000), args.pass_rate, PASS_COUNT,
                                    args.earth_distance_au * AU_M)
    except ValueError as exc:
        parser.error(f"the passes: {exc}")
