"""Delivery latency and goodput of DTN bundles over radio hops (`python -m bench.dtn_links`).

The bundle agents (fsw/dtn/agent.py) on their radios' convergence layer (fsw/dtn/radio_cl.py),
in one process on the unit tests' shared air (tests/unit/test_fsw_dtn_radio_cl.py's `DtnAir`), in
simulation time: no process or network, and every loss drawn from `--seed`, so a run repeats
exactly. Nodes in a line, homebase 200 then Cobots 1, 2, 3, each in range of its neighbours only;
bundles go from the far Cobot to the homebase, custody hop by hop (each relay stores a bundle,
acknowledges it and forwards it on its own tick).

1. Delivery latency, sim time from `submit` at the far Cobot to delivery at the homebase, over 1
   and 3 hops at 0 % and 30 % frame loss per hop, a bundle every `--gap` ms (+- 20 %, drawn from
   the seed, so its phase to the agents' 100 ms tick varies): what custody, the agents' tick and
   their 2 s retransmission cost a bundle on its way. Light load by default; a shorter gap shows
   the queue that builds when the bundles in flight wait out retransmissions.
2. Goodput: a batch of bundles submitted at once at the far Cobot, lossless links at each link
   rate, over 1 and 3 hops; payload bytes delivered per sim second until the last one arrived,
   and as a share of the link rate: what the agents' window and timers make of the radio.

"frames/bundle" counts every bundle frame the agents hand their radios (retransmissions
included) per bundle delivered: custody alone needs one per hop. "queue drops": packets the radios' full send queues dropped. A benchmark, not a
test: it prints numbers and asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import sys

from fsw.core.radio import NOMINAL_BANDWIDTH
from fsw.dtn.bundle import endpoint
from fsw.dtn.radio_cl import node_name
from fsw.dtn.routing import MODES
from tests.unit.test_fsw_core_radio import HB, entry
from tests.unit.test_fsw_dtn_radio_cl import HOUR_MS, DtnAir

LINE = [HB, 1, 2, 3]
HOPS = (1, 3)
LOSSES = (0.0, 0.3)
WARMUP_S = 4.0  # beacons: every node hears its neighbours, the agents have their contacts
LIMIT_S = 600.0  # a run stops this long after its last submission, delivered or not
MAX_PAYLOAD = 60_000  # a bundle frame is one radio packet, and the radio's bulk queue holds 64 kB
RATES_KBPS = (NOMINAL_BANDWIDTH // 1000, 500, 100, 25)


class Line(DtnAir):
    """`DtnAir` along a line of nodes, losses seeded, timing the bundles that reach the homebase."""

    def __init__(self, hops: int, loss: float, rate_bps: int, mode: str, seed: int):
        nodes = LINE[:hops + 1]
        super().__init__(nodes, [entry(a, b, loss, rate_bps) for a, b in zip(nodes, nodes[1:])], mode)
        for n, mesh in self.nodes.items():
            mesh.rx.rng.seed(seed * 1000 + n)  # the air's nodes are seeded by node alone
        self.source = self.cl[nodes[-1]]
        self.latencies_ms: list[int] = []
        self.last_arrival = 0  # µs

    def step(self) -> None:
        super().step()
        arrived = self.delivered[HB][len(self.latencies_ms):]
        now_ms = self.cl[HB].dtn_time(self.now)
        self.latencies_ms += [now_ms - b.primary.creation.time for b in arrived]
        if arrived:
            self.last_arrival = self.now

    def submit_one(self, payload: bytes) -> None:
        self.source.agent.submit("science", endpoint(node_name(HB), "science"), payload,
                                 self.source.dtn_time(self.now), HOUR_MS)

    def drain(self, count: int) -> None:
        """Step until `count` bundles arrived or LIMIT_S passed."""
        deadline = self.now + LIMIT_S * 1e6
        while len(self.latencies_ms) < count and self.now < deadline:
            self.step()

    def queue_drops(self) -> int:
        return sum(mesh.tx.dropped for mesh in self.nodes.values())

    def frames_per_bundle(self) -> float:
        sent = sum(cl.agent.counters.sent for cl in self.cl.values())
        return sent / max(len(self.latencies_ms), 1)


def nearest_rank(values: list[int], q: float) -> int:
    ordered = sorted(values)
    return ordered[max(0, math.ceil(q * len(ordered)) - 1)]


# --- 1. latency ------------------------------------------------------------------------------------

def latency_run(hops: int, loss: float, args: argparse.Namespace) -> Line:
    line = Line(hops, loss, NOMINAL_BANDWIDTH, args.mode, args.seed)
    line.run(WARMUP_S)
    gaps = random.Random(args.seed)
    for _ in range(args.bundles):
        line.submit_one(bytes(args.payload))
        line.run(gaps.uniform(0.8, 1.2) * args.gap / 1e3)
    line.drain(args.bundles)
    return line


def latency_table(args: argparse.Namespace) -> None:
    print(f"1. delivery latency, sim time submit -> delivery, {args.bundles} bundles of {args.payload} B payload, "
          f"one every {args.gap:g} ms +- 20 %, {NOMINAL_BANDWIDTH / 1e6:g} Mbit/s links, "
          f"{args.mode} routing")
    print(f"{'hops':>4} {'loss/hop':>8} {'delivered':>9} {'median ms':>9} {'p95 ms':>8} {'max ms':>8} "
          f"{'frames/bundle':>13}")
    for hops in HOPS:
        for loss in LOSSES:
            line = latency_run(hops, loss, args)
            d = line.latencies_ms
            cells = (f"{statistics.median(d):9.0f} {nearest_rank(d, 0.95):8d} {max(d):8d}" if d
                     else f"{'-':>9} {'-':>8} {'-':>8}")
            print(f"{hops:>4} {loss:8.0%} {len(d):>9} {cells} {line.frames_per_bundle():13.2f}")


# --- 2. goodput ------------------------------------------------------------------------------------

def goodput_run(hops: int, rate_bps: int, args: argparse.Namespace) -> tuple[Line, float]:
    """The line after the batch, and the seconds from submission to the last arrival (LIMIT_S
    when some never came)."""
    line = Line(hops, 0.0, rate_bps, args.mode, args.seed)
    line.run(WARMUP_S)
    start = line.now
    for _ in range(args.bundles):
        line.submit_one(bytes(args.payload))
    line.drain(args.bundles)
    done = len(line.latencies_ms) == args.bundles
    return line, (line.last_arrival - start) / 1e6 if done else LIMIT_S


def goodput_table(args: argparse.Namespace) -> None:
    print()
    print(f"2. goodput, {args.bundles} bundles of {args.payload} B payload submitted at once, lossless links, "
          f"{args.mode} routing; payload delivered per sim second")
    print(f"{'link kbit/s':>11} {'hops':>4} {'delivered':>9} {'seconds':>8} {'goodput B/s':>11} {'of link':>7} "
          f"{'frames/bundle':>13} {'queue drops':>11}")
    for kbps in args.rates:
        for hops in HOPS:
            line, seconds = goodput_run(hops, kbps * 1000, args)
            bytes_per_s = len(line.latencies_ms) * args.payload / seconds
            print(f"{kbps:>11} {hops:>4} {len(line.latencies_ms):>9} {seconds:8.2f} {bytes_per_s:11.0f} "
                  f"{8 * bytes_per_s / (kbps * 1000):7.1%} {line.frames_per_bundle():13.2f} {line.queue_drops():>11}")


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m bench.dtn_links", description=__doc__.splitlines()[0])
    parser.add_argument("--bundles", type=int, default=100, help="bundles of each run (default %(default)s)")
    parser.add_argument("--payload", type=int, default=1024, help="payload bytes a bundle (default %(default)s)")
    parser.add_argument("--gap", type=float, default=1000.0, metavar="MS",
                        help="mean time between two bundles of the latency runs (default %(default)g)")
    parser.add_argument("--seed", type=int, default=1, help="of the losses and the latency runs' gaps (default %(default)s)")
    parser.add_argument("--mode", choices=MODES, default=MODES[0], help="the agents' routing (default %(default)s)")
    parser.add_argument("--rates", type=int, nargs="+", default=list(RATES_KBPS), metavar="KBPS",
                        help="link rates of the goodput runs, kbit/s (default %(default)s)")
    args = parser.parse_args()
    if args.bundles < 1:
        parser.error("--bundles: at least 1")
    if not 1 <= args.payload <= MAX_PAYLOAD:
        parser.error(f"--payload: 1..{MAX_PAYLOAD} bytes (a bundle frame goes in one radio packet)")
    if args.gap < 4:
        parser.error("--gap: at least 4 ms (a step of the air)")
    if args.seed < 0:
        parser.error("--seed: 0 or more")
    if min(args.rates) < 1:
        parser.error("--rates: at least 1 kbit/s each")
    return args


def main() -> int:
    args = parse_args()
    latency_table(args)
    goodput_table(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
