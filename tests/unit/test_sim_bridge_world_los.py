"""Line of sight in the pybullet world (terrain and cave block, vehicles do not), and the
propagation table built from it, through SS_RADIO_LINK frames and back."""

import math
import random

import pytest

from fsw.core.keys import HOMEBASE_SYSID
from fsw.core.mavlink import Codec, DatagramParser, mav
from fsw.core.params import ParamStore
from sim_bridge.params import ALL
from sim_bridge.radio_links import RadioLinks
from sim_bridge.radio_model import RadioModel, encode_link_frames, encode_links, node_shares
from sim_bridge.scene import build_scene
from sim_bridge.world import RAY_BATCH

HOMEBASE = (0.0, 0.0, 1.5)
INSIDE_UP = 1.5


@pytest.fixture(scope="module")
def defaults():
    return ParamStore(ALL)


@pytest.fixture(scope="module")
def scene(defaults):
    s = build_scene(defaults, 1.0 / defaults["SIM_RATE"])
    yield s
    s.world.close()


def test_clear_across_the_open_pad(scene):
    segments = [(HOMEBASE, (0.0, 5.0, 0.2)), (HOMEBASE, (7.0, 19.0, 0.2)), ((-20.0, 10.0, 0.2), (20.0, 10.0, 0.2))]
    assert scene.world.line_of_sight(segments) == [True, True, True]


def _random_segments(rng, n: int, radius: float, z: tuple[float, float]) -> list:
    def point():
        return (rng.uniform(-radius, radius), rng.uniform(-radius, radius), rng.uniform(*z))
    return [(point(), point()) for _ in range(n)]


@pytest.mark.parametrize("cave_east,cave_north", [(70.0, -60.0), (0.0, 10.0)], ids=["tube far", "tube over the pad"])
def test_what_is_clear_without_a_ray_is_what_a_ray_finds_clear(defaults, cave_east, cave_north):
    """Over the level disc no ray is cast; the answers are those of a ray for every segment:
    above the pad, over the hills, below ground, across the disc's edge and through the tube."""
    params = ParamStore(ALL)
    params.set("SIM_CAVE_E", cave_east)
    params.set("SIM_CAVE_N", cave_north)
    scene = build_scene(params, 1.0 / defaults["SIM_RATE"])
    try:
        rng = random.Random(3)
        segments = (_random_segments(rng, 400, 20.0, (0.01, 6.0)) + _random_segments(rng, 400, 40.0, (-0.5, 3.0))
                    + _random_segments(rng, 200, 120.0, (-1.0, 8.0)))
        terrain = scene.terrain

        def hugging(x: float, y: float) -> tuple[float, float, float]:  # just above the ground
            return x, y, terrain.height_at(x, y) + 0.01

        for _ in range(600):  # short segments on the hills' first slopes, beyond the level disc
            r, a, b = rng.uniform(28.0, 60.0), rng.uniform(0, 2 * math.pi), rng.uniform(0, 2 * math.pi)
            x, y = r * math.cos(a), r * math.sin(a)
            segments.append((hugging(x, y), hugging(x + 6 * math.cos(b), y + 6 * math.sin(b))))
        got, rays = scene.world.line_of_sight(segments), scene.world.ray_clear(segments)
        assert got == rays
        assert 0 < sum(got) < len(got)  # both answers occur
    finally:
        scene.world.close()


def test_cave_blocks_the_homebase_from_inside(scene):
    cave = scene.cave
    inside = [cave.world(along, 0.0, INSIDE_UP) for along in (150.0, 30.0, 2.0)]
    above_roof = cave.world(150.0, 0.0, cave.height + cave.wall + 2.0)
    in_front = cave.world(-5.0, 0.0, INSIDE_UP)
    assert scene.world.line_of_sight([(HOMEBASE, p) for p in inside + [above_roof, in_front]]) == [
        False, False, False, True, True]


def test_walls_and_roof_block_from_inside(scene):
    cave = scene.cave
    inside = cave.world(100.0, 0.0, INSIDE_UP)
    beside, above = cave.world(100.0, 10.0, INSIDE_UP), cave.world(100.0, 0.0, cave.height + 5.0)
    assert scene.world.line_of_sight([(inside, beside), (inside, above)]) == [False, False]


def test_clear_between_points_30_m_apart_inside(scene):
    cave = scene.cave
    a, b = cave.world(100.0, 0.0, INSIDE_UP), cave.world(130.0, 1.0, INSIDE_UP)
    low_a, low_b = cave.world(40.0, -2.0, 0.2), cave.world(70.0, 2.0, 0.2)  # resting on the floor
    assert scene.world.line_of_sight([(a, b), (low_a, low_b)]) == [True, True]


def test_vehicle_bodies_do_not_block(scene):
    world = scene.world
    start, end = (-10.0, -10.0, 1.0), (10.0, -10.0, 1.0)
    for centre in (start, (0.0, -10.0, 1.0), end):  # both ends and one in the middle
        world.add_box(1.1, (0.4, 0.4, 0.2), centre, 0.8)
    assert world.line_of_sight([(start, end), (end, start)]) == [True, True]


