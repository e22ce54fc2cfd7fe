"""What the ground is, everywhere in the world: the sample sites a sampler's tip can read.

A declared model, not a map of Titan: the pad is compacted regolith; a lava tube's floor is
cryovolcanic deposit; beyond the pad the ground is patches about SITE_CELL_M across of tholin
sand (the most common: the haze's organics settle everywhere), water-ice bedrock, hydrocarbon
mud and cryolava, drawn from the terrain's seed so a world always has the same sites. A patch is
the value at its cell's corner nearest the point, so a site is a whole patch, and moving a few
metres inside one does not change what the sampler finds.
"""

from __future__ import annotations

import hashlib
import math

from fsw.core.mavlink import mav
from sim_bridge.cave import Cave
from sim_bridge.terrain import Terrain

SITE_CELL_M = 20.0
# the share of each kind of ground beyond the pad, in this order (cumulative thresholds below)
_KINDS = (
    (mav.SS_GROUND_THOLIN_SAND, 0.45),
    (mav.SS_GROUND_WATER_ICE, 0.25),
    (mav.SS_GROUND_HYDROCARBON_MUD, 0.20),
    (mav.SS_GROUND_CRYOLAVA, 0.10),
)


class GroundMap:
    def __init__(self, terrain: Terrain, cave: Cave | None, seed: int):
        self.terrain = terrain
        self.cave = cave
        self.seed = seed
        self.pad_half = terrain.flat_half_side()

    def kind_at(self, east: float, north: float) -> int:
        """The SS_GROUND at a point on the surface."""
        if abs(east) <= self.pad_half and abs(north) <= self.pad_half:
            return mav.SS_GROUND_PAD
        if self.cave is not None and self.cave.contains((east, north, 0.5)):
            return mav.SS_GROUND_CRYOLAVA
        cell = (round(east / SITE_CELL_M), round(north / SITE_CELL_M))
        u = _unit(f"{self.seed}:{cell[0]}:{cell[1]}")
        for kind, share in _KINDS:
            if u < share:
                return kind
            u -= share
        return _KINDS[0][0]

    def height_at(self, east: float, north: float) -> float:
        return self.terrain.height_at(east, north)


def _unit(text: str) -> float:
    """A stable number in [0, 1) from a text (the same on every machine and run)."""
    digest = hashlib.blake2b(text.encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big") / 2.0 ** 64


def tip_distance(up: float, ground_up: float, half_height: float) -> float:
    """From the stowed tube's tip (the docking face's centre, at the body's bottom) to the ground."""
    return max(0.0, up - half_height - ground_up) if math.isfinite(up) else math.inf
