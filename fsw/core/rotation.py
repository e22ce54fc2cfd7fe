"""Quaternion and 3-vector math on plain tuples (w, x, y, z), cheap enough for the 250 Hz loop.

Conventions: quaternions are Hamilton, scalar first, and rotate body vectors into the world
frame. The flight software works in NED (world) and FRD (body), as PX4 does; the simulator works
in ENU/FLU, and `enu_flu_to_ned_frd` converts between the two.
"""

from __future__ import annotations

import math

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]

IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)


def q_mul(a: Quat, b: Quat) -> Quat:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def q_conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def q_normalize(q: Quat) -> Quat:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < 1e-12:
        return IDENTITY
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def _rotate(w: float, x: float, y: float, z: float, v: Vec) -> Vec:
    vx, vy, vz = v
    # t = 2 * cross(q.xyz, v)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def q_rotate(q: Quat, v: Vec) -> Vec:
    """Rotate vector v by q (body -> world)."""
    w, x, y, z = q
    return _rotate(w, x, y, z, v)


def q_rotate_inv(q: Quat, v: Vec) -> Vec:
    """Rotate vector v by the inverse of q (world -> body), without building the conjugate."""
    w, x, y, z = q
    return _rotate(w, -x, -y, -z, v)


def q_integrate(q: Quat, w: Vec, dt: float) -> Quat:
    """q advanced by body rates w over dt: first order, renormalized (PX4's derivative1 step)."""
    qw, qx, qy, qz = q
    hx, hy, hz = 0.5 * dt * w[0], 0.5 * dt * w[1], 0.5 * dt * w[2]
    return q_normalize((
        qw - qx * hx - qy * hy - qz * hz,
        qx + qw * hx + qy * hz - qz * hy,
        qy - qx * hz + qw * hy + qz * hx,
        qz + qx * hy - qy * hx + qw * hz,
    ))


def q_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Quaternion of Z-Y-X (yaw, pitch, roll) Euler angles."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def q_to_euler(q: Quat) -> Vec:
    """(roll, pitch, yaw) Z-Y-X Euler angles of q."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return roll, pitch, q_yaw(q)


def q_yaw(q: Quat) -> float:
    """The yaw of q, as q_to_euler's, without the roll and pitch."""
    w, x, y, z = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def q_from_two_vectors(u: Vec, v: Vec) -> Quat:
    """Shortest rotation taking unit vector u onto unit vector v."""
    d = dot(u, v)
    c = cross(u, v)
    if d < -0.999999:
        # opposite vectors: rotate pi about any axis orthogonal to u
        axis = cross((1.0, 0.0, 0.0), u)
        if norm(axis) < 1e-6:
            axis = cross((0.0, 1.0, 0.0), u)
        a = normalize(axis)
        return (0.0, a[0], a[1], a[2])
    return q_normalize((1.0 + d, c[0], c[1], c[2]))


def dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a: Vec) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def normalize(a: Vec) -> Vec:
    n = norm(a)
    if n < 1e-12:
        return (0.0, 0.0, 0.0)
    return (a[0] / n, a[1] / n, a[2] / n)


def wrap_pi(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


# ENU world -> NED world, and FLU body -> FRD body, as fixed rotations.
_Q_NED_FROM_ENU: Quat = q_normalize((0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0))
_Q_FLU_FROM_FRD: Quat = (0.0, 1.0, 0.0, 0.0)


def enu_to_ned(v: Vec) -> Vec:
    return (v[1], v[0], -v[2])


def flu_to_frd(v: Vec) -> Vec:
    return (v[0], -v[1], -v[2])


def enu_flu_to_ned_frd(q_enu_flu: Quat) -> Quat:
    """Attitude of an FRD body in NED from the attitude of its FLU body in ENU."""
    return q_mul(q_mul(_Q_NED_FROM_ENU, q_enu_flu), _Q_FLU_FROM_FRD)


def q_from_axes(x: Vec, y: Vec, z: Vec) -> Quat:
    """Quaternion of the rotation matrix whose columns are the body axes x, y, z in world."""
    m00, m10, m20 = x
    m01, m11, m21 = y
    m02, m12, m22 = z
    tr = m00 + m11 + m22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    return q_normalize(q)
