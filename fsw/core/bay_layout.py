"""Where the Home-base's charging bays stand round the lander, as the lander's design declares
them: both the simulator (which builds them) and the Home-base's flight software (which tells
the Cobots over MAVLink) take the layout from here, given the same count and radius.

Bay k (1..count) stands at `radius` from the lander's centre on a bearing of 45 degrees (north-
east) for the first and evenly round for the others, its plate's axis radial; its top is
PLATE_HEIGHT_M above the pad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FIRST_BEARING_DEG = 45.0
PLATE_HEIGHT_M = 0.03  # a raised pad under the steel plate


@dataclass(frozen=True)
class BaySite:
    """A bay's plate centre, metres east and north of the lander's centre, and its axis's bearing
    (radians clockwise from north)."""
    bay: int
    east: float
    north: float
    bearing: float


def bay_sites(count: int, radius: float) -> list[BaySite]:
    sites = []
    for i in range(count):
        bearing = math.radians(FIRST_BEARING_DEG) + 2 * math.pi * i / count
        sites.append(BaySite(i + 1, radius * math.sin(bearing), radius * math.cos(bearing), bearing))
    return sites
