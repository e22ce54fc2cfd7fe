"""Radio propagation between radio nodes: pure rules on positions, line of sight and caves.

For a pair at distance d:

    range     = R_env * (1 if line of sight else SIM_RADIO_NLOS_F)
                R_env = SIM_RADIO_R_CAVE if either end is in a cave, else SIM_RADIO_R_OPEN
    edge      = smoothstep((d / range - SIM_RADIO_KNEE) / (1 - SIM_RADIO_KNEE)), 0 up to the knee, 1 at range
    loss      = SIM_RADIO_LOSS0 + (1 - SIM_RADIO_LOSS0) * edge
    bandwidth = SIM_RADIO_BW * (1 - (1 - SIM_RADIO_BWEDGE) * edge)

and a pair at d >= range is not in the table. Sources (sim_bridge/params.py, RADIO): bandwidth
and cave range from the report's mesh experiment (4 nodes about 40 m apart, about 700 kbit/s;
an 80 m cave range puts 40 m hops well below the 70 % knee, at the floor loss, and keeps there
the 55 m hops of a comm chain reaching 150 m deep on three relays); the open range, the
NLOS factor, the knee and the loss floor are assumptions where the report gives no number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations
from typing import Iterable, Mapping

from fsw.core.mavlink import Codec, mav
from fsw.core.radio import RADIO_LINK


Vec = tuple[float, float, float]
Pair = tuple[int, int]


@dataclass(frozen=True)
class Link:
    """What the physics allows between radio nodes a < b (one SSRADIO_LINK frame)."""

    a: int
    b: int
    los: bool
    environment: int  # SS_RADIO_ENV
    distance: float
    range: float
    loss: float
    bandwidth: int

    def __init__(self, a: int, b: int, los: bool, environment: int, distance: float, range: float, loss: float,
                 bandwidth: int) -> None:
        # spelt out: compiled with mypyc, the __init__ a dataclass generates runs interpreted, and
        # a table is every pair of nodes (1176 links at 48 Cobots)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "los", los)
        object.__setattr__(self, "environment", environment)
        object.__setattr__(self, "distance", distance)
        object.__setattr__(self, "range", range)
        object.__setattr__(self, "loss", loss)
        object.__setattr__(self, "bandwidth", bandwidth)


def pairs(nodes: Iterable[int]) -> list[Pair]:
    """Every unordered pair (a, b), a < b, in a stable order."""
    return list(combinations(sorted(nodes), 2))


def _smoothstep(t: float) -> float:
    t = min(max(t, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


class RadioModel:
    def __init__(self, params: Mapping[str, float]):
        self.range_open = params["SIM_RADIO_R_OPEN"]
        self.range_cave = params["SIM_RADIO_R_CAVE"]
        self.nlos_factor = params["SIM_RADIO_NLOS_F"]
        self.knee = params["SIM_RADIO_KNEE"]
        self.loss_floor = params["SIM_RADIO_LOSS0"]
        self.bandwidth = int(params["SIM_RADIO_BW"])
        self.bandwidth_at_edge = params["SIM_RADIO_BWEDGE"]

    def range_for(self, environment: int, los: bool) -> float:
        base = self.range_cave if environment == mav.SS_RADIO_ENV_CAVE else self.range_open
        return base if los else base * self.nlos_factor

    def edge(self, distance: float, link_range: float) -> float:
        """0 well inside range, rising smoothly (C1) past the knee to 1 at the range."""
        return _smoothstep((distance / link_range - self.knee) / (1.0 - self.knee))

    def link(self, a: int, b: int, distance: float, los: bool, in_cave: bool) -> Link | None:
        """The link of one pair, or None when the ends are out of range of each other."""
        environment = mav.SS_RADIO_ENV_CAVE if in_cave else mav.SS_RADIO_ENV_OPEN
        link_range = self.range_for(environment, los)
        if distance >= link_range:
            return None
        edge = self.edge(distance, link_range)
        loss = self.loss_floor + (1.0 - self.loss_floor) * edge
        bandwidth = round(self.bandwidth * (1.0 - (1.0 - self.bandwidth_at_edge) * edge))
        return Link(a, b, los, environment, distance, link_range, loss, bandwidth)

    def links(self, nodes: Mapping[int, Vec], los: Mapping[Pair, bool], in_cave: Mapping[int, bool]) -> list[Link]:
        """The table: every pair (a < b) of nodes within range, with `los` keyed by such pairs."""
        table = []
        for a, b in pairs(nodes):
            link = self.link(a, b, math.dist(nodes[a], nodes[b]), los[a, b], in_cave[a] or in_cave[b])
            if link is not None:
                table.append(link)
        return table


def encode_link_frames(codec: Codec, time_usec: int, links: Iterable[Link]) -> list[tuple[Link, bytes]]:
    """Each link with its SSRADIO_LINK frame at `time_usec`, encoded once for every datagram it is
    in, packed straight from the wire order (the dialect's message objects cost 6.5 us a frame)."""
    pack = RADIO_LINK.struct.pack
    return [(link, codec.wire_frame(RADIO_LINK, pack(time_usec, link.distance, link.range, link.loss, link.bandwidth,
                                                       link.a, link.b, int(link.los), link.environment)))
            for link in links]


def encode_links(codec: Codec, time_usec: int, links: Iterable[Link]) -> bytes:
    """One datagram of SSRADIO_LINK frames: the table of sim/links at `time_usec`."""
    return b"".join(frame for _, frame in encode_link_frames(codec, time_usec, links))


def node_shares(frames: Iterable[tuple[Link, bytes]], nodes: Iterable[int]) -> dict[int, bytes]:
    """The datagram of `sim/links/<node>` for each node: the frames of the links that name it, all its
    radio needs (b"" for none: that node hears nobody). Every radio parsing the whole table would
    cost the swarm N^3 parses per table; its own share costs N^2."""
    shares: dict[int, list[bytes]] = {node: [] for node in nodes}
    for link, frame in frames:
        for node in (link.a, link.b):
            shares.setdefault(node, []).append(frame)
    return {node: b"".join(share) for node, share in shares.items()}
