"""Quaternion and vector math: Euler round trip, rotations, ENU/FLU -> NED/FRD, q_from_axes."""

import math
import random

import pytest

from fsw.core.rotation import (
    IDENTITY, cross, dot, enu_flu_to_ned_frd, enu_to_ned, flu_to_frd, norm, normalize, q_conj,
    q_from_axes, q_from_euler, q_from_two_vectors, q_integrate, q_mul, q_normalize, q_rotate, q_rotate_inv,
    q_to_euler, q_yaw, wrap_pi,
)


def approx_q(a, b, tol=1e-9):
    """Quaternions equal up to sign."""
    return all(abs(x - y) < tol for x, y in zip(a, b)) or all(abs(x + y) < tol for x, y in zip(a, b))


def rand_q(rng):
    return q_normalize(tuple(rng.gauss(0, 1) for _ in range(4)))


def rot_matrix(q):
    cols = [q_rotate(q, e) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    return cols


def test_identity():
    v = (1.0, -2.0, 3.0)
    assert q_rotate(IDENTITY, v) == v
    assert q_to_euler(IDENTITY) == (0.0, 0.0, 0.0)


def test_euler_round_trip():
    rng = random.Random(1)
    for _ in range(500):
        r, p, y = rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1)
        assert q_to_euler(q_from_euler(r, p, y)) == pytest.approx((r, p, y), abs=1e-9)


def test_euler_zyx_composition():
    r, p, y = 0.3, -0.2, 1.1
    qz = (math.cos(y / 2), 0, 0, math.sin(y / 2))
    qy = (math.cos(p / 2), 0, math.sin(p / 2), 0)
    qx = (math.cos(r / 2), math.sin(r / 2), 0, 0)
    assert approx_q(q_from_euler(r, p, y), q_mul(q_mul(qz, qy), qx))


@pytest.mark.parametrize("axis,angle,v,expected", [
    ((0, 0, 1), math.pi / 2, (1, 0, 0), (0, 1, 0)),
    ((0, 0, 1), math.pi / 2, (0, 1, 0), (-1, 0, 0)),
    ((1, 0, 0), math.pi / 2, (0, 1, 0), (0, 0, 1)),
    ((0, 1, 0), math.pi / 2, (0, 0, 1), (1, 0, 0)),
    ((0, 1, 0), math.pi, (1, 0, 0), (-1, 0, 0)),
])
def test_rotate_known(axis, angle, v, expected):
    s = math.sin(angle / 2)
    q = (math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s)
    assert q_rotate(q, v) == pytest.approx(expected, abs=1e-12)
    assert q_rotate_inv(q, expected) == pytest.approx(v, abs=1e-12)


def test_rotate_inverse_and_composition_random():
    rng = random.Random(2)
    for _ in range(300):
        a, b = rand_q(rng), rand_q(rng)
        v = tuple(rng.uniform(-5, 5) for _ in range(3))
        w = q_rotate(a, v)
        assert norm(w) == pytest.approx(norm(v))
        assert q_rotate_inv(a, w) == pytest.approx(v, abs=1e-9)
        assert q_rotate(q_mul(a, b), v) == pytest.approx(q_rotate(a, q_rotate(b, v)), abs=1e-9)
        assert q_rotate(q_conj(a), v) == pytest.approx(q_rotate_inv(a, v), abs=1e-12)


def test_pitch_up_raises_nose_in_frd_ned():
    # positive pitch (FRD/NED): the nose (body x) points up, i.e. negative down component
    nose = q_rotate(q_from_euler(0, 0.2, 0), (1, 0, 0))
    assert nose[2] < 0
    # positive roll: the right wing (body y) goes down
    right = q_rotate(q_from_euler(0.2, 0, 0), (0, 1, 0))
    assert right[2] > 0


def test_normalize_helpers():
    assert q_normalize((0, 0, 0, 0)) == IDENTITY
    assert norm(q_normalize((2, 0, 0, 0))[:3]) == pytest.approx(1.0)
    assert normalize((0, 0, 0)) == (0.0, 0.0, 0.0)
    assert normalize((3, 0, 4)) == pytest.approx((0.6, 0, 0.8))
    assert dot((1, 2, 3), (4, 5, 6)) == 32
    assert cross((1, 0, 0), (0, 1, 0)) == (0, 0, 1)


@pytest.mark.parametrize("a,expected", [(0.0, 0.0), (math.pi + 0.1, -math.pi + 0.1),
                                        (-math.pi - 0.1, math.pi - 0.1), (7.0, 7.0 - 2 * math.pi)])
def test_wrap_pi(a, expected):
    assert wrap_pi(a) == pytest.approx(expected)


