"""A straight lava tube: pure geometry, shared by the world (its boxes), the terrain (kept flat under
it) and the radio model (which nodes are inside).

Frame of the tube: `along` from the middle of the entrance inward (heading, clockwise from north),
`across` to the left of that direction, `up` from the floor, which is at ground level (up = 0, the
level of the landing pad). The interior is 0..length along, +-width/2 across, 0..height up. Walls,
roof, floor and the closed far end are `wall` thick, so the entrance is the only opening.

Default layout (sim_bridge/params.py, CAVE): entrance at 70 E, -60 N, heading 270 (west), 180 m
long, 5 m wide, 3.5 m high: the interior spans 70..-110 E, -62.5..-57.5 N, and with its walls the
tube covers 70..-111 E, -63.5..-56.5 N, 56.5 m from the Home-base at its nearest, clear of the
30 m pad and of the spawn rows (5..19 N, then -5..-19 N), inside the default 256 m terrain grid. The
Home-base stands beside the tube, 60 m north of its axis and 70 m along it, so the north wall
hides every point of the interior from it; only about 4 m or more in front of the entrance can
a radio see both the Home-base and into the tube.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

Vec = tuple[float, float, float]


@dataclass(frozen=True)
class Box:
    """A static box of the tube: centre (ENU), size (along, across, up), yaw (ENU, from east)."""

    centre: Vec
    size: Vec
    yaw: float


@dataclass(frozen=True)
class Cave:
    entrance_east: float
    entrance_north: float
    length: float
    width: float
    height: float
    heading: float  # degrees clockwise from north, from the entrance inward
    wall: float = 1.0

    @classmethod
    def from_params(cls, p: Mapping[str, float]) -> Cave | None:
        """The cave the SIM_CAVE_* parameters declare, or None when SIM_CAVE_EN is 0."""
        if not p["SIM_CAVE_EN"]:
            return None
        return cls(p["SIM_CAVE_E"], p["SIM_CAVE_N"], p["SIM_CAVE_LEN"], p["SIM_CAVE_W"], p["SIM_CAVE_H"],
                   p["SIM_CAVE_HDG"])

    @property
    def _axis(self) -> tuple[float, float]:
        """(east, north) unit vector of the along direction."""
        h = math.radians(self.heading)
        return math.sin(h), math.cos(h)

    def local(self, east, north):
        """(along, across) of world (east, north); works on floats and numpy arrays alike."""
        ae, an = self._axis
        de, dn = east - self.entrance_east, north - self.entrance_north
        return de * ae + dn * an, dn * ae - de * an

    def world(self, along: float, across: float = 0.0, up: float = 0.0) -> Vec:
        """World (east, north, up) of a point given in the tube's frame."""
        ae, an = self._axis
        return (self.entrance_east + along * ae - across * an, self.entrance_north + along * an + across * ae, up)

    def contains(self, point: Vec) -> bool:
        """Whether a point is in the tube's interior (a radio there propagates as in a cave)."""
        along, across = self.local(point[0], point[1])
        return 0.0 <= along <= self.length and abs(across) <= self.width / 2 and 0.0 <= point[2] <= self.height

    def footprint_distance(self, east, north):
        """Horizontal distance to the tube's outer footprint (0 on it); numpy arrays welcome."""
        along, across = self.local(east, north)
        da = np.maximum(np.maximum(-along, along - (self.length + self.wall)), 0.0)
        dc = np.maximum(np.abs(across) - (self.width / 2 + self.wall), 0.0)
        return np.hypot(da, dc)

    def extent(self) -> float:
        """The largest |east| or |north| of the footprint: how far the terrain must reach."""
        hw = self.width / 2 + self.wall
        corners = [self.world(a, c) for a in (0.0, self.length + self.wall) for c in (-hw, hw)]
        return max(max(abs(e), abs(n)) for e, n, _ in corners)

    def boxes(self) -> list[Box]:
        """Floor (top at ground level), two walls, roof and far end, in the tube's frame."""
        outer_len, outer_w, w = self.length + self.wall, self.width + 2 * self.wall, self.wall
        side = self.width / 2 + w / 2
        parts = [  # (along centre, across centre, up centre), (along, across, up) size
            ((outer_len / 2, 0.0, -w / 2), (outer_len, outer_w, w)),
            ((outer_len / 2, side, self.height / 2), (outer_len, w, self.height)),
            ((outer_len / 2, -side, self.height / 2), (outer_len, w, self.height)),
            ((outer_len / 2, 0.0, self.height + w / 2), (outer_len, outer_w, w)),
            ((self.length + w / 2, 0.0, self.height / 2), (w, self.width, self.height)),
        ]
        yaw = math.radians(90.0 - self.heading)
        return [Box(self.world(*centre), size, yaw) for centre, size in parts]