def test_batches_beyond_the_pybullet_limit_keep_their_order(scene):
    blocked = (HOMEBASE, scene.cave.world(150.0, 0.0, INSIDE_UP))
    clear = (HOMEBASE, (5.0, 5.0, 0.2))
    n = 2 * RAY_BATCH + 10
    segments = [blocked if i % 3 == 0 else clear for i in range(n)]
    assert scene.world.line_of_sight(segments) == [i % 3 != 0 for i in range(n)]
    assert scene.world.line_of_sight([]) == []


@pytest.fixture(scope="module")
def links(scene, defaults):
    return RadioLinks(scene.world, RadioModel(defaults), scene.cave, HOMEBASE, 0.1)


def chain_bodies(cave):
    """Cobot 1 on the pad, 2 in front of the entrance, 3-7 in the cave 40 m apart from 2 m in."""
    bodies = {1: (0.0, 5.0, 0.1), 2: cave.world(-6.0, 0.0, INSIDE_UP)}
    bodies.update({3 + i: cave.world(2.0 + 40.0 * i, 0.0, INSIDE_UP) for i in range(5)})
    return bodies


def test_table_of_a_comm_chain(links, scene):
    table = {(l.a, l.b): l for l in links.table(chain_bodies(scene.cave))}
    for a in (3, 4, 5, 6):  # neighbours in the chain hear each other, in a cave, at the floor loss
        hop = table[a, a + 1]
        assert hop.los and hop.environment == mav.SS_RADIO_ENV_CAVE
        assert hop.distance == pytest.approx(40.0) and hop.loss == pytest.approx(0.01)
    assert not any(HOMEBASE_SYSID in pair and min(pair) >= 3 for pair in table)  # in the cave: relays only
    assert (3, 5) not in table  # 80 m in a cave: out of range
    pad = table[1, HOMEBASE_SYSID]
    assert pad.los and pad.environment == mav.SS_RADIO_ENV_OPEN and pad.loss == pytest.approx(0.01)
    assert pad.distance == pytest.approx(((5.0**2) + (1.5 - 0.2) ** 2) ** 0.5)
    gate = table[2, HOMEBASE_SYSID]  # the Cobot in front of the entrance links the chain to the Home-base
    assert gate.los and gate.environment == mav.SS_RADIO_ENV_OPEN
    assert table[2, 3].los and table[2, 3].environment == mav.SS_RADIO_ENV_CAVE


def test_table_of_a_comm_chain_150_m_deep_on_three_relays(links, scene):
    """Stations as the integration test commands them (MAV_CMD_SS_COMM_CHAIN: 55 m apart from 15 m in
    front of the entrance, 1.75 m above a home on the pad): a line Home-base - 1 - 2 - 3 - 4."""
    bodies = {k: scene.cave.world(-15.0 + 55.0 * (k - 1), 0.0, 1.86) for k in range(1, 5)}
    table = {(l.a, l.b): l for l in links.table(bodies)}
    assert set(table) == {(1, HOMEBASE_SYSID), (1, 2), (2, 3), (3, 4)}
    assert all(l.los and l.loss == pytest.approx(0.01) and l.bandwidth == 2_200_000 for l in table.values())
    assert table[1, HOMEBASE_SYSID].environment == mav.SS_RADIO_ENV_OPEN
    assert scene.world.line_of_sight([(HOMEBASE, links.antennas(bodies)[4])]) == [False]


def test_table_round_trip_through_datagram_parser(links, scene):
    table = links.table(chain_bodies(scene.cave))
    codec = Codec(251, 0)
    parser = DatagramParser()
    msgs = parser.parse(encode_links(codec, 1_250_000, table))
    assert parser.dropped == 0 and len(msgs) == len(table) > 0
    for link, msg in zip(table, msgs):
        assert msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_RADIO_LINK
        assert msg.get_srcSystem() == 251
        assert msg.time_usec == 1_250_000
        assert (msg.node_a, msg.node_b, bool(msg.los), msg.environment, msg.bandwidth) == (
            link.a, link.b, link.los, link.environment, link.bandwidth)
        assert (msg.distance, msg.range, msg.loss) == pytest.approx((link.distance, link.range, link.loss), rel=1e-6)
    assert encode_links(codec, 0, []) == b""



def test_link_frames_are_the_bytes_the_dialect_writes(links, scene):
    table = links.table(chain_bodies(scene.cave))
    fast, reference = Codec(251, 0), Codec(251, 0)
    fast.mav.seq = reference.mav.seq = 250  # and the sequence wraps alike
    for link, frame in encode_link_frames(fast, 1_250_000, table):
        assert frame == reference.encode(reference.mav.ss_radio_link_encode(
            1_250_000, link.a, link.b, int(link.los), link.environment, link.distance, link.range, link.loss,
            link.bandwidth))

def test_each_node_gets_the_frames_that_name_it(links, scene):
    table = links.table(chain_bodies(scene.cave))
    frames = encode_link_frames(Codec(251, 0), 0, table)
    lonely = 99  # a node with no link still gets a (fresh, empty) table
    shares = node_shares(frames, [1, 2, 3, 4, HOMEBASE_SYSID, lonely])
    assert shares[lonely] == b""
    parser = DatagramParser()
    for node, share in shares.items():
        msgs = parser.parse(share)
        assert sorted((m.node_a, m.node_b) for m in msgs) == sorted(
            (l.a, l.b) for l in table if node in (l.a, l.b))
    assert parser.dropped == 0
    assert b"".join(frame for _, frame in frames) == encode_links(Codec(251, 0), 0, table)
