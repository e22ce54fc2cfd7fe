"""Titan geodesy: local ENU/NED offsets <-> planetocentric latitude, longitude, altitude.

Titan has no GNSS; the navigation fix and ground truth are still reported as latitude and
longitude (on a sphere of Titan's mean radius) so that ground-control programs expecting a
global position work unchanged. Distances in a swarm's area are a few km, where the local
tangent-plane (equirectangular) projection is exact to well under a millimetre per metre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TITAN_RADIUS_M = 2_574_700.0


@dataclass(frozen=True)
class GeoOrigin:
    lat_deg: float
    lon_deg: float
    alt_m: float
    radius_m: float = TITAN_RADIUS_M

    def to_global(self, north: float, east: float, up: float) -> tuple[float, float, float]:
        lat = self.lat_deg + math.degrees(north / self.radius_m)
        lon = self.lon_deg + math.degrees(east / (self.radius_m * math.cos(math.radians(self.lat_deg))))
        return lat, lon, self.alt_m + up

    def to_local(self, lat: float, lon: float, alt: float) -> tuple[float, float, float]:
        """(north, east, up) of a global position."""
        north = math.radians(lat - self.lat_deg) * self.radius_m
        east = math.radians(lon - self.lon_deg) * self.radius_m * math.cos(math.radians(self.lat_deg))
        return north, east, alt - self.alt_m


# Sotra Patera, Titan (planetocentric, east longitude): about 14.5 S, 40.0 W.
SOTRA_PATERA = GeoOrigin(-14.5, -40.0, 0.0)
