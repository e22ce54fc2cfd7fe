"""Docking in the physics: two Cobot shells in pybullet, the magnets' capture, the latched joint
and its limit, powered magnets releasing, and what the faces' sensors read."""

import math

import pytest

from sim_bridge.docking import Docking, _near_pairs, face_of, facing, geometry
from sim_bridge.pem import PemSpec
from sim_bridge.terrain import Terrain
from sim_bridge.world import World

DT = 0.004
G = 1.352
MASS = 1.1
HALF_H = 0.1
INVERTED = (0.0, 1.0, 0.0, 0.0)  # (w, x, y, z): turned over about the shell's axis, face up
UPRIGHT = (1.0, 0.0, 0.0, 0.0)


class Shell:
    """The docking model's view of a vehicle."""

    def __init__(self, world: World, body: int):
        self.body = body
        self.state = world.state(body)
        self.pem_powered = False
        self.dock = None
        self.fixed = False
        self.partner = None


class Pair:
    """A base lying face up on flat ground and an upright Cobot `gap` above its face."""

    def __init__(self, gap: float, lateral: float = 0.0, yaw_deg: float = 0.0):
        self.world = World(DT, G, Terrain(size_m=20.0, amplitude_m=0.0))
        self.base = self.world.add_shell(MASS, 0.4, 0.4, 0.2, (0.0, 0.0, 1.0), 0.8)
        self.world.place(self.base, (0.0, 0.0, HALF_H + 0.001), INVERTED)
        self.top = self.world.add_shell(MASS, 0.4, 0.4, 0.2, (0.0, 0.0, 2.0), 0.8)
        yaw = math.radians(yaw_deg)
        self.world.place(self.top, (lateral, 0.0, 0.001 + 3 * HALF_H + gap), (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
        self.docking = Docking(self.world, PemSpec(), HALF_H, DT, lambda position: 0.01, 0.2)
        self.shells = {1: Shell(self.world, self.base), 2: Shell(self.world, self.top)}
        self.lift = 0.0  # N upward on the top Cobot

    def power(self, sysid: int, powered: bool) -> None:
        self.shells[sysid].pem_powered = powered

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            for shell in self.shells.values():
                shell.state = self.world.state(shell.body)
            self.docking.step(self.shells)
            if self.lift:
                pos = self.world.state(self.top)[0]
                self.world.apply(self.top, pos, (0.0, 0.0, self.lift), (0.0, 0.0, 0.0))
            self.world.step()

    def height(self, body: int) -> float:
        return self.world.state(body)[0][2]

    def close(self) -> None:
        self.world.close()


@pytest.fixture
def pair_at():
    made = []

    def make(*args, **kwargs):
        made.append(Pair(*args, **kwargs))
        return made[-1]
    yield make
    for p in made:
        p.close()


def test_faces_of_an_inverted_base_and_an_upright_cobot_face_each_other():
    base = face_of((0.0, 0.0, 0.1), INVERTED, HALF_H, False)
    top = face_of((0.0, 0.0, 0.35), UPRIGHT, HALF_H, False)
    assert base.normal == pytest.approx((0.0, 0.0, 1.0), abs=1e-9) and top.normal == pytest.approx((0, 0, -1.0))
    assert facing(base, top)
    g = geometry(base, top)
    assert g.gap == pytest.approx(0.05) and g.lateral == pytest.approx(0.0) and g.angle == pytest.approx(0.0, abs=1e-6)
    assert not facing(base, face_of((0.0, 0.0, 0.35), INVERTED, HALF_H, False))


def test_the_magnets_capture_a_cobot_a_few_centimetres_above_and_latch(pair_at):
    p = pair_at(0.02)
    p.step(250)
    assert p.docking.joints, "never latched"
    sense = p.docking.sense[2]
    assert sense.partner == 1 and sense.contact and sense.latched == 12 and abs(sense.gap) < 0.003
    assert p.docking.sense[1].partner == 2
    assert p.shells[2].dock is sense  # each vehicle carries its reading into the next step's sensing


def test_beyond_reach_nothing_pulls(pair_at):
    p = pair_at(0.3)
    start = p.height(p.top)
    p.step(25)
    assert not p.docking.joints and 2 not in p.docking.sense and p.shells[2].dock is None
    assert p.height(p.top) == pytest.approx(start - 0.5 * G * (25 * DT) ** 2, abs=0.005)  # free fall only


def test_too_far_off_to_the_side_the_funnels_do_not_seat_it(pair_at):
    p = pair_at(0.0, lateral=0.11)
    p.step(250)
    assert not p.docking.joints


def test_the_lift_test_lifts_the_base_along(pair_at):
    p = pair_at(0.01)
    p.step(250)
    assert p.docking.joints
    p.lift = 2 * MASS * G + 2.0
    p.step(250)
    assert p.height(p.base) > HALF_H + 0.2  # the base came along
    assert p.docking.sense[2].joint_force == pytest.approx(MASS * (G + 2.0 / (2 * MASS)), rel=0.1)


def test_a_pull_beyond_the_magnets_hold_separates_the_pair(pair_at):
    p = pair_at(0.01)
    p.step(250)
    p.lift = 300.0  # the joint carries about half of it: 150 N, below the 180 N hold
    p.step(25)
    assert p.docking.joints
    p.lift = 420.0  # about 210 N on the joint
    p.step(25)
    assert not p.docking.joints
    assert p.docking.sense.get(2) is None or p.docking.sense[2].latched == 0


def test_an_impulse_beyond_the_hold_does_not_open_the_dock(pair_at):
    p = pair_at(0.01)
    p.step(250)
    p.lift = 1000.0  # for one step: a landing's jolt
    p.step(1)
    p.lift = 0.0
    p.step(25)
    assert p.docking.joints


def test_powered_magnets_release_the_dock_at_once(pair_at):
    p = pair_at(0.01)
    p.step(250)
    assert p.docking.joints
    p.power(2, True)
    p.step(1)
    assert not p.docking.joints
    p.lift = 2.0 * MASS * G  # lifts its own weight, with a margin: the base stays
    p.step(250)
    assert p.height(p.base) < HALF_H + 0.01 and p.height(p.top) > 0.5


def test_pairs_are_found_by_distance():
    positions = {1: (0.0, 0.0, 0.0), 2: (0.5, 0.0, 0.0), 3: (5.0, 0.0, 0.0), 4: (5.0, 0.9, 0.2)}
    assert _near_pairs(positions, 1.0) == [(1, 2), (3, 4)]


def test_the_funnels_centre_a_cobot_that_lands_a_few_centimetres_off(pair_at):
    p = pair_at(0.01, lateral=0.07)
    p.step(500)
    assert p.docking.joints
    assert p.docking.sense[2].lateral < 0.01


def rolling_friction(p, body):
    return p.world._p.getDynamicsInfo(body, -1, physicsClientId=p.world._client)[6]


def test_a_docked_pair_rolls_against_the_grounds_resistance_and_a_lone_cobot_has_none(pair_at):
    p = pair_at(0.01)
    assert rolling_friction(p, p.base) == 0.0  # a lone Cobot rests on its face: no rolling friction to pay for
    p.step(250)
    assert p.docking.joints
    assert rolling_friction(p, p.base) == pytest.approx(0.01 * 0.2) == rolling_friction(p, p.top)  # C_rr l
    p.power(2, True)
    p.step(1)
    assert rolling_friction(p, p.base) == 0.0 == rolling_friction(p, p.top)
