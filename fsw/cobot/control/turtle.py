"""Turning over on the ground with the rotors (Betaflight's turtle mode is the nearest anchor).

A Cobot on the ground turns about its shell's axis (body x). Its rotors cannot pull it over
directly: they can only push one side away from the ground, with forward thrust while that side's
rotors face up (the Cobot upright) and spinning backwards (a reversible ESC) while they face down
(on its back). A PD law on the roll angle asks for a roll torque; the side that must rise pushes,
with at most MAX_LIFT of the Cobot's weight so that it tips without taking off, and the same law
brakes the fall onto the dome (the shell rocks on it). Turned to within DONE_DEG and still for
DONE_S, the turn is complete.
"""

from __future__ import annotations

import math

from fsw.core.rotation import Quat, q_to_euler

KP = 1.2  # weight fractions per rad of roll error
KD = 0.9  # weight fractions per rad/s of roll rate
MAX_LIFT = 0.8  # of the Cobot's weight, on one side
REVERSED_EFFICIENCY = 0.5  # a propeller spun backwards gives about half its thrust
DONE_DEG = 12.0
DONE_RATE = math.radians(10.0)
DONE_S = 0.5
UPRIGHT = 0.0
ON_ITS_BACK = math.pi  # +-180 deg: it turns the way its roll already leans


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class Turtle:
    """Rolls a landed Cobot to a target roll angle with one side's rotors at a time."""

    def __init__(self, target_roll: float, hover_thrust: float, rotor_y: list[float]):
        self.target = target_roll
        self.hover_thrust = hover_thrust  # normalized thrust of one rotor holding a quarter of the weight
        self.right_side = [y > 0.0 for y in rotor_y]
        self._still_since: int | None = None
        self.done = False

    def update(self, now: int, q: Quat, roll_rate: float) -> list[float]:
        """Motor outputs for this step (all zero once done)."""
        roll = q_to_euler(q)[0]
        error = _wrap(self.target - roll)
        if abs(error) < math.radians(DONE_DEG) and abs(roll_rate) < DONE_RATE:
            if self._still_since is None:
                self._still_since = now
            elif now - self._still_since >= DONE_S * 1e6:
                self.done = True
        else:
            self._still_since = None
        if self.done:
            return [0.0] * len(self.right_side)
        torque = KP * error - KD * roll_rate
        lift = min(abs(torque), MAX_LIFT)
        # A positive roll torque moves the left side along body -z (forward thrust there) or the
        # right side along +z (reversed thrust there); the side that pushes is the one that
        # rises off the ground: forward thrust upright, reversed on its back.
        inverted = abs(roll) > math.pi / 2
        left_pushes = (torque > 0.0) != inverted
        # two rotors share the lift; hover_thrust holds a quarter of the weight per rotor
        thrust = 2.0 * lift * self.hover_thrust / (REVERSED_EFFICIENCY if inverted else 1.0)
        output = math.sqrt(thrust) * (-1.0 if inverted else 1.0)
        return [output if right != left_pushes else 0.0 for right in self.right_side]
