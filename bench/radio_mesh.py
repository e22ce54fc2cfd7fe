"""Cost, latency and throughput of the radio mesh layer (`python -m bench.radio_mesh`).

Everything runs on `fsw.core.radio` alone, in simulation time, with a small simulated air like the
unit tests' (every node hears every transmission in the same step; the link table decides who
is in range), so it needs no process or network and repeats exactly (seeded), apart
from the CPU timings. Nodes in a line: homebase 200, then Cobots 1, 2, 3, 4, neighbours only in
range, each link at SIM_RADIO_BW, the channel rate.

1. CPU per frame, in microseconds of this machine, median of repeats of many frames, with no fault
   and with three faults on every link (1 % loss, 50 +- 20 ms latency, bit error rate 1e-6):
   sender (send + tick), receiver (on_air + arrivals), relay (on_air + arrivals + tick), and the
   two cheaper things a node does for frames not meant for it: a unicast overheard from a
   neighbour (it only occupies the air: carrier sense), and a transmission from a node out of
   range. In brackets: the share of one core that role costs when its frames come at the full
   channel rate.
2. Added latency, simulation time from `send` at the homebase to delivery at the far end, light
   load (one frame every 25 ms), over 1, 2 and 4 hops, nodes stepped at 250 Hz (SIM_RATE, as the
   Cobots poll their radio) and at 10 kHz (close to the model's own delay: airtime + base latency
   + fault).
3. The report's mesh experiment (4 nodes about 40 m apart, about 700 kbit/s end to end): 4 nodes
   in a line, the homebase sending to the far one at a swept fraction of the channel rate (and
   with its queue kept full); payload bit/s delivered at the far end, and the frames the relays'
   queues dropped. The air is shared, so the end-to-end rate is a result of the channel rate and
   of relaying: this is the table that fixes SIM_RADIO_BW.

A benchmark, not a test: it prints numbers and asserts nothing.
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import struct
import sys
import time

from fsw.core.faults import CORRUPTION, LATENCY, LOSS, Fault, FaultTable
from fsw.core.radio import (
    BASE_LATENCY_US, DATA, HEADER, LinkFaults, LinkTable, MeshNode, Packet, encode_packet,
)
from fsw.core.mavlink import mav
from sim_bridge.params import RADIO

HB = 200
CHAIN = [HB, 1, 2, 3, 4]
BANDWIDTH = next(p.default for p in RADIO if p.name == "SIM_RADIO_BW")  # bit/s of the channel
LINK_PERIOD_US = 250_000  # SIM_RADIO_PERIOD: how often the simulator republishes the link table
STEP_US = 4_000  # 250 Hz, SIM_RATE
SIZES = (60, 300, 1000)
NEVER = 10**15  # µs: a beacon period or table timeout that never comes within a run


def entry(a: int, b: int, loss: float) -> tuple:
    """A link-table tuple in `Link` order: a, b, loss, bandwidth, range, distance, los, environment."""
    return (a, b, loss, BANDWIDTH, 60.0, 20.0, 1, mav.SS_RADIO_ENV_OPEN)


def line(nodes: list[int], loss: float = 0.0) -> list[tuple]:
    return [entry(a, b, loss) for a, b in zip(nodes, nodes[1:])]


def fault_table(*faults: Fault) -> FaultTable:
    table = FaultTable()
    for fault in faults:
        table.add(fault)
    return table


NO_FAULTS = fault_table()
THREE_FAULTS = fault_table(Fault(LOSS, value1=1.0), Fault(LATENCY, value1=50.0, value2=20.0),
                           Fault(CORRUPTION, value1=1e-6))
LATENCY_FAULT = fault_table(Fault(LATENCY, value1=50.0, value2=20.0))


def airtime_us(payload: int) -> float:
    return (HEADER.size + payload) * 8e6 / BANDWIDTH


class Air:
    """The shared medium stepping simulation time (as tests/unit/test_fsw_core_radio.py): what a
    node transmits in a step is heard by every other node in the same step."""

    def __init__(self, nodes: list[int], entries: list[tuple], step_usec: int = STEP_US, **kwargs):
        self.links = LinkTable()
        self.faults = LinkFaults()
        self.entries = entries
        self.step_usec = step_usec
        self.now = 0
        self.nodes = {n: MeshNode(n, n, self.links, self.faults, **kwargs) for n in nodes}
        self.inbox: dict[int, list[tuple[int, bytes]]] = {n: [] for n in nodes}
        self.relays = [self.nodes[n] for n in nodes[1:-1]]

    def step(self) -> None:
        if self.now % LINK_PERIOD_US == 0:
            self.links.update(self.entries, self.now)
        air = [(n, node.tick(self.now)) for n, node in self.nodes.items()]
        for n, node in self.nodes.items():
            got = node.arrivals(self.now)
            for tx, packets in air:
                if tx != n:
                    for packet in packets:
                        got += node.on_air(packet, self.now)
            if got:
                self.inbox[n] += [(self.now, p) for p in got]
        self.now += self.step_usec

    def run_until(self, t_usec: int) -> None:
        while self.now < t_usec:
            self.step()

    def routed(self) -> bool:
        """Every node has a route to the far end and back (no flooding needed)."""
        ends = (self.entries[0][0], self.entries[-1][1])
        return all(node.router.next_hop(end) is not None
                   for n, node in self.nodes.items() for end in ends if end != n)


# --- 1. CPU per frame ------------------------------------------------------------------------------

def _converged_chain(faults: FaultTable) -> Air:
    """The 5-node chain with routes in place, beacons and table expiry out of the way, so a timing
    loop sees only the per-frame work (beacons cost per second, not per frame)."""
    air = Air(CHAIN, line(CHAIN), beacon_period_usec=100_000)
    air.run_until(600_000)
    for node in air.nodes.values():
        node.beacon_period_usec = NEVER  # the beacon due next is the last one: no expiry after it
    air.run_until(1_000_000)
    assert air.routed(), "the chain did not converge"
    air.links.timeout_usec = NEVER
    air.faults.update(faults)
    return air


def _roles(air: Air, payload: bytes):
    """name -> loop(n) running n frames through one node's radio layer, time advancing at the link rate."""
    size = len(payload)
    dt = math.ceil(airtime_us(size)) + BASE_LATENCY_US  # one frame per period: no queue builds
    base = BASE_LATENCY_US
    clock = [air.now]

    def frame(tx, next_hop, dst=4):
        return encode_packet(Packet(DATA, HB, dst, tx, next_hop, 0, 12, payload))

    def sender(n):
        node, t = air.nodes[HB], clock[0]
        for _ in range(n):
            node.send(payload, 4, t)
            node.tick(t + dt)
            t += dt
        clock[0] = t

    def receiver(n, node, packet):
        t = clock[0]
        for _ in range(n):
            node.on_air(packet, t)
            node.arrivals(t + base)
            t += dt
        clock[0] = t

    def relay(n, node, packet):
        t = clock[0]
        for _ in range(n):
            node.on_air(packet, t)
            node.arrivals(t + base)
            node.tick(t + dt)
            t += dt
        clock[0] = t

    return {
        "sender": sender,
        "receiver": lambda n: receiver(n, air.nodes[4], frame(3, 4)),
        "relay": lambda n: relay(n, air.nodes[2], frame(1, 2)),
        "overheard": lambda n: receiver(n, air.nodes[1], frame(2, 3)),  # 2 -> 3, heard by 1
        "out of range": lambda n: receiver(n, air.nodes[4], frame(1, 2)),  # 1 -> 2, heard by 4
    }


