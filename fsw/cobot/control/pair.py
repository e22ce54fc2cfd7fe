"""A docked pair's allocation and frame: eight rotors as four opposite pairs (the report's M).

Docked face to face, the base lies turned over 180 degrees about its x axis under the top Cobot,
so each of the top's rotors has one of the base's opposite it, on the same line and pushing the
other way. The report's allocation ("Torque allocation strategy") works on the four pair forces
f_A = f_1 - f_5 ...: [f_cmd; tau] = M [f_A .. f_D], M the single Cobot's effectiveness, solved
for the pair forces, and each pair force given by one rotor of its pair, the other idle (the
(n1, n5) rule). The pair's frame is the top Cobot's body frame (FRD); the base sees the same
vectors with y and z reversed. Each Cobot runs this itself and keeps only its own rotors' share,
so the pair is controlled without one Cobot driving the other's motors.

Rotor spins differ from the report's prototype: its two Cobots spun opposite pairs the opposite
way, the emulator's are identical, so that a pair's two rotors turn the same way and their
reaction torques add (k_tau |f_A| about the pair's z) instead of cancelling. While every pair
force is positive (the pair flying on the top's rotors) that is the M's yaw row; where one is
negative its yaw is the other sign, and the rolling control does not ask the M's yaw row for
torque at all (see control/roll.py).
"""

from __future__ import annotations

import math

import numpy as np

from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.core.rotation import Quat, Vec, q_mul
from fsw.cobot.control.allocation import Rotor, effectiveness

HALF_TURN_X: Quat = (0.0, 1.0, 0.0, 0.0)  # the base's body in the pair's frame
PAIR_COBOTS = 2


def opposite_rotors(rotors: list[Rotor]) -> list[int]:
    """For each of the top's rotors, the base rotor opposite it: the one at (x, -y) in the base's
    own frame (its y reversed in the pair's)."""
    opposite = []
    for x, y, _ in rotors:
        match = [j for j, (xj, yj, _) in enumerate(rotors) if math.isclose(xj, x) and math.isclose(yj, -y)]
        if len(match) != 1:
            raise ValueError(f"rotor at ({x}, {y}) has no rotor opposite it when docked")
        opposite.append(match[0])
    return opposite


def pair_attitude(q: Quat, top: bool) -> Quat:
    """The pair's attitude (its frame to NED) from this Cobot's own."""
    return q if top else q_mul(q, HALF_TURN_X)


def pair_rates(rates: Vec, top: bool) -> Vec:
    """The pair's body rates (FRD) from this Cobot's own gyro."""
    return rates if top else (rates[0], -rates[1], -rates[2])


class PairMixer:
    """Collective and torques (normalized as the single Cobot's Mixer: a torque of 1 is one
    side's rotors at full thrust, a collective of 1 all four) to this Cobot's rotor thrusts."""

    def __init__(self, rotors: list[Rotor]):
        b = effectiveness(rotors)
        if abs(np.linalg.det(b)) < 1e-9:
            raise ValueError("rotor geometry gives a singular effectiveness matrix")
        inv = np.linalg.inv(b)
        self._columns = [[float(v) for v in inv[:, k]] for k in range(4)]
        self.opposite = opposite_rotors(rotors)
        self.motors = len(rotors)
        self.saturated = False  # the last demand was scaled down to fit

    def pair_forces(self, thrust: float, torque: Vec) -> list[float]:
        """M^-1 [f_cmd; tau]: each opposite pair's net force along the pair's -z, in units of one
        rotor's full thrust; a demand beyond what a pair can give (+-1) keeps the collective and
        scales the torques down, then scales the whole down if the collective alone does not fit."""
        t, r, p, y = self._columns
        base = [thrust * t[i] for i in range(self.motors)]
        turn = [torque[0] * r[i] + torque[1] * p[i] + torque[2] * y[i] for i in range(self.motors)]
        k = 1.0
        for b, d in zip(base, turn):
            if abs(b + d) > 1.0 and d != 0.0:
                room = (1.0 - b) if d > 0 else (1.0 + b)
                k = min(k, max(room, 0.0) / abs(d))
        forces = [b + k * d for b, d in zip(base, turn)]
        peak = max(abs(f) for f in forces)
        self.saturated = k < 1.0 or peak > 1.0
        return [f / peak for f in forces] if peak > 1.0 else forces

    def share(self, forces: list[float], top: bool) -> list[float]:
        """This Cobot's rotor thrusts (0..1) for the pair forces: the top pushes the positive ones
        with its rotor i, the base the negative ones with the rotor opposite i; the other idles."""
        if top:
            return [max(f, 0.0) for f in forces]
        out = [0.0] * self.motors
        for i, f in enumerate(forces):
            out[self.opposite[i]] = max(-f, 0.0)
        return out


def flying_demand(thrust: float, torque: Vec, p: ParamStore) -> tuple[float, Vec]:
    """What one Cobot's control chain asks (tuned for one Cobot) as the pair's demand: twice the
    weight to carry, and the torque scaled by how much more inertia the pair has on each axis."""
    rp, yaw = p["SS_PAIR_J_RP"], p["SS_PAIR_J_Y"]
    return thrust * PAIR_COBOTS, (torque[0] * rp, torque[1] * rp, torque[2] * yaw)


PARAMS: list[ParamSpec] = [
    # Two 0.4 x 0.4 x 0.2 m boxes of 1.1 kg, their centres 0.1 m either side of the docking plane:
    # J_x = J_y = 2 (m (0.4^2 + 0.2^2) / 12 + m 0.1^2) = 3.2 single Cobots' J_x, J_z = 2 J_z.
    fparam("SS_PAIR_J_RP", 3.2, 1.0, 20.0, "", "Docked pair: roll and pitch inertia, in single Cobots'"),
    fparam("SS_PAIR_J_Y", 2.0, 1.0, 20.0, "", "Docked pair: yaw inertia, in single Cobots'"),
    fparam("SS_PAIR_TOUT", 1.0, 0.1, 10.0, "s", "Docked pair: the base holds its top Cobot's setpoint this long, then idles"),
]
