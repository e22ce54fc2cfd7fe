"""The terrain in the pybullet world: a box for the flat pad and heightfield tiles around it make
the surface the terrain's grid describes, and a Cobot resting on the pad stays where it landed."""

import random

import pybullet
import pytest

from sim_bridge.terrain import Terrain
from sim_bridge.world import World

GRAVITY = 1.352


def _surface(world: World, points: list[tuple[float, float]]) -> list[float | None]:
    """The height where a vertical ray first meets the ground at each (east, north), None if none."""
    out: list[float | None] = []
    for i in range(0, len(points), 1000):
        chunk = points[i:i + 1000]
        hits = pybullet.rayTestBatch([(x, y, 50.0) for x, y in chunk], [(x, y, -50.0) for x, y in chunk],
                                     physicsClientId=world._client)
        out.extend(None if hit[0] == -1 else hit[3][2] for hit in hits)
    return out


@pytest.mark.parametrize("terrain", [Terrain(), Terrain(pad_radius_m=5.0), Terrain(size_m=64.0, resolution_m=0.5)],
                         ids=["default", "small pad", "fine grid"])
def test_the_worlds_ground_is_the_terrains_surface(terrain):
    world = World(0.004, GRAVITY, terrain)
    try:
        rng = random.Random(7)
        edge = terrain.half - 1e-3
        points = [(rng.uniform(-edge, edge), rng.uniform(-edge, edge)) for _ in range(3000)]
        points += [(terrain.flat_half_side() + d, y) for d in (-0.01, 0.0, 0.01) for y in (-3.0, 0.0, 7.5)]  # seams
        for (x, y), z in zip(points, _surface(world, points)):
            assert z is not None, f"no ground at {x:.2f}, {y:.2f}"
            # a heightfield cell is two triangles, the terrain's own height is bilinear in the cell
            assert z == pytest.approx(terrain.height_at(x, y), abs=0.011 * terrain.resolution)
    finally:
        world.close()


def test_the_flat_pad_is_one_box_and_the_hills_four_heightfield_tiles_around_it():
    terrain = Terrain()
    world = World(0.004, GRAVITY, terrain)
    try:
        c = world._client
        pad, *tiles = world.ground
        shape = pybullet.getCollisionShapeData(pad, -1, physicsClientId=c)[0]
        assert shape[2] == pybullet.GEOM_BOX and shape[3] == pytest.approx((42.0, 42.0, 2.0))
        assert len(tiles) == 4
        side = 2 * terrain.half
        areas = []
        for tile in tiles:
            (x0, y0, _), (x1, y1, _) = pybullet.getAABB(tile, physicsClientId=c)
            assert -terrain.half - 0.1 < x0 < x1 < terrain.half + 0.1 and -terrain.half - 0.1 < y0 < y1 < terrain.half + 0.1
            areas.append((x1 - x0) * (y1 - y0))
        assert sum(areas) == pytest.approx(side * side - 42.0 * 42.0, rel=0.01)
    finally:
        world.close()
    world = World(0.004, GRAVITY, Terrain(amplitude_m=0.0))
    try:
        assert len(world.ground) == 1  # no hills: all of it is the box
    finally:
        world.close()


def test_a_body_resting_on_the_pad_stays_at_ground_level():
    world = World(0.004, GRAVITY, Terrain())
    try:
        body = world.add_box(0.25, (0.4, 0.4, 0.1), (3.0, 5.0, 0.2), 0.8)
        for _ in range(500):
            world.step()
        (x, y, z), _, vel, _ = world.state(body)
        assert (x, y) == pytest.approx((3.0, 5.0), abs=1e-3)
        assert z == pytest.approx(0.05, abs=2e-3)
        assert max(map(abs, vel)) < 1e-3
    finally:
        world.close()
