"""Titan geodesy: local <-> global on Titan's mean radius."""

import math
import random

import pytest

from fsw.core.geo import SOTRA_PATERA, TITAN_RADIUS_M, GeoOrigin


def test_origin_maps_to_zero():
    assert SOTRA_PATERA.to_global(0, 0, 0) == (-14.5, -40.0, 0.0)
    assert SOTRA_PATERA.to_local(-14.5, -40.0, 0.0) == (0.0, 0.0, 0.0)


def test_titan_radius():
    assert TITAN_RADIUS_M == pytest.approx(2_574_700, rel=1e-4)
    assert SOTRA_PATERA.radius_m == TITAN_RADIUS_M


def test_one_degree_of_latitude_on_titan():
    # a degree of latitude on Titan is 2 pi R / 360, about 44.94 km (Earth: 111 km)
    o = GeoOrigin(0.0, 0.0, 0.0)
    north, east, up = o.to_local(1.0, 0.0, 0.0)
    assert north == pytest.approx(2 * math.pi * TITAN_RADIUS_M / 360, rel=1e-12)
    assert north == pytest.approx(44_937, abs=5)
    assert east == 0.0 and up == 0.0


def test_east_shrinks_with_cos_latitude():
    o = GeoOrigin(60.0, 10.0, 0.0)
    _, east, _ = o.to_local(60.0, 11.0, 0.0)
    assert east == pytest.approx(0.5 * 2 * math.pi * TITAN_RADIUS_M / 360, rel=1e-9)


def test_directions():
    lat, lon, alt = SOTRA_PATERA.to_global(100.0, 0.0, 0.0)
    assert lat > -14.5 and lon == -40.0
    lat, lon, alt = SOTRA_PATERA.to_global(0.0, 100.0, 5.0)
    assert lon > -40.0 and lat == -14.5 and alt == 5.0


def test_round_trip_random():
    rng = random.Random(3)
    for origin in (SOTRA_PATERA, GeoOrigin(45.0, 170.0, -300.0), GeoOrigin(-80.0, 0.0, 1000.0)):
        for _ in range(200):
            n, e, u = (rng.uniform(-5000, 5000) for _ in range(3))
            back = origin.to_local(*origin.to_global(n, e, u))
            assert back == pytest.approx((n, e, u), abs=1e-6)


def test_round_trip_global_first():
    lat, lon, alt = -14.4987, -40.0031, 12.5
    g = SOTRA_PATERA.to_global(*SOTRA_PATERA.to_local(lat, lon, alt))
    assert g == pytest.approx((lat, lon, alt), abs=1e-12)


def test_distance_consistent_with_radius():
    # 1 km north is 1000 / R radians of latitude
    lat, _, _ = SOTRA_PATERA.to_global(1000.0, 0.0, 0.0)
    assert math.radians(lat - SOTRA_PATERA.lat_deg) * TITAN_RADIUS_M == pytest.approx(1000.0, abs=1e-6)
