"""Rolling a docked pair: the report's PI on body rates, giving a pure torque (no net thrust).

The pair is a cylinder lying on the ground, its axis the pair's x (the shells' axis). Rolling
is a rate about that axis: the axle moves at radius x rate along the horizontal perpendicular
to it (`rolling_direction`). Turning is a rate about the vertical; only the pair's y torque (the
rotors ahead of and behind the middle pushing opposite ways) can give it, in the measure that
the pair's y axis points along the vertical, so the turn torque is spread onto y by that share
and its integrator makes up what the ground's friction holds back. The M's yaw row is left
alone (control/pair.py: the pair's rotor spins do not give it). Rates and torques are in the
pair's frame (FRD, the top Cobot's body), torques normalized as the allocation's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.core.rotation import Quat, Vec, cross, q_rotate, q_rotate_inv, wrap_pi

DOWN: Vec = (0.0, 0.0, 1.0)
UP: Vec = (0.0, 0.0, -1.0)
HEADING_TOL = math.radians(8.0)
TURN_IN_PLACE = math.radians(30.0)


@dataclass
class RollGains:
    roll_p: float
    roll_i: float
    roll_lim: float
    turn_p: float
    turn_i: float
    turn_lim: float


def roll_gains(p: ParamStore) -> RollGains:
    return RollGains(p["SS_ROLL_P"], p["SS_ROLL_I"], p["SS_ROLL_LIM"], p["SS_TURN_P"], p["SS_TURN_I"], p["SS_TURN_LIM"])


def _clamp(x: float, lim: float) -> float:
    return min(max(x, -lim), lim)


class RollController:
    def __init__(self, gains: RollGains):
        self.gains = gains
        self.roll_int = 0.0
        self.turn_int = 0.0

    def reset(self) -> None:
        self.roll_int = self.turn_int = 0.0

    def update(self, q: Quat, rates: Vec, roll_rate_sp: float, turn_rate_sp: float, dt: float,
               trim: tuple[float, float] | None = None) -> Vec:
        """Torque (roll, pitch, yaw) for the rate about the axis and the turn rate about the vertical.
        `trim`: integrator terms given (the base takes its top's: two integrators on one pair, each
        on its own gyro's bias, would wind up against each other) instead of integrating."""
        g = self.gains
        down = q_rotate_inv(q, DOWN)
        turn_rate = rates[0] * down[0] + rates[1] * down[1] + rates[2] * down[2]
        e_roll = roll_rate_sp - rates[0]
        e_turn = turn_rate_sp - turn_rate
        if trim is not None:
            self.roll_int, self.turn_int = trim
        else:
            self.roll_int = _clamp(self.roll_int + g.roll_i * e_roll * dt, g.roll_lim)
            # asked for no turn, the ground's friction holds the heading: no integrator pushing on it
            self.turn_int = _clamp(self.turn_int + g.turn_i * e_turn * dt, g.turn_lim) if turn_rate_sp != 0.0 else 0.0
        roll = _clamp(g.roll_p * e_roll + self.roll_int, g.roll_lim)
        turn = _clamp(g.turn_p * e_turn + self.turn_int, g.turn_lim)
        return (roll, turn * down[1], 0.0)


def rolling_direction(q: Quat) -> tuple[float, float]:
    """Where the axle goes (north, east, a unit vector) for a positive rate about the axis."""
    axis = q_rotate(q, (1.0, 0.0, 0.0))
    d = cross(axis, UP)
    n = math.hypot(d[0], d[1])
    return (d[0] / n, d[1] / n) if n > 1e-9 else (0.0, 0.0)


def roll_angle(q: Quat) -> float:
    """How far the pair has rolled about its axis from lying top Cobot up (rad, -pi..pi)."""
    down = q_rotate_inv(q, DOWN)
    return math.atan2(down[1], down[2])


@dataclass(frozen=True)
class Steering:
    """How the pair is steered: its radius and the rolling parameters (SS_ROLL_*)."""
    radius: float
    heading_p: float
    turn_max: float
    park_p: float
    park_rate: float


def steering(p: ParamStore, park_rate: float) -> Steering:
    return Steering(2 * p["SS_DOCK_FACE_H"], p["SS_ROLL_HDG_P"], p["SS_ROLL_TURN_MAX"], p["SS_ROLL_PARK_P"], park_rate)


def rates_for_velocity(velocity: tuple[float, float], q: Quat, s: Steering) -> tuple[float, float]:
    """Roll rate and turn rate that take the pair along a horizontal velocity (north, east): it
    rolls forwards or backwards, whichever is nearer, and turns its rolling direction onto the
    velocity's. Lying top up it cannot turn (its y axis, whose torque turns it, is level), so a
    turn beyond TURN_IN_PLACE first rolls it onto its side (y upright) and turns it there; a
    smaller one is made rolling, slowing as the cosine of what is left to turn. Within
    HEADING_TOL it stops turning: the turn torque costs more than the rolling."""
    speed = math.hypot(velocity[0], velocity[1])
    d = rolling_direction(q)
    if speed < 1e-6 or d == (0.0, 0.0):
        return 0.0, 0.0
    error = wrap_pi(math.atan2(velocity[1], velocity[0]) - math.atan2(d[1], d[0]))
    sign = 1.0
    if abs(error) > math.pi / 2:
        error, sign = wrap_pi(error - math.pi), -1.0
    turn = _clamp(s.heading_p * error, s.turn_max) if abs(error) > HEADING_TOL else 0.0
    if abs(error) > TURN_IN_PLACE:
        angle = roll_angle(q)
        side = math.copysign(math.pi / 2, angle)
        return _clamp(-s.park_p * wrap_pi(angle - side), s.park_rate), turn
    return sign * speed * math.cos(error) / s.radius, turn


def parking_rate(q: Quat, s: Steering) -> float:
    """The roll rate that brings the pair back to lying top Cobot up, ready to take off."""
    return _clamp(-s.park_p * roll_angle(q), s.park_rate)


PARAMS: list[ParamSpec] = [
    # Torques normalized as the allocation's (one side's rotors at full thrust = 1): a Titan
    # Cobot's rotors give about 50 N each, so rolling needs a few thousandths.
    fparam("SS_ROLL_P", 0.001, 0.0, 1.0, "", "Rolling: P gain on the rate about the pair's axis (torque per rad/s)"),
    fparam("SS_ROLL_I", 0.002, 0.0, 1.0, "", "Rolling: I gain on the rate about the pair's axis"),
    fparam("SS_ROLL_LIM", 0.01, 0.0, 1.0, "", "Rolling: largest torque about the pair's axis"),
    fparam("SS_TURN_P", 0.01, 0.0, 1.0, "", "Rolling: P gain on the turn rate about the vertical"),
    fparam("SS_TURN_I", 0.01, 0.0, 1.0, "", "Rolling: I gain on the turn rate (makes up the ground's friction)"),
    fparam("SS_TURN_LIM", 0.08, 0.0, 1.0, "", "Rolling: largest turning torque"),
    fparam("SS_ROLL_RATE_MAX", 2.5, 0.1, 10.0, "rad/s", "Rolling: rate about the axis at full pitch stick"),
    fparam("SS_ROLL_TURN_MAX", 0.3, 0.0, 2.0, "rad/s", "Rolling: turn rate at full yaw stick, and the most a velocity asks"),
    fparam("SS_ROLL_HDG_P", 1.0, 0.0, 10.0, "1/s", "Rolling: turn rate per rad of heading still to turn"),
    fparam("SS_ROLL_SPEED", 0.3, 0.01, 2.0, "m/s", "Rolling: speed along a mission's waypoints"),
    fparam("SS_ROLL_PARK_P", 1.0, 0.0, 10.0, "1/s", "Rolling: with no input, roll rate per rad back to lying top Cobot up"),
]
