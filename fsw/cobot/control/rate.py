"""Body-rate PID (PX4 RateControl): rate error to normalized torque, D on the measurement.

As PX4, the integrator stops growing in the direction in which the allocation saturated (the
mixer could not give the torque), and its gain fades with large rate errors, so a saturated
manoeuvre does not wind it up into a bounce-back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec = tuple[float, float, float]

I_FADE_RATE = math.radians(400.0)  # PX4: the I gain fades out toward this rate error


@dataclass
class RateGains:
    p: Vec
    i: Vec
    d: Vec
    int_lim: Vec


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
        out = []
        for k in range(3):
            e = rate_sp[k] - rate[k]
            if integrate:
                ei = min(e, 0.0) if saturation[k] > 0 else max(e, 0.0) if saturation[k] < 0 else e
                fade = max(0.0, 1.0 - (e / I_FADE_RATE) ** 2)
                lim = g.int_lim[k]
                self.integral[k] = min(max(self.integral[k] + fade * g.i[k] * ei * dt, -lim), lim)
            derivative = (rate[k] - prev[k]) / dt
            out.append(g.p[k] * e + self.integral[k] - g.d[k] * derivative)
        self._prev = rate
        return (out[0], out[1], out[2])
