"""Control allocation: collective thrust and body torques to four motor outputs.

The effectiveness matrix is the report's M ("Torque allocation strategy"), built from the
rotor geometry (CA_ROTORn_PX/PY/KM) and normalized so that a torque of 1 on an axis is what the
rotors on one side give at full thrust, and a collective thrust of 1 is every rotor at full
thrust. Desaturation follows PX4's airmode for roll and pitch: the collective shifts to keep
the roll/pitch torque, then yaw is reduced until every output fits in [0, 1]. Outputs are the
square root of normalized thrust (thrust is quadratic in rotor speed, THR_MDL_FAC = 1).
"""

from __future__ import annotations

import math

import numpy as np
from fsw.core.params import ParamSpec, ParamStore, fparam, iparam

Rotor = tuple[float, float, float]  # x, y (FRD, m), moment coefficient (signed)


def rotors(p: ParamStore) -> list[Rotor]:
    """The rotor geometry CA_ROTORn_*, as many rotors as it declares."""
    count = sum(1 for name in p.names() if name.startswith("CA_ROTOR") and name.endswith("_PX"))
    return [(p[f"CA_ROTOR{i}_PX"], p[f"CA_ROTOR{i}_PY"], p[f"CA_ROTOR{i}_KM"]) for i in range(count)]


def effectiveness(rotors: list[Rotor]) -> np.ndarray:
    """Rows: collective, roll, pitch, yaw; columns: normalized rotor thrusts."""
    rows = np.array([
        [1.0] * len(rotors),
        [-y for _, y, _ in rotors],
        [x for x, _, _ in rotors],
        [km for _, _, km in rotors],
    ])
    rows[0] /= len(rotors)
    for axis in (1, 2, 3):
        scale = rows[axis][rows[axis] > 0].sum()
        if scale <= 0:
            raise ValueError("rotor geometry gives no torque on an axis")
        rows[axis] /= scale
    return rows


class Mixer:
    def __init__(self, rotors: list[Rotor], airmode: bool = False):
        self.airmode = airmode
        self.saturation = (0, 0, 0)  # per axis, of the last mix: the sign of a torque that was cut
        b = effectiveness(rotors)
        if abs(np.linalg.det(b)) < 1e-9:
            raise ValueError("rotor geometry gives a singular effectiveness matrix")
        inv = np.linalg.inv(b)
        self.motors = len(rotors)
        self._thrust = [float(v) for v in inv[:, 0]]
        self._roll = [float(v) for v in inv[:, 1]]
        self._pitch = [float(v) for v in inv[:, 2]]
        self._yaw = [float(v) for v in inv[:, 3]]

    def mix(self, thrust: float, roll: float, pitch: float, yaw: float) -> list[float]:
        """Normalized thrust per rotor, each in [0, 1]."""
        n = self.motors
        rp_cut = False
        t = [thrust * self._thrust[i] + roll * self._roll[i] + pitch * self._pitch[i] for i in range(n)]
        lo, hi = min(t), max(t)
        if hi - lo > 1.0:  # not even the whole range holds the torque: scale it down
            rp_cut = True
            k = 1.0 / (hi - lo)
            t = [thrust * self._thrust[i] + k * (ti - thrust * self._thrust[i]) for i, ti in enumerate(t)]
            lo, hi = min(t), max(t)
        if lo < 0.0:
            if self.airmode:
                t = [ti - lo for ti in t]
            else:  # scale roll and pitch down until the lowest rotor is at zero
                base = [thrust * self._thrust[i] for i in range(n)]
                k = min((b / (b - ti) for b, ti in zip(base, t) if ti < 0.0), default=1.0)
                t = [b + k * (ti - b) for b, ti in zip(base, t)]
                rp_cut = True
        elif hi > 1.0:
            t = [ti - (hi - 1.0) for ti in t]
        y = [yaw * self._yaw[i] for i in range(n)]
        k = 1.0
        for ti, yi in zip(t, y):
            if ti + yi > 1.0 and yi > 0:
                k = min(k, (1.0 - ti) / yi)
            elif ti + yi < 0.0 and yi < 0:
                k = min(k, -ti / yi)
        k = max(k, 0.0)
        self.saturation = (sign(roll) if rp_cut else 0, sign(pitch) if rp_cut else 0, sign(yaw) if k < 1.0 else 0)
        return [min(max(ti + k * yi, 0.0), 1.0) for ti, yi in zip(t, y)]


def sign(x: float) -> int:
    return (x > 0) - (x < 0)


def thrust_to_output(thrust: float) -> float:
    return math.sqrt(max(thrust, 0.0))


PARAMS: list[ParamSpec] = [
    # Control allocation geometry (PX4 CA_ROTORn_*), FRD, numbered as the report's matrix M.
    fparam("CA_ROTOR0_PX", -0.1, -1.0, 1.0, "m", "Rotor 1 position x (rear right)"),
    fparam("CA_ROTOR0_PY", 0.1, -1.0, 1.0, "m", "Rotor 1 position y"),
    fparam("CA_ROTOR0_KM", -0.0102, -1.0, 1.0, "m", "Rotor 1 moment coefficient k_tau (sign: spin direction)"),
    fparam("CA_ROTOR1_PX", -0.1, -1.0, 1.0, "m", "Rotor 2 position x (rear left)"),
    fparam("CA_ROTOR1_PY", -0.1, -1.0, 1.0, "m", "Rotor 2 position y"),
    fparam("CA_ROTOR1_KM", 0.0102, -1.0, 1.0, "m", "Rotor 2 moment coefficient"),
    fparam("CA_ROTOR2_PX", 0.1, -1.0, 1.0, "m", "Rotor 3 position x (front left)"),
    fparam("CA_ROTOR2_PY", -0.1, -1.0, 1.0, "m", "Rotor 3 position y"),
    fparam("CA_ROTOR2_KM", -0.0102, -1.0, 1.0, "m", "Rotor 3 moment coefficient"),
    fparam("CA_ROTOR3_PX", 0.1, -1.0, 1.0, "m", "Rotor 4 position x (front right)"),
    fparam("CA_ROTOR3_PY", 0.1, -1.0, 1.0, "m", "Rotor 4 position y"),
    fparam("CA_ROTOR3_KM", 0.0102, -1.0, 1.0, "m", "Rotor 4 moment coefficient"),
    iparam("MC_AIRMODE", 0, 0, 1, "", "Airmode: raise the collective to keep roll/pitch torque (PX4 default off)"),
]
