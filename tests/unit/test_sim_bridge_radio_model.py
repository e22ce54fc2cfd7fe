"""Radio propagation rules: range by environment and line of sight, loss and bandwidth to the edge."""

import math

import pytest

from fsw.core.keys import HOMEBASE_SYSID
from fsw.core.mavlink import mav
from sim_bridge.radio_model import RadioModel, pairs

OPEN, CAVE = mav.SS_RADIO_ENV_OPEN, mav.SS_RADIO_ENV_CAVE


@pytest.fixture
def model(sim_params):
    return RadioModel(sim_params)


def table(model, positions, los=True, in_cave=()):
    """Links for nodes at these positions, every pair with the same line of sight."""
    keys = pairs(positions)
    return model.links(positions, {k: los for k in keys}, {n: n in in_cave for n in positions})


def test_defaults_follow_the_mesh_experiment(model):
    # 4 nodes about 40 m apart at about 700 kbit/s end to end: a 40 m hop in a cave sits at the floor
    # loss, and so do the 55 m hops of a comm chain reaching 150 m deep on three relays; over three
    # hops of shared air a 2.2 Mbit/s channel carries the 700 kbit/s (bench/radio_mesh.py, table 3).
    for hop in (40.0, 55.0):
        link = model.link(1, 2, hop, True, True)
        assert link.bandwidth == 2_200_000
        assert link.loss == pytest.approx(0.01)
    assert model.link(1, 2, 80.0, True, True) is None  # two 40 m hops: out of range
    assert model.range_open > model.range_cave


def test_in_range_and_out_of_range(model):
    r = model.range_open
    assert model.link(1, 2, r - 0.01, True, False) is not None
    assert model.link(1, 2, r, True, False) is None
    assert model.link(1, 2, r + 50.0, True, False) is None


def test_cave_range_is_shorter(model):
    assert model.range_for(CAVE, True) < model.range_for(OPEN, True)
    d = (model.range_cave + model.range_open) / 2
    assert model.link(1, 2, d, True, False).environment == OPEN
    assert model.link(1, 2, d, True, True) is None


def test_nlos_factor_shrinks_the_range(model, sim_params):
    f = sim_params["SIM_RADIO_NLOS_F"]
    assert model.range_for(OPEN, False) == pytest.approx(f * model.range_open)
    assert model.range_for(CAVE, False) == pytest.approx(f * model.range_cave)
    d = model.range_open * (f + 1) / 2  # beyond the NLOS range, inside the LOS one
    assert model.link(1, 2, d, False, False) is None
    assert not model.link(1, 2, 1.0, False, False).los
    assert model.link(1, 2, d, True, False).los


@pytest.mark.parametrize("in_cave, los", [(False, True), (True, True), (False, False), (True, False)])
def test_loss_floor_then_smooth_and_monotone_to_one(model, in_cave, los):
    r = model.range_for(CAVE if in_cave else OPEN, los)
    distances = [r * i / 1000 for i in range(1000)]
    losses = [model.link(1, 2, d, los, in_cave).loss for d in distances]
    assert all(0.0 <= x <= 1.0 for x in losses)
    assert all(b >= a for a, b in zip(losses, losses[1:]))
    knee = 700  # SIM_RADIO_KNEE 0.7
    assert all(x == pytest.approx(0.01) for x in losses[:knee + 1])
    assert losses[knee + 1] > losses[knee]
    assert losses[-1] > 0.99
    steps = [b - a for a, b in zip(losses, losses[1:])]
    assert max(steps) <= 1.5 / 300  # no jump: a smoothstep rises at most 1.5 per unit, 1/300 a step
    assert steps[knee] < 1e-4 and steps[-1] < 1e-4  # flat where it meets the floor and the edge


def test_bandwidth_degrades_toward_the_edge(model, sim_params):
    r = model.range_open
    near, knee, edge = (model.link(1, 2, d, True, False).bandwidth for d in (1.0, 0.7 * r, r - 1e-6))
    assert near == knee == sim_params["SIM_RADIO_BW"]
    assert edge == pytest.approx(sim_params["SIM_RADIO_BWEDGE"] * near, rel=1e-3)
    mid = model.link(1, 2, 0.85 * r, True, False).bandwidth
    assert edge < mid < near
    assert isinstance(mid, int)


def test_pairs_are_unordered_a_below_b_and_complete():
    assert pairs([HOMEBASE_SYSID, 3, 1, 2]) == [(1, 2), (1, 3), (1, 200), (2, 3), (2, 200), (3, 200)]


def test_table_holds_each_pair_once_with_a_below_b(model):
    positions = {HOMEBASE_SYSID: (0.0, 0.0, 1.5), 5: (10.0, 0.0, 0.2), 2: (0.0, 20.0, 0.2), 9: (3.0, 4.0, 0.2)}
    links = table(model, positions)
    assert [(l.a, l.b) for l in links] == pairs(positions)
    assert all(l.a < l.b for l in links)
    link = next(l for l in links if (l.a, l.b) == (9, HOMEBASE_SYSID))
    assert link.distance == pytest.approx(math.dist((3.0, 4.0, 0.2), (0.0, 0.0, 1.5)))


def test_pairs_beyond_range_are_omitted(model):
    far = model.range_open + 1.0
    positions = {1: (0.0, 0.0, 0.0), 2: (10.0, 0.0, 0.0), 3: (far, 0.0, 0.0)}
    assert [(l.a, l.b) for l in table(model, positions)] == [(1, 2), (2, 3)]
    assert table(model, positions, los=False) == [table(model, positions, los=False)[0]]


def test_one_end_in_a_cave_makes_a_cave_link(model):
    positions = {1: (0.0, 0.0, 0.0), 2: (30.0, 0.0, 0.0), 3: (0.0, 30.0, 0.0)}
    envs = {(l.a, l.b): l.environment for l in table(model, positions, in_cave={2})}
    assert envs == {(1, 2): CAVE, (1, 3): OPEN, (2, 3): CAVE}


def test_line_of_sight_is_taken_per_pair(model):
    positions = {1: (0.0, 0.0, 0.0), 2: (50.0, 0.0, 0.0), 3: (0.0, 10.0, 0.0)}
    los = {(1, 2): False, (1, 3): True, (2, 3): True}
    links = {(l.a, l.b): l for l in model.links(positions, los, {n: False for n in positions})}
    assert {k: l.los for k, l in links.items()} == los
    assert links[1, 2].range == pytest.approx(model.range_open * 0.3)
    assert links[1, 3].range == pytest.approx(model.range_open)


def test_deterministic(model, sim_params):
    positions = {1: (0.0, 0.0, 0.0), 2: (250.0, 1.0, 2.0), HOMEBASE_SYSID: (12.0, 5.0, 1.5)}
    assert table(model, positions) == table(RadioModel(sim_params), positions)
