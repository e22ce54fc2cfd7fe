"""What the ground is where: the pad, the lava tube's floor, the seeded patches of the four kinds
of ground beyond, their shares, and the sampler tip's distance to the ground."""

import math
from collections import Counter

import pytest

from fsw.core.mavlink import mav
from fsw.core.params import ParamStore
from sim_bridge.cave import Cave
from sim_bridge.ground_map import SITE_CELL_M, GroundMap, tip_distance
from sim_bridge.params import ALL
from sim_bridge.terrain import Terrain

SHARES = {
    mav.SS_GROUND_THOLIN_SAND: 0.45,
    mav.SS_GROUND_WATER_ICE: 0.25,
    mav.SS_GROUND_HYDROCARBON_MUD: 0.20,
    mav.SS_GROUND_CRYOLAVA: 0.10,
}


@pytest.fixture(scope="module")
def terrain():
    return Terrain(size_m=256.0, amplitude_m=0.6, pad_radius_m=30.0, seed=1)


def far_cells(n: int = 150):
    """Cell indices well beyond the pad (and beyond any terrain: the map does not end with it)."""
    return [(i, j) for i in range(3, 3 + n) for j in range(-n // 2, n - n // 2)]


def test_the_pad_is_pad(terrain):
    g = GroundMap(terrain, None, 1)
    half = g.pad_half
    assert half == terrain.flat_half_side() > 0.0
    for east, north in ((0.0, 0.0), (1.13, 1.13), (half, half), (-half, 0.0), (0.0, -half), (half * 0.5, -half)):
        assert g.kind_at(east, north) == mav.SS_GROUND_PAD
    assert g.kind_at(half + 0.5, 0.0) != mav.SS_GROUND_PAD
    assert g.kind_at(0.0, -half - 0.5) != mav.SS_GROUND_PAD


def test_the_same_point_always_reads_the_same_ground(terrain):
    a, b = GroundMap(terrain, None, 42), GroundMap(terrain, None, 42)
    points = [(37.3, -81.2), (150.0, 150.0), (-412.9, 3.3), (1e4, -2e4)]
    first = [a.kind_at(e, n) for e, n in points]
    assert [a.kind_at(e, n) for e, n in points] == first
    assert [b.kind_at(e, n) for e, n in points] == first  # another map of the same seed
    assert all(k in SHARES for k in first)


@pytest.mark.parametrize("cell", [(3, 0), (-4, 7), (11, -9), (2, 2)])
def test_a_whole_cell_is_one_kind_of_ground(terrain, cell):
    g = GroundMap(terrain, None, 5)
    ce, cn = cell[0] * SITE_CELL_M, cell[1] * SITE_CELL_M
    inside = 0.499 * SITE_CELL_M
    kinds = {g.kind_at(ce + inside * u / 4, cn + inside * v / 4) for u in range(-4, 5) for v in range(-4, 5)}
    assert len(kinds) == 1 and kinds.pop() in SHARES


def test_the_patches_differ_from_cell_to_cell(terrain):
    g = GroundMap(terrain, None, 5)
    kinds = {g.kind_at(i * SITE_CELL_M, j * SITE_CELL_M) for i, j in far_cells(10)}
    assert kinds == set(SHARES)


def test_the_shares_of_the_kinds_are_the_declared_ones(terrain):
    g = GroundMap(terrain, None, 1)
    cells = far_cells()
    counts = Counter(g.kind_at(i * SITE_CELL_M, j * SITE_CELL_M) for i, j in cells)
    assert set(counts) == set(SHARES)
    for kind, share in SHARES.items():
        assert counts[kind] / len(cells) == pytest.approx(share, abs=0.02)  # about 8 sigma of 22 500 cells


def test_two_seeds_draw_different_sites(terrain):
    one, two = GroundMap(terrain, None, 1), GroundMap(terrain, None, 2)
    cells = far_cells(20)
    a = [one.kind_at(i * SITE_CELL_M, j * SITE_CELL_M) for i, j in cells]
    b = [two.kind_at(i * SITE_CELL_M, j * SITE_CELL_M) for i, j in cells]
    assert a != b
    assert sum(x != y for x, y in zip(a, b)) > len(cells) / 4
    assert one.kind_at(0.0, 0.0) == two.kind_at(0.0, 0.0) == mav.SS_GROUND_PAD  # the pad is the pad whatever the seed


def test_the_lava_tubes_floor_is_cryolava(terrain):
    cave = Cave.from_params(ParamStore(ALL))
    assert cave is not None
    g, bare = GroundMap(terrain, cave, 1), GroundMap(terrain, None, 1)
    for along in (1.0, cave.length / 2, cave.length - 1.0):
        e, n, _ = cave.world(along)
        assert g.kind_at(e, n) == mav.SS_GROUND_CRYOLAVA
    # outside the tube the same patches as without one
    points = [(i * SITE_CELL_M, j * SITE_CELL_M) for i, j in far_cells(30)]
    outside = [p for p in points if not cave.contains((p[0], p[1], 0.5))]
    assert len(outside) > len(points) / 2
    assert [g.kind_at(e, n) for e, n in outside] == [bare.kind_at(e, n) for e, n in outside]


def test_heights_are_the_terrains(terrain):
    g = GroundMap(terrain, None, 1)
    for e, n in ((0.0, 0.0), (60.0, -70.0), (110.0, 90.0)):
        assert g.height_at(e, n) == terrain.height_at(e, n)


def test_the_tips_distance_to_the_ground():
    half = 0.1
    assert tip_distance(1.35, 0.2, half) == pytest.approx(1.05)
    assert tip_distance(0.3 + half, 0.3, half) == pytest.approx(0.0, abs=1e-12)  # resting on the ground
    assert tip_distance(0.25, 0.3, half) == 0.0  # never negative (sunk in a contact)
    assert tip_distance(half + 0.012, 0.0, half) == pytest.approx(0.012)
    assert tip_distance(math.inf, 0.0, half) == math.inf
    assert tip_distance(math.nan, 0.0, half) == math.inf
