"""Terrain near the Home-base: a flat landing pad blending into gentle, seeded hills.

The heightmap is a plain numpy grid (ENU, metres) so that spawn heights, tests and the radio
model can query it without pybullet; `world.py` turns the same grid into a heightfield body.
"""

from __future__ import annotations

import math

import numpy as np


class Terrain:
    def __init__(self, size_m: float = 256.0, resolution_m: float = 1.0, amplitude_m: float = 0.6,
                 pad_radius_m: float = 30.0, seed: int = 1):
        n = int(round(size_m / resolution_m)) + 1
        self.n = n
        self.resolution = resolution_m
        self.half = (n - 1) * resolution_m / 2
        axis = np.linspace(-self.half, self.half, n)
        x, y = np.meshgrid(axis, axis, indexing="xy")  # heights[row=y][col=x]
        rng = np.random.default_rng(seed)
        h = np.zeros_like(x)
        for _ in range(6):  # a few long, low undulations: slopes stay within a few degrees
            wavelength = rng.uniform(40.0, 120.0)
            angle = rng.uniform(0, math.pi)
            phase = rng.uniform(0, 2 * math.pi)
            k = 2 * math.pi / wavelength
            h += np.sin(k * (x * math.cos(angle) + y * math.sin(angle)) + phase)
        h *= amplitude_m / 6 ** 0.5
        r = np.hypot(x, y)
        blend = np.clip((r - pad_radius_m) / max(pad_radius_m, 1.0), 0.0, 1.0)
        self.heights = h * (3 * blend**2 - 2 * blend**3)  # smoothstep from the pad to the hills

    def height_at(self, x: float, y: float) -> float:
        """Bilinear height at world (east, north); outside the map the edge height continues."""
        fx = (min(max(x, -self.half), self.half) + self.half) / self.resolution
        fy = (min(max(y, -self.half), self.half) + self.half) / self.resolution
        i0, j0 = min(int(fx), self.n - 2), min(int(fy), self.n - 2)
        tx, ty = fx - i0, fy - j0
        h = self.heights
        top = h[j0, i0] * (1 - tx) + h[j0, i0 + 1] * tx
        bottom = h[j0 + 1, i0] * (1 - tx) + h[j0 + 1, i0 + 1] * tx
        return float(top * (1 - ty) + bottom * ty)
