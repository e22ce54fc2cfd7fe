"""The lava tube's geometry: frame, interior, boxes, and its placement in the default world."""

import math

import numpy as np
import pytest

from sim_bridge.bridge import spawn_point
from sim_bridge.cave import Cave
from sim_bridge.scene import terrain_size
from sim_bridge.terrain import Terrain


@pytest.fixture
def cave(sim_params):
    return Cave.from_params(sim_params)


def in_box(box, point):
    """Whether a world point lies inside a (yawed) box."""
    de, dn, du = (p - c for p, c in zip(point, box.centre))
    along = de * math.cos(box.yaw) + dn * math.sin(box.yaw)
    across = -de * math.sin(box.yaw) + dn * math.cos(box.yaw)
    return all(abs(v) <= s / 2 for v, s in zip((along, across, du), box.size))


def test_defaults_make_a_long_tube(cave):
    assert cave.length >= 170.0
    assert 4.0 <= cave.width <= 6.0
    assert 3.0 <= cave.height <= 4.0


def test_disabled_by_parameter(sim_params):
    sim_params.set("SIM_CAVE_EN", 0)
    assert Cave.from_params(sim_params) is None


@pytest.mark.parametrize("heading", [0.0, 30.0, 90.0, 200.0])
def test_local_and_world_invert(heading):
    c = Cave(10.0, -5.0, 100.0, 5.0, 3.5, heading)
    e, n, u = c.world(42.0, -1.5, 2.0)
    assert c.local(e, n) == pytest.approx((42.0, -1.5))
    assert u == 2.0
    assert c.world(0.0) == (10.0, -5.0, 0.0)


def test_heading_is_clockwise_from_north_and_across_to_the_left():
    north = Cave(0.0, 0.0, 100.0, 5.0, 3.5, 0.0)
    assert north.world(10.0, 2.0) == pytest.approx((-2.0, 10.0, 0.0))
    east = Cave(0.0, 0.0, 100.0, 5.0, 3.5, 90.0)
    assert east.world(10.0, 2.0) == pytest.approx((10.0, 2.0, 0.0))


@pytest.mark.parametrize("heading", [90.0, 30.0])
def test_contains_only_the_interior(heading):
    c = Cave(10.0, -5.0, 100.0, 5.0, 3.5, heading)
    assert c.contains(c.world(0.5, 0.0, 1.0))
    assert c.contains(c.world(99.0, 2.4, 3.4))
    assert not c.contains(c.world(-0.5, 0.0, 1.0))  # in front of the entrance
    assert not c.contains(c.world(100.5, 0.0, 1.0))  # in the far end
    assert not c.contains(c.world(50.0, 2.6, 1.0))  # in a wall
    assert not c.contains(c.world(50.0, 0.0, 3.6))  # in or above the roof
    assert not c.contains(c.world(50.0, 0.0, -0.1))  # below the floor


@pytest.mark.parametrize("heading", [90.0, 30.0])
def test_boxes_enclose_the_interior_but_the_entrance(heading):
    c = Cave(10.0, -5.0, 100.0, 5.0, 3.5, heading)
    boxes = c.boxes()
    assert len(boxes) == 5  # floor, two walls, roof, far end
    solid = lambda *local: any(in_box(b, c.world(*local)) for b in boxes)  # noqa: E731
    for along in (1.0, 50.0, 99.0):
        assert not solid(along, 0.0, 1.5)
        assert not solid(along, 2.4, 0.1)
        assert solid(along, 3.0, 1.5) and solid(along, -3.0, 1.5)  # walls
        assert solid(along, 0.0, 4.0)  # roof
        assert solid(along, 0.0, -0.5)  # floor, its top at ground level
    assert solid(100.5, 0.0, 1.5)  # closed far end
    assert not solid(-0.1, 0.0, 1.5)  # the entrance is open
    assert not solid(50.0, 0.0, 0.01) and solid(50.0, 0.0, -0.01)


def test_footprint_distance_and_extent():
    c = Cave(40.0, -30.0, 180.0, 5.0, 3.5, 90.0)
    assert c.footprint_distance(100.0, -30.0) == 0.0
    assert c.footprint_distance(100.0, -20.0) == pytest.approx(10.0 - 3.5)
    assert c.footprint_distance(30.0, -30.0) == pytest.approx(10.0)
    grid = c.footprint_distance(np.array([100.0, 231.0]), np.array([-30.0, -30.0]))
    assert grid == pytest.approx([0.0, 10.0])
    assert c.extent() == pytest.approx(221.0)


def test_clear_of_the_pad_and_the_spawn_rows(cave, sim_params):
    assert cave.footprint_distance(0.0, 0.0) > sim_params["SIM_TERR_PAD"] + 10.0
    for sysid in range(1, 200):
        east, north = spawn_point(sysid)
        assert cave.footprint_distance(east, north) > 20.0


@pytest.mark.parametrize("along", [30.0, 90.0, 179.0])
@pytest.mark.parametrize("across", [-2.5, 0.0, 2.5])
def test_a_wall_stands_between_the_homebase_and_points_30_m_in(cave, along, across):
    """The segment from the Home-base crosses the outer face of a wall within the wall's length."""
    a0, c0 = cave.local(0.0, 0.0)
    face = math.copysign(cave.width / 2 + cave.wall, c0)
    t = (face - c0) / (across - c0)
    assert 0.0 < t < 1.0
    assert 0.0 <= a0 + t * (along - a0) <= cave.length + cave.wall


def test_terrain_holds_the_cave_and_is_flat_under_it(cave, sim_params):
    terrain = Terrain(size_m=terrain_size(cave), amplitude_m=sim_params["SIM_TERR_AMP"],
                      flat=[cave.footprint_distance])
    assert terrain.half >= cave.extent()
    for along in range(0, int(cave.length) + 2, 5):
        for across in (-3.5, 0.0, 3.5):
            e, n, _ = cave.world(float(along), across)
            assert terrain.height_at(e, n) == pytest.approx(0.0, abs=1e-12)
    for r, a in ((0.0, 0.0), (15.0, 1.0), (29.0, 2.5), (29.0, 5.0)):
        assert terrain.height_at(r * math.cos(a), r * math.sin(a)) == pytest.approx(0.0, abs=1e-12)  # the pad
    h = terrain.heights
    assert np.abs(h).max() > 0.3  # hills elsewhere, as gentle as without the cave
    slope = max(np.abs(np.diff(h, axis=0)).max(), np.abs(np.diff(h, axis=1)).max()) / terrain.resolution
    assert slope < math.tan(math.radians(6))


def test_terrain_grows_only_for_a_cave_off_the_default_grid(cave):
    assert terrain_size(None) == 256.0
    assert terrain_size(cave) == 256.0
    far = Cave(40.0, -30.0, 180.0, 5.0, 3.5, 90.0)  # reaches 221 m east
    assert terrain_size(far) == 2 * (221.0 + 10.0)
