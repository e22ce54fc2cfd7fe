"""Setpoint ramp for auto modes: moves a position setpoint toward its goal with limited speed
and acceleration, braking on sqrt(2 a d) so it stops on the goal (the discrete step overshoots by
millimetres to a couple of centimetres before the final snap), and gives
the velocity feed-forward that goes with it."""

from __future__ import annotations

import math


class Ramp:
    """One axis group (the horizontal plane, or the vertical axis) of a setpoint."""

    def __init__(self, dims: int):
        self.dims = dims
        self.pos: list[float] = [0.0] * dims
        self.vel: list[float] = [0.0] * dims

    def reset(self, pos: tuple[float, ...], vel: tuple[float, ...] | None = None) -> None:
        self.pos = list(pos)
        self.vel = list(vel) if vel is not None else [0.0] * self.dims

    def step(self, goal: tuple[float, ...], v_max: float, acc: float, dt: float) -> None:
        err = [goal[k] - self.pos[k] for k in range(self.dims)]
        dist = math.sqrt(sum(e * e for e in err))
        speed = min(v_max, math.sqrt(2.0 * acc * dist)) if dist > 1e-9 else 0.0
        want = [speed * e / dist if dist > 1e-9 else 0.0 for e in err]
        dv = [want[k] - self.vel[k] for k in range(self.dims)]
        dv_norm = math.sqrt(sum(d * d for d in dv))
        limit = acc * dt
        if dv_norm > limit:
            dv = [d * limit / dv_norm for d in dv]
        self.vel = [self.vel[k] + dv[k] for k in range(self.dims)]
        for k in range(self.dims):
            self.pos[k] += self.vel[k] * dt
        if dist < 1e-3 and math.sqrt(sum(v * v for v in self.vel)) < acc * dt:
            self.pos = list(goal)
            self.vel = [0.0] * self.dims
