"""Body-rate PID (PX4 RateControl): rate error to normalized torque, D on the measurement."""

from __future__ import annotations

from dataclasses import dataclass

Vec = tuple[float, float, float]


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

    def update(self, rate: Vec, rate_sp: Vec, dt: float, integrate: bool) -> Vec:
        g = self.gains
        prev = self._prev if self._prev is not None else rate
        out = []
        for k in range(3):
            e = rate_sp[k] - rate[k]
            if integrate:
                lim = g.int_lim[k]
                self.integral[k] = min(max(self.integral[k] + g.i[k] * e * dt, -lim), lim)
            derivative = (rate[k] - prev[k]) / dt
            out.append(g.p[k] * e + self.integral[k] - g.d[k] * derivative)
        self._prev = rate
        return (out[0], out[1], out[2])
