"""Docking between the vehicles' faces: the magnets' pull, the funnels, the latched joint, sensing.

Each Cobot's docking face is the flat bottom of its shell. Two faces that look at each other
(their outward normals opposite within FACING_DEG) and are within the magnets' reach pull
together: the PEMs pair up across the faces, and each pair of unpowered PEMs pulls by the force
law of `sim_bridge.pem` at the faces' gap (a powered PEM cancels its pair's flux). Closer than
FUNNEL_GAP_M, an offset the funnels catch is centred: their cones turn the pull sideways. Seated (the gap closed, the misalignment within the
funnels' capture) with the magnets holding, the two bodies are joined rigidly; the joint's load
is read every step and the joint opens when a pull exceeds the engaged magnets' hold or the shear
exceeds the funnels', or at once when the magnets are powered. A joint that opened under load
latches again only after the faces have parted by REARM_GAP_M.

A Home-base bay's steel plate (`sim_bridge.homebase.BayPlate`) is a face like a Cobot's that
never moves and is never powered: a Cobot's magnets latch on it as on a partner, and the joint
holds it to the lander (no rolling pair, no shared drag).

Candidate pairs are the vehicles whose centres are within CANDIDATE_M, found every
CANDIDATE_EVERY steps (at 3 m/s a Cobot moves 0.3 m between two searches): a swarm whose Cobots
keep apart costs one search per tenth of a second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Protocol

from fsw.core.rotation import Vec, dot, norm, q_rotate
from hil.contract import DockSense
from sim_bridge.pem import CAPTURE_RANGE_M, PEM_COUNT, Dock, PemSpec, funnel_guides, pull, seated
from sim_bridge.world import World

CANDIDATE_M = 1.0
CANDIDATE_EVERY = 25  # steps: 10 Hz at 250 Hz
FACING_DEG = 45.0
FUNNEL_GAP_M = 0.02
FUNNEL_STIFFNESS_N_M = 2000.0  # the cones' slopes turn a lateral offset into a centring force
FUNNEL_DAMPING_N_S_M = 60.0  # about critical for two Cobots' masses
REARM_GAP_M = 0.01
# A load must last to open the dock: the faces part only as fast as the load accelerates them
# against the magnets, so the joint's load is averaged over LOAD_TAU_S before it is compared with
# the hold (a rigid joint's reaction to a landing's impact is an impulse, hundreds of newtons for
# one step, which a real dock rides out).
LOAD_TAU_S = 0.02
CONTACT_GAP_M = 0.005
DOWN: Vec = (0.0, 0.0, -1.0)
AXIS: Vec = (1.0, 0.0, 0.0)


class Docker(Protocol):
    """What the docking model needs of a vehicle (`SimVehicle` has it)."""
    body: int
    state: tuple[Vec, tuple[float, float, float, float], Vec, Vec]
    pem_powered: bool
    dock: DockSense | None
    partner: "Docker | None"  # the vehicle it is docked to (the pair's drag is computed on both)
    fixed: bool  # a bay's plate: it never moves, and a Cobot latched on it is no rolling pair


@dataclass
class Face:
    """A vehicle's docking face now: centre, outward normal and axis (world), whether its PEMs
    are powered."""
    centre: Vec
    normal: Vec
    axis: Vec
    powered: bool


@dataclass
class Geometry:
    """How face B lies relative to face A."""
    gap: float  # along A's normal, m
    lateral: float  # m
    angle: float  # rad: the larger of the tilt between the faces and their axes' skew (either way round)


def face_of(position: Vec, q_enu_flu: tuple[float, float, float, float], half_height: float, powered: bool) -> Face:
    normal = q_rotate(q_enu_flu, DOWN)
    centre = (position[0] + normal[0] * half_height, position[1] + normal[1] * half_height,
              position[2] + normal[2] * half_height)
    return Face(centre, normal, q_rotate(q_enu_flu, AXIS), powered)


def geometry(a: Face, b: Face) -> Geometry:
    d = (b.centre[0] - a.centre[0], b.centre[1] - a.centre[1], b.centre[2] - a.centre[2])
    gap = dot(d, a.normal)
    off = (d[0] - gap * a.normal[0], d[1] - gap * a.normal[1], d[2] - gap * a.normal[2])
    tilt = math.acos(max(-1.0, min(1.0, -dot(a.normal, b.normal))))
    skew = math.acos(min(1.0, abs(dot(a.axis, b.axis))))  # the faces are symmetric end for end
    return Geometry(gap, norm(off), max(tilt, skew))


def facing(a: Face, b: Face) -> bool:
    return -dot(a.normal, b.normal) >= math.cos(math.radians(FACING_DEG))


@dataclass
class Joint:
    """A latched dock between the pair (a, b) that keys it: a is the joint's parent."""
    constraint: int
    a: Docker
    b: Docker
    c_rr: float = -1.0  # the rolling resistance its bodies have now (-1: not set yet)
    tension: float = 0.0  # N, the averaged normal load (positive pulling apart)
    shear: float = 0.0  # N, the averaged shear


