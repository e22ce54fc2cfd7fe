"""The propagation table from the world: antenna points, one line-of-sight batch, the model.

A Cobot's antenna sits `antenna_up` above its body centre (on top of the body, whatever its
attitude); the Home-base's is a fixed point on its mast. The radio node of Cobot K is K, the
Home-base's is HOMEBASE_SYSID.
"""

from __future__ import annotations

from typing import Mapping

from fsw.core.keys import HOMEBASE_SYSID
from sim_bridge.cave import Cave
from sim_bridge.radio_model import Link, RadioModel, Vec, pairs
from sim_bridge.world import World


class RadioLinks:
    def __init__(self, world: World, model: RadioModel, cave: Cave | None, homebase_antenna: Vec, antenna_up: float):
        self.world = world
        self.model = model
        self.cave = cave
        self.homebase_antenna = homebase_antenna
        self.antenna_up = antenna_up

    def antennas(self, bodies: Mapping[int, Vec]) -> dict[int, Vec]:
        """Antenna point of every radio node, from the Cobots' body centres (ENU)."""
        nodes = {sysid: (e, n, u + self.antenna_up) for sysid, (e, n, u) in bodies.items()}
        nodes[HOMEBASE_SYSID] = self.homebase_antenna
        return nodes

    def table(self, bodies: Mapping[int, Vec]) -> list[Link]:
        """The links between the Home-base and Cobots at these body centres."""
        nodes = self.antennas(bodies)
        keys = pairs(nodes)
        clear = self.world.line_of_sight([(nodes[a], nodes[b]) for a, b in keys])
        in_cave = {node: self.cave is not None and self.cave.contains(point) for node, point in nodes.items()}
        return self.model.links(nodes, dict(zip(keys, clear)), in_cave)
