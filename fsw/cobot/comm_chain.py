"""Comm-chain stations (MAV_CMD_SS_COMM_CHAIN): where each Cobot of a relay chain into a cave
holds, and the route that gets it there without cutting through a wall.

The path is a straight line on the cave's axis (heading clockwise from north, from the entrance
inward) that starts `approach` m in front of the entrance, outside, where a relay sees both the
Home-base and down the tube. Station k (1 = the mouth ... n = the deepest) is (k - 1) x spacing
along the path from its start, so neighbours in the chain are `spacing` apart. The route goes to
the path's start first, so that the Cobot enters on the axis, then through the entrance to the
station. Positions are local (north, east) in metres; pure functions, no state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Point = tuple[float, float]


@dataclass(frozen=True)
class Station:
    depth: float  # metres into the cave from the entrance; negative in front of it
    route: tuple[Point, ...]  # local (north, east) points to fly in order; the station is the last


def chain_problem(place: float, spacing: float, altitude: float, heading: float, approach: float) -> str:
    """Why these parameters describe no station ('' when they do)."""
    if not math.isfinite(place) or place < 1 or place != round(place):
        return f"station {place:g} is not 1, 2, ..."
    if not math.isfinite(spacing) or spacing <= 0:
        return f"spacing {spacing:g} m is not positive"
    if not math.isfinite(altitude) or altitude <= 0:
        return f"altitude {altitude:g} m is not above home"
    if not math.isfinite(heading):
        return "heading is not finite"
    if not math.isfinite(approach) or approach < 0:
        return f"approach {approach:g} m is not 0 or more"
    return ""


def station(entrance: Point, heading_deg: float, place: int, spacing: float, approach: float) -> Station:
    """Station `place` of the chain whose path starts `approach` m in front of `entrance`."""
    h = math.radians(heading_deg)

    def on_axis(along: float) -> Point:
        return entrance[0] + along * math.cos(h), entrance[1] + along * math.sin(h)

    depth = (place - 1) * spacing - approach
    stops = [-approach] + ([0.0] if depth > 0 else []) + [depth]
    alongs = [a for i, a in enumerate(stops) if i == 0 or a != stops[i - 1]]
    return Station(depth, tuple(on_axis(a) for a in alongs))