def _median_us(loop, frames: int, repeats: int) -> float:
    loop(frames // 10)  # warm the caches and the statistics windows
    enabled = gc.isenabled()
    gc.disable()  # as timeit does
    try:
        samples = []
        for _ in range(repeats):
            start = time.perf_counter()
            loop(frames)
            samples.append((time.perf_counter() - start) / frames * 1e6)
    finally:
        if enabled:
            gc.enable()
    return statistics.median(samples)


def cpu_table(frames: int, repeats: int) -> None:
    print(f"1. CPU per frame, µs (share of one core at {BANDWIDTH // 1000} kbit/s of such frames); "
          f"median of {repeats} x {frames} frames")
    print(f"{'role':<13} {'faults':<7}" + "".join(f" {f'{s} B payload':>18}" for s in SIZES))
    for role in ("sender", "receiver", "relay", "overheard", "out of range"):
        for name, faults in (("none", NO_FAULTS), ("three", THREE_FAULTS)):
            cells = []
            for size in SIZES:
                air = _converged_chain(faults)
                us = _median_us(_roles(air, (bytes(range(256)) * 4)[:size])[role], frames, repeats)
                share = us / airtime_us(size) * 100
                cells.append(f"{us:8.1f} ({share:5.2f}%)")
            print(f"{role:<13} {name:<7}" + "".join(f" {c:>18}" for c in cells))


# --- 2. added latency ------------------------------------------------------------------------------

SEQ = struct.Struct("<I")


def latency_run(hops: int, faults: FaultTable, step_usec: int, payload: int = 300, frames: int = 200,
                spacing_usec: int = 25_000) -> list[float]:
    """End-to-end delays (µs) of `frames` frames sent from the homebase over `hops` hops."""
    nodes = CHAIN[:hops + 1]
    air = Air(nodes, line(nodes))
    air.run_until(4_000_000)  # beacons: neighbours, link states, routes
    assert air.routed(), f"{hops}-hop chain did not converge"
    air.faults.update(faults)
    air.step_usec = step_usec
    pad = bytes(payload - SEQ.size)
    sent: dict[int, int] = {}
    src, far = air.nodes[HB], nodes[-1]
    for i in range(frames):
        air.run_until(air.now + spacing_usec)
        sent[i] = air.now
        assert src.send(SEQ.pack(i) + pad, far, air.now)
    air.run_until(air.now + 1_000_000)  # drain: at most 4 x 70 ms in flight
    got = {SEQ.unpack_from(p)[0]: t for t, p in air.inbox[far]}
    assert sorted(got) == list(range(frames)), "a frame was lost on a lossless chain"
    return [got[i] - sent[i] for i in range(frames)]


def latency_table() -> None:
    print()
    print(f"2. added latency, sim time send -> delivery, 300 B payload (airtime {airtime_us(300) / 1e3:.2f} ms "
          f"per hop, base latency {BASE_LATENCY_US / 1e3:g} ms per hop), 200 frames 25 ms apart")
    print(f"{'hops':>4} {'fault':<16} {'step':>7} {'mean ms':>8} {'max ms':>8} {'mean ms/hop':>12} "
          f"{'model ms/hop':>13}")
    for hops in (1, 2, 4):
        for name, faults, added in (("none", NO_FAULTS, 0.0), ("latency 50+-20ms", LATENCY_FAULT, 50_000.0)):
            for step in (STEP_US, 100):
                delays = latency_run(hops, faults, step)
                model = airtime_us(300) + BASE_LATENCY_US + added
                print(f"{hops:>4} {name:<16} {f'{step / 1e3:g} ms':>7} {statistics.fmean(delays) / 1e3:8.2f} "
                      f"{max(delays) / 1e3:8.2f} {statistics.fmean(delays) / hops / 1e3:12.2f} {model / 1e3:13.2f}")


# --- 3. the report's mesh experiment ------------------------------------------------------------

EXPERIMENT = CHAIN[:4]  # 4 nodes in a line, about 40 m apart: each hears only its neighbours
PAYLOAD = 289  # B: a mesh packet of 300 B on the air
OFFERED = (0.20, 0.25, 0.28, 0.30, 0.32, 0.34, 0.40, 0.50, 1.00)  # of the channel rate, at the source


def experiment_run(offered: float, seconds: float) -> dict:
    """The source (the homebase) sends PAYLOAD-byte frames to the far end at `offered` times the
    channel rate (1.0: its queue kept full); what the far end receives."""
    air = Air(EXPERIMENT, line(EXPERIMENT, 0.01))  # at the loss floor, as 40 m hops in a cave
    air.run_until(3_000_000)  # beacons: routes
    assert air.routed(), "the chain did not converge"
    src, far = air.nodes[HB], EXPERIMENT[-1]
    start, end = air.now, air.now + round(seconds * 1e6)
    period_us = (HEADER.size + PAYLOAD) * 8e6 / (offered * BANDWIDTH)
    pad = bytes(PAYLOAD - SEQ.size)
    offered_frames, next_send = 0, float(start)
    while air.now < end:
        while next_send <= air.now and src.tx.queued_bytes + HEADER.size + PAYLOAD <= src.tx.queue_limit_bytes:
            src.send(SEQ.pack(offered_frames) + pad, far, air.now)
            offered_frames += 1
            next_send += period_us
        if offered >= 1.0:
            next_send = air.now  # saturated: whenever the queue has room
        air.step()
    delivered = sum(1 for t, _ in air.inbox[far] if start <= t < end)
    return {"bps": 8 * PAYLOAD * delivered / seconds, "offered": offered_frames, "delivered": delivered,
            "relay_drops": [n.tx.dropped for n in air.relays]}


def experiment_table(seconds: float) -> None:
    print()
    print(f"3. the report's mesh experiment: {len(EXPERIMENT)} nodes in a line ({len(EXPERIMENT) - 1} hops), "
          f"each hearing its neighbours only, channel rate {BANDWIDTH / 1e6:g} Mbit/s (SIM_RADIO_BW), "
          f"1 % loss per hop, {PAYLOAD} B frames, {seconds:g} s of sim time")
    print(f"{'offered':>8} {'offered kbit/s':>14} {'far end kbit/s':>14} {'of channel':>10} {'delivered':>9} "
          f"{'relay drops':>11}")
    best = 0.0
    for offered in OFFERED:
        r = experiment_run(offered, seconds)
        best = max(best, r["bps"])
        label = "full" if offered >= 1.0 else f"{offered:.0%}"
        print(f"{label:>8} {8 * PAYLOAD * r['offered'] / seconds / 1e3:14.1f} {r['bps'] / 1e3:14.1f} "
              f"{r['bps'] / BANDWIDTH:10.1%} {r['delivered'] / max(r['offered'], 1):9.1%} "
              f"{'/'.join(map(str, r['relay_drops'])):>11}")
    print(f"  end to end at best: {best / 1e3:.0f} kbit/s (the report: about 700). The air is shared: a relay "
          "shares it with both its neighbours, so a frame costs its airtime three times over;")
    print("  a source that sends faster (full: its queue kept full) gets no more through: the relays keep "
          "their fair share of the air, and the first one drops the surplus.")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000, help="frames per timing repeat")
    parser.add_argument("--repeats", type=int, default=5, help="timing repeats (the median is shown)")
    parser.add_argument("--seconds", type=float, default=20.0, help="sim seconds of each mesh-experiment run")
    args = parser.parse_args()
    cpu_table(args.frames, args.repeats)
    latency_table()
    experiment_table(args.seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
