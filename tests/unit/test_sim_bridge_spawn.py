"""Where the simulator spawns Cobots: rows on the pad's flat box, clear of the Home-base and of each other."""

import itertools
import math

from fsw.core.keys import MAX_COBOT_ID
from sim_bridge.airframe import Airframe
from sim_bridge.bridge import spawn_point
from sim_bridge.scene import build_scene


def test_the_first_rows_run_north_from_5_m():
    assert spawn_point(1) == (-7.0, 5.0)
    assert spawn_point(8) == (7.0, 5.0)
    assert spawn_point(9) == (-7.0, 7.0)
    assert spawn_point(64) == (7.0, 19.0)


def test_the_next_rows_run_south_then_north_again():
    assert spawn_point(65) == (-7.0, -5.0)
    assert spawn_point(128) == (7.0, -19.0)
    assert spawn_point(129) == (-7.0, 21.0)


def test_128_cobots_rest_on_the_pads_box(sim_params):
    """Their whole footprint on the flat square that the world builds as a box, none on a heightfield."""
    scene = build_scene(sim_params, 1 / sim_params["SIM_RATE"])
    try:
        half = scene.terrain.flat_half_side()
        reach = math.hypot(*Airframe.from_params(sim_params).size[:2]) / 2
        for sysid in range(1, 129):
            east, north = spawn_point(sysid)
            assert abs(east) + reach < half and abs(north) + reach < half, sysid
    finally:
        scene.world.close()


def test_every_spawn_point_is_its_own_and_clear_of_the_home_base():
    points = [spawn_point(sysid) for sysid in range(1, MAX_COBOT_ID + 1)]
    for a, b in itertools.combinations(points, 2):
        assert math.dist(a, b) >= 2.0
    assert all(abs(north) >= 5.0 for _, north in points)
