"""Ground-truth estimator: local NED around the first position, validity, yaw."""

import math

import pytest

from fsw.cobot.estimator import GroundTruthEstimator
from fsw.core.geo import SOTRA_PATERA
from fsw.core.rotation import q_from_euler
from hil.contract import ImuSample, SensorStep, TruthState

IMU = ImuSample((0, 0, -1.352), (0, 0, 0), (0.5, 0, 0.2), 1467.0, 0.0, -179.0)


def step(t, north=0.0, east=0.0, up=0.0, q=(1.0, 0.0, 0.0, 0.0), vel=(0.1, 0.2, -0.3), rates=(0.01, 0.02, 0.03)):
    lat, lon, alt = SOTRA_PATERA.to_global(north, east, up)
    return SensorStep(t, IMU, TruthState(q, rates, lat, lon, alt, vel, (0, 0, 0)), None, None)


def test_origin_is_first_position():
    est = GroundTruthEstimator()
    s = est.update(step(1, 10.0, 20.0, 1.0))
    assert est.origin.lat_deg == s.lat and est.origin.alt_m == pytest.approx(1.0)
    assert s.pos == pytest.approx((0, 0, 0), abs=1e-9)
    assert s.valid


def test_local_ned_offsets():
    est = GroundTruthEstimator()
    est.update(step(0, 10.0, 20.0, 1.0))
    s = est.update(step(4000, 13.0, 16.0, 3.5))
    # NED: down is minus up; the origin moved 10 m north, so east scales by a slightly different cos(lat)
    assert s.pos == pytest.approx((3.0, -4.0, -2.5), abs=1e-4)
    assert s.time_usec == 4000
    assert s.vel == (0.1, 0.2, -0.3) and s.rates == (0.01, 0.02, 0.03)


def test_yaw_and_attitude_pass_through():
    est = GroundTruthEstimator()
    q = q_from_euler(0.1, -0.2, 2.0)
    s = est.update(step(0, q=q))
    assert s.q == q
    assert s.yaw == pytest.approx(2.0)


def test_invalid_on_non_finite():
    est = GroundTruthEstimator()
    est.update(step(0))
    bad = step(1)
    bad.truth.lat_deg = math.nan
    assert est.update(bad).valid is False