def test_q_from_two_vectors():
    rng = random.Random(4)
    for _ in range(200):
        u = normalize(tuple(rng.gauss(0, 1) for _ in range(3)))
        v = normalize(tuple(rng.gauss(0, 1) for _ in range(3)))
        assert q_rotate(q_from_two_vectors(u, v), u) == pytest.approx(v, abs=1e-9)
    for u in ((1, 0, 0), (0, 0, 1), normalize((1, 2, 3))):
        v = tuple(-c for c in u)
        q = q_from_two_vectors(u, v)
        assert q_rotate(q, u) == pytest.approx(v, abs=1e-9)
    assert approx_q(q_from_two_vectors((0, 0, 1), (0, 0, 1)), IDENTITY)


def test_vector_frame_conversions():
    assert enu_to_ned((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)  # east, north, up -> north, east, down
    assert flu_to_frd((1.0, 2.0, 3.0)) == (1.0, -2.0, -3.0)


def test_enu_flu_to_ned_frd_facing_north_is_identity():
    # FLU body facing north in ENU (yaw +90 deg about up) is FRD level facing north in NED
    q_enu = (math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4))
    assert approx_q(enu_flu_to_ned_frd(q_enu), IDENTITY)


def test_enu_flu_to_ned_frd_identity_faces_east():
    # the ENU identity points the nose east: yaw +90 deg in NED, level
    r, p, y = q_to_euler(enu_flu_to_ned_frd(IDENTITY))
    assert (r, p, y) == pytest.approx((0, 0, math.pi / 2), abs=1e-12)


def test_enu_flu_to_ned_frd_consistent_with_vector_conversions():
    rng = random.Random(5)
    for _ in range(200):
        q = rand_q(rng)
        v_flu = tuple(rng.uniform(-1, 1) for _ in range(3))
        world_enu = q_rotate(q, v_flu)
        world_ned = q_rotate(enu_flu_to_ned_frd(q), flu_to_frd(v_flu))
        assert world_ned == pytest.approx(enu_to_ned(world_enu), abs=1e-9)


def test_enu_roll_right_is_positive_frd_roll():
    # a positive FLU roll about the nose lifts the left wing, i.e. lowers the right wing: a positive
    # FRD roll too (the x axis is shared)
    angle = 0.3
    q_enu = q_mul((math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)), (math.cos(angle / 2), math.sin(angle / 2), 0, 0))
    r, p, y = q_to_euler(enu_flu_to_ned_frd(q_enu))
    assert r == pytest.approx(angle, abs=1e-9) and p == pytest.approx(0, abs=1e-9) and y == pytest.approx(0, abs=1e-9)


def test_q_from_axes_round_trip_all_branches():
    rng = random.Random(6)
    qs = [rand_q(rng) for _ in range(300)]
    # rotations of pi about each axis hit the non-trace branches
    qs += [(0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1), q_normalize((0.01, 1, 0.2, 0)),
           q_normalize((0.01, 0, 1, 0.3)), q_normalize((0.01, 0.1, 0, 1))]
    for q in qs:
        x, y, z = rot_matrix(q)
        assert approx_q(q_from_axes(x, y, z), q, 1e-9)


def test_q_from_axes_known():
    # body x along world y, body y along world -x: a yaw of +90 deg
    q = q_from_axes((0, 1, 0), (-1, 0, 0), (0, 0, 1))
    assert approx_q(q, (math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)))


def test_q_yaw_is_q_to_euler_yaw():
    rng = random.Random(7)
    for _ in range(200):
        q = rand_q(rng)
        assert q_yaw(q) == pytest.approx(q_to_euler(q)[2], abs=1e-12)


def test_q_integrate_constant_body_rate():
    # 1 s at 0.5 rad/s about a tilted body axis, in 250 steps: the exact rotation to 1e-5 rad
    axis = normalize((1.0, -2.0, 0.5))
    w = tuple(0.5 * a for a in axis)
    q0 = q_from_euler(0.2, -0.1, 1.0)
    q = q0
    for _ in range(250):
        q = q_integrate(q, w, 0.004)
    s = math.sin(0.25)
    exact = q_mul(q0, (math.cos(0.25), axis[0] * s, axis[1] * s, axis[2] * s))
    assert approx_q(q, exact, 1e-5)
    assert sum(c * c for c in q) == pytest.approx(1.0)


def test_q_integrate_rates_are_body_rates():
    # a body roll rate on a vehicle yawed 90 deg rolls it about its nose, not about world north
    q = q_integrate(q_from_euler(0.0, 0.0, math.pi / 2), (0.1, 0.0, 0.0), 1.0)
    r, p, y = q_to_euler(q)
    assert (r, p, y) == pytest.approx((0.1, 0.0, math.pi / 2), abs=1e-3)
