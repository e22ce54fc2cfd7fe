"""Body-rate PID (PX4 RateControl): rate error to normalized torque, D on the measurement.

As PX4, the integrator stops growing in the direction in which the allocation saturated (the
mixer could not give the torque), and its gain fades with large rate errors, so a saturated
manoeuvre does not wind it up into a bounce-back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.params import ParamSpec, ParamStore, fparam

Vec = tuple[float, float, float]

I_FADE_RATE = math.radians(400.0)  # PX4: the I gain fades out toward this rate error


@dataclass
class RateGains:
    p: Vec
    i: Vec
    d: Vec
    int_lim: Vec


def per_axis(p: ParamStore, name: str) -> Vec:
    """The roll, pitch and yaw parameters of a pattern such as "MC_{}RATE_P"."""
    return float(p[name.format("ROLL")]), float(p[name.format("PITCH")]), float(p[name.format("YAW")])


def rate_gains(p: ParamStore) -> RateGains:
    return RateGains(
        p=per_axis(p, "MC_{}RATE_P"),
        i=per_axis(p, "MC_{}RATE_I"),
        d=per_axis(p, "MC_{}RATE_D"),
        int_lim=(p["MC_RR_INT_LIM"], p["MC_PR_INT_LIM"], p["MC_YR_INT_LIM"]),
    )


class RateController:
    def __init__(self, gains: RateGains):
        self.gains = gains
        self.integral = [0.0, 0.0, 0.0]
        self._prev: Vec | None = None

    def reset(self) -> None:
        self.integral = [0.0, 0.0, 0.0]
        self._prev = None

    def update(self, rate: Vec, rate_sp: Vec, dt: float, integrate: bool,
               saturation: tuple[int, int, int] = (0, 0, 0)) -> Vec:
        """`saturation` per axis: +1 the last torque was cut short upward, -1 downward, 0 not."""
        g = self.gains
        prev = self._prev if self._prev is not None else rate
        self._prev = rate
        # one call per axis with constant indices: compiled, a tuple indexed by a variable is
        # boxed into a new Python tuple at every access
        p, i, d, lim = g.p, g.i, g.d, g.int_lim
        return (self._axis(0, rate[0] - prev[0], rate_sp[0] - rate[0], p[0], i[0], d[0], lim[0], dt, integrate, saturation[0]),
                self._axis(1, rate[1] - prev[1], rate_sp[1] - rate[1], p[1], i[1], d[1], lim[1], dt, integrate, saturation[1]),
                self._axis(2, rate[2] - prev[2], rate_sp[2] - rate[2], p[2], i[2], d[2], lim[2], dt, integrate, saturation[2]))

    def _axis(self, k: int, change: float, e: float, p: float, i: float, d: float, lim: float, dt: float,
              integrate: bool, saturation: int) -> float:
        """Axis k's torque from its rate error `e` and the measurement's `change` since the last step."""
        if integrate:
            ei = min(e, 0.0) if saturation > 0 else max(e, 0.0) if saturation < 0 else e
            fade = max(0.0, 1.0 - (e / I_FADE_RATE) ** 2)
            self.integral[k] = min(max(self.integral[k] + fade * i * ei * dt, -lim), lim)
        return p * e + self.integral[k] - d * change / dt


PARAMS: list[ParamSpec] = [
    # Rate loop: with T/W near 50 the torque per unit output is about 4x PX4's reference quad.
    fparam("MC_ROLLRATE_P", 0.04, 0.0, 1.0, "", "Roll rate P gain (normalized torque per rad/s)"),
    fparam("MC_ROLLRATE_I", 0.04, 0.0, 1.0, "", "Roll rate I gain"),
    fparam("MC_ROLLRATE_D", 0.0006, 0.0, 0.1, "", "Roll rate D gain"),
    fparam("MC_PITCHRATE_P", 0.04, 0.0, 1.0, "", "Pitch rate P gain"),
    fparam("MC_PITCHRATE_I", 0.04, 0.0, 1.0, "", "Pitch rate I gain"),
    fparam("MC_PITCHRATE_D", 0.0006, 0.0, 0.1, "", "Pitch rate D gain"),
    fparam("MC_YAWRATE_P", 0.2, 0.0, 5.0, "", "Yaw rate P gain"),
    fparam("MC_YAWRATE_I", 0.1, 0.0, 5.0, "", "Yaw rate I gain"),
    fparam("MC_YAWRATE_D", 0.0, 0.0, 1.0, "", "Yaw rate D gain"),
    fparam("MC_RR_INT_LIM", 0.3, 0.0, 1.0, "", "Roll rate integrator limit"),
    fparam("MC_PR_INT_LIM", 0.3, 0.0, 1.0, "", "Pitch rate integrator limit"),
    fparam("MC_YR_INT_LIM", 0.3, 0.0, 1.0, "", "Yaw rate integrator limit"),
]