class Docking:
    def __init__(self, world: World, spec: PemSpec, half_height: float, dt: float,
                 c_rr_at: Callable[[Vec], float], radius: float):
        """`c_rr_at`: the ground's rolling resistance coefficient at a position; a docked pair is a
        cylinder of `radius` that rolls, and gets it (updated as it crosses onto another patch)."""
        self.world = world
        self._blend = min(1.0, dt / LOAD_TAU_S)
        self.spec = spec
        self.half_height = half_height
        self.c_rr_at = c_rr_at
        self.radius = radius
        self._holding = Dock(spec, [False] * PEM_COUNT)  # every pair of PEMs unpowered
        self._released = Dock(spec, [True] * PEM_COUNT)
        self.candidates: list[tuple[int, int]] = []
        self.joints: dict[tuple[int, int], Joint] = {}
        self.unarmed: set[tuple[int, int]] = set()  # pairs that must part before they latch again
        self.sense: dict[int, DockSense] = {}  # this step's readings, for the vehicles near a face
        self._sensed: set[int] = set()  # the vehicles whose `dock` was set last step
        self._steps = 0

    def step(self, vehicles: Mapping[int, Docker]) -> None:
        """Before the physics step: pull, centre, latch or open each candidate pair, and set each
        vehicle's `dock` to what its face's sensors read (None when no face is in reach)."""
        if self._steps % CANDIDATE_EVERY == 0:
            self.candidates = _near_pairs({k: v.state[0] for k, v in vehicles.items()}, CANDIDATE_M)
            for (a, _), joint in self.joints.items():  # the ground under a rolling pair
                parent = vehicles.get(a)
                if parent is not None and joint.a.partner is not None:
                    self._roll_bodies(joint, parent.state[0])
        self._steps += 1
        self.sense = {}
        faces: dict[int, Face] = {}
        for a, b in set(self.candidates) | set(self.joints):
            va, vb = vehicles.get(a), vehicles.get(b)
            if va is None or vb is None:
                self._open((a, b))
                continue
            for k, v in ((a, va), (b, vb)):
                if k not in faces:
                    faces[k] = face_of(v.state[0], v.state[1], self.half_height, v.pem_powered)
            self._pair(a, b, va, vb, faces[a], faces[b])
        for k in self._sensed - self.sense.keys():
            if k in vehicles:
                vehicles[k].dock = None
        for k, reading in self.sense.items():
            vehicles[k].dock = reading
        self._sensed = set(self.sense)

    def _pair(self, a: int, b: int, va: Docker, vb: Docker, fa: Face, fb: Face) -> None:
        pair = (a, b)
        body_a, body_b, va_vel, vb_vel = va.body, vb.body, va.state[2], vb.state[2]
        g = geometry(fa, fb)
        holding = not (fa.powered or fb.powered)  # a powered PEM cancels its pair's flux
        dock = self._holding if holding else self._released
        joint = self.joints.get(pair)
        if joint is not None:
            load = self.world.joint_load(joint.constraint)
            tension = dot(load, fa.normal)
            shear = norm((load[0] - tension * fa.normal[0], load[1] - tension * fa.normal[1],
                          load[2] - tension * fa.normal[2]))
            k = self._blend
            joint.tension += k * (tension - joint.tension)
            joint.shear += k * (shear - joint.shear)
            tension = joint.tension
            if not holding or dock.separates(tension, joint.shear):
                self._open(pair)
                if holding:
                    self.unarmed.add(pair)  # pulled apart: not again until the faces have parted
            else:
                self._record(a, b, g, tension, dock.engaged)
                return
        if not facing(fa, fb) or not -CONTACT_GAP_M <= g.gap < CAPTURE_RANGE_M:
            return
        if g.gap > REARM_GAP_M:
            self.unarmed.discard(pair)
        n = fa.normal
        force = PEM_COUNT * pull(g.gap, not holding, self.spec)
        if g.gap < FUNNEL_GAP_M and funnel_guides(g.lateral, self.spec):
            f = self._centring(fa, fb, va_vel, vb_vel, g, force)
        else:
            f = [-force * n[0], -force * n[1], -force * n[2]]  # on B, toward A
        if force > 0.0:
            self.world.apply(body_b, fb.centre, (f[0], f[1], f[2]), (0.0, 0.0, 0.0))
            self.world.apply(body_a, fa.centre, (-f[0], -f[1], -f[2]), (0.0, 0.0, 0.0))
        if holding and pair not in self.unarmed and seated(g.lateral, g.angle, g.gap, self.spec):
            self.joints[pair] = Joint(self.world.fix(body_a, body_b), va, vb)
            if not (va.fixed or vb.fixed):
                va.partner, vb.partner = vb, va
                self._roll_bodies(self.joints[pair], fa.centre)
            self._record(a, b, g, 0.0, dock.engaged)
        else:
            self._record(a, b, g, math.nan, 0)

    def _centring(self, fa: Face, fb: Face, va: Vec, vb: Vec, g: Geometry, pull_n: float) -> list[float]:
        """In the funnels' cones the pull centres B over A instead of closing the gap: a damped
        spring toward the centre line, no stronger than the pull the cones redirect."""
        n = fa.normal
        d = (fb.centre[0] - fa.centre[0], fb.centre[1] - fa.centre[1], fb.centre[2] - fa.centre[2])
        dv = (vb[0] - va[0], vb[1] - va[1], vb[2] - va[2])
        dvn = dot(dv, n)
        f = [-FUNNEL_STIFFNESS_N_M * (d[i] - g.gap * n[i]) - FUNNEL_DAMPING_N_S_M * (dv[i] - dvn * n[i]) for i in range(3)]
        size = norm((f[0], f[1], f[2]))
        scale = min(1.0, pull_n / size) if size > 0.0 else 0.0
        return [f[0] * scale, f[1] * scale, f[2] * scale]

    def _record(self, a: int, b: int, g: Geometry, joint_force: float, latched: int) -> None:
        contact = g.gap <= CONTACT_GAP_M
        for me, other in ((a, b), (b, a)):
            mine = self.sense.get(me)
            if mine is None or mine.latched < latched or (mine.latched == latched and g.gap < mine.gap):
                self.sense[me] = DockSense(g.gap, g.lateral, g.angle, joint_force, other, contact, latched)

    def _open(self, pair: tuple[int, int]) -> None:
        joint = self.joints.pop(pair, None)
        if joint is not None:
            self.world.unfix(joint.constraint)
            if joint.a.partner is not None:
                joint.a.partner = joint.b.partner = None
                for v in (joint.a, joint.b):
                    self.world.set_rolling_resistance(v.body, 0.0, self.radius)

    def _roll_bodies(self, joint: Joint, position: Vec) -> None:
        c_rr = self.c_rr_at(position)
        if c_rr != joint.c_rr:
            joint.c_rr = c_rr
            for v in (joint.a, joint.b):
                self.world.set_rolling_resistance(v.body, c_rr, self.radius)


def _near_pairs(positions: dict[int, Vec], radius: float) -> list[tuple[int, int]]:
    """Pairs (lower id first) whose positions are within `radius`, by a grid of that cell size."""
    cells: dict[tuple[int, int, int], list[int]] = {}
    for k, p in positions.items():
        cells.setdefault((int(math.floor(p[0] / radius)), int(math.floor(p[1] / radius)),
                          int(math.floor(p[2] / radius))), []).append(k)
    pairs = set()
    r2 = radius * radius
    for (cx, cy, cz), members in cells.items():
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for b in cells.get((cx + dx, cy + dy, cz + dz), ()):
                        for a in members:
                            if a < b:
                                pa, pb = positions[a], positions[b]
                                if (pa[0] - pb[0]) ** 2 + (pa[1] - pb[1]) ** 2 + (pa[2] - pb[2]) ** 2 <= r2:
                                    pairs.add((a, b))
    return sorted(pairs)
