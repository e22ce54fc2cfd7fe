"""Terrain near the Home-base: a flat landing pad blending into gentle, seeded hills.

The heightmap is a plain numpy grid (ENU, metres) so that spawn heights, tests and the radio
model can query it without pybullet; `world.py` turns the same grid into a heightfield body.
Flat areas (the cave's footprint) are kept at ground level (0) like the pad, so that a tube built
of boxes sits level on the ground; the hills blend in over `FLAT_BLEND_M` around them.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable

import numpy as np

DEFAULT_SIZE_M = 256.0
FLAT_BLEND_M = 30.0

DistanceField = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (east, north) grids -> metres


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return 3 * t**2 - 2 * t**3


class Terrain:
    def __init__(self, size_m: float = DEFAULT_SIZE_M, resolution_m: float = 1.0, amplitude_m: float = 0.6,
                 pad_radius_m: float = 30.0, seed: int = 1, flat: Iterable[DistanceField] = ()):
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
        h *= _smoothstep((np.hypot(x, y) - pad_radius_m) / max(pad_radius_m, 1.0))  # pad to hills
        for distance in flat:  # level one cell beyond the area, so interpolation is level on all of it
            h *= _smoothstep((distance(x, y) - resolution_m) / FLAT_BLEND_M)
        self.heights = h

    def flat_half_side(self) -> float:
        """Half the side of the largest square around the origin, on grid lines, where every height
        is exactly ground level (the pad; all of it when the terrain has no hills), 0 if none."""
        c = (self.n - 1) // 2  # the origin's grid index
        k = 0
        while k < c and not self.heights[c - k - 1:c + k + 2, c - k - 1:c + k + 2].any():
            k += 1
        return k * self.resolution

    def level_radius(self) -> float:
        """Radius of the disc around the origin above which the surface is exactly ground level:
        every cell it touches has only level corners (inf when there are no hills)."""
        rows, cols = np.nonzero(self.heights)
        if not len(rows):
            return math.inf
        nearest = float(np.hypot(cols * self.resolution - self.half, rows * self.resolution - self.half).min())
        return max(0.0, nearest - self.resolution * math.sqrt(2) - 1e-9)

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
