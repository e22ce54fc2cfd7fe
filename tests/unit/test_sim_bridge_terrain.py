"""Terrain: flat pad around the origin, smooth seeded hills beyond."""

import math

import numpy as np
import pytest

from sim_bridge.terrain import Terrain


@pytest.fixture(scope="module")
def terrain():
    return Terrain()


def test_grid_shape(terrain):
    assert terrain.heights.shape == (257, 257)
    assert terrain.half == 128.0


def test_flat_pad(terrain):
    assert terrain.height_at(0.0, 0.0) == 0.0
    for r in (1.0, 10.0, 20.0, 29.0):
        for a in np.linspace(0, 2 * math.pi, 17):
            assert terrain.height_at(r * math.cos(a), r * math.sin(a)) == pytest.approx(0.0, abs=1e-12)


def test_hills_beyond_pad(terrain):
    h = terrain.heights
    assert np.abs(h).max() > 0.3
    assert np.abs(h).max() < 0.6 * math.sqrt(6) + 1e-9  # six sines of amplitude 0.6 / sqrt(6)


def test_hills_are_smooth(terrain):
    h = terrain.heights
    slope = max(np.abs(np.diff(h, axis=0)).max(), np.abs(np.diff(h, axis=1)).max()) / terrain.resolution
    assert slope < math.tan(math.radians(6))
    # second differences small too: no steps or spikes
    assert np.abs(np.diff(h, 2, axis=0)).max() < 0.01
    assert np.abs(np.diff(h, 2, axis=1)).max() < 0.01


def test_bilinear_matches_grid_and_interpolates(terrain):
    h = terrain.heights
    for i, j in ((0, 0), (200, 30), (256, 256), (10, 250)):
        x, y = -128.0 + i, -128.0 + j
        assert terrain.height_at(x, y) == pytest.approx(h[j, i])  # heights[row=y][col=x]
    x, y = -128.0 + 200.5, -128.0 + 30.0
    assert terrain.height_at(x, y) == pytest.approx((h[30, 200] + h[30, 201]) / 2)


def test_outside_map_continues_edge(terrain):
    assert terrain.height_at(1000.0, 5.0) == pytest.approx(terrain.height_at(128.0, 5.0))
    assert terrain.height_at(-1000.0, -1000.0) == pytest.approx(terrain.heights[0, 0])


def test_seeded():
    a, b, c = Terrain(seed=1), Terrain(seed=1), Terrain(seed=2)
    assert np.array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, c.heights)


def test_parameters():
    t = Terrain(size_m=64.0, resolution_m=0.5, amplitude_m=0.0, pad_radius_m=5.0)
    assert t.n == 129
    assert np.all(t.heights == 0.0)
    t = Terrain(size_m=200.0, pad_radius_m=80.0)
    assert t.height_at(60.0, 50.0) == 0.0  # r = 78 < 80


def test_flat_half_side_is_the_largest_level_square_around_the_origin(terrain):
    s = terrain.flat_half_side()
    c, k = terrain.n // 2, int(s / terrain.resolution)
    assert s == 21.0  # the largest grid square inside the 30 m pad's level disc
    assert not terrain.heights[c - k:c + k + 1, c - k:c + k + 1].any()
    assert terrain.heights[c - k - 1:c + k + 2, c - k - 1:c + k + 2].any()
    assert Terrain(amplitude_m=0.0).flat_half_side() == 128.0


def test_level_radius_leaves_only_level_cells_under_its_disc(terrain):
    r = terrain.level_radius()
    axis = np.linspace(-terrain.half, terrain.half, terrain.n)
    x, y = np.meshgrid(axis, axis, indexing="xy")
    distance = np.hypot(x, y)
    reach = r + terrain.resolution * math.sqrt(2)  # the farthest corner of a cell the disc touches
    assert not terrain.heights[distance <= reach].any()
    assert terrain.heights[distance <= reach + terrain.resolution].any()  # and no more than that
    assert 25.0 < r < 30.0  # inside the 30 m pad
    assert Terrain(amplitude_m=0.0).level_radius() == math.inf
