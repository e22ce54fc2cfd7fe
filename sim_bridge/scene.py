"""The Titan scene the SIM_* parameters declare: terrain, the pybullet world, the lava tube, the
docking model of the Cobots' faces and the ground map.

The terrain grid grows beyond its default when the tube (plus a margin of ground) does not fit
on it, and stays flat (ground level) under the tube as on the pad. Growth costs start-up time:
about 0.8 s more for a 500 m grid than for the default 256 m one (pybullet's heightfield).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

from sim_bridge.cave import Cave
from sim_bridge.docking import Docking
from sim_bridge.ground_map import GroundMap
from sim_bridge.pem import PemSpec
from sim_bridge.terrain import DEFAULT_SIZE_M, Terrain
from sim_bridge.world import World

GROUND_MARGIN_M = 10.0  # ground beyond the tube's outermost corner


@dataclass(frozen=True)
class Scene:
    terrain: Terrain
    world: World
    cave: Cave | None
    docking: Docking  # the Cobots' docking faces in this world
    ground: GroundMap  # what the ground is where (the sampler's sites)


def terrain_size(cave: Cave | None) -> float:
    """Side of the square terrain grid: the default, or enough to hold the tube and a margin."""
    if cave is None:
        return DEFAULT_SIZE_M
    return max(DEFAULT_SIZE_M, 2.0 * math.ceil(cave.extent() + GROUND_MARGIN_M))


def rolling_resistance(params: Mapping[str, float], terrain: Terrain) -> Callable[[tuple[float, float, float]], float]:
    """The ground's C_rr at a position (ENU): the pad's within its flat square, the hills' beyond."""
    half, pad, hills = terrain.flat_half_side(), params["SIM_CRR_PAD"], params["SIM_CRR_HILLS"]
    return lambda p: pad if abs(p[0]) <= half and abs(p[1]) <= half else hills


def build_scene(params: Mapping[str, float], dt: float) -> Scene:
    cave = Cave.from_params(params)
    flat = [cave.footprint_distance] if cave is not None else []
    terrain = Terrain(size_m=terrain_size(cave), amplitude_m=params["SIM_TERR_AMP"],
                      pad_radius_m=params["SIM_TERR_PAD"], seed=int(params["SIM_SEED"]), flat=flat)
    world = World(dt, params["SIM_GRAVITY"], terrain)
    if cave is not None:
        world.add_tunnel(cave)
    docking = Docking(world, PemSpec(), params["SIM_SIZE_Z"] / 2, dt, rolling_resistance(params, terrain),
                      params["SIM_SIZE_Y"] / 2)
    return Scene(terrain, world, cave, docking, GroundMap(terrain, cave, int(params["SIM_SEED"])))
