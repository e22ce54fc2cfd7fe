"""The estimator flying the pybullet Cobot on the simulator's noisy sensors (tests/closed_loop.py):
the estimate the controllers fly on stays close to ground truth in hover and in a step."""

import math

import pytest

from tests.closed_loop import ClosedLoop
from tests.unit.test_fsw_cobot_estimator import attitude_error_deg, tilt_error_deg
from tests.unit.test_fsw_cobot_flight import take_off


@pytest.fixture
def cl():
    loop = ClosedLoop()
    yield loop
    loop.close()


class Worst:
    """The largest estimate-minus-truth errors seen, sampled every step."""

    def __init__(self, cl):
        self.cl = cl
        self.pos = self.vel = self.att = self.tilt = 0.0
        self.unhealthy: set[str] = set()

    def __call__(self) -> bool:
        est, s = self.cl.fsw.estimator, self.cl.fsw.state.latest
        truth = est.truth
        self.pos = max(self.pos, math.dist(s.pos, truth.pos))
        self.vel = max(self.vel, math.dist(s.vel, truth.vel))
        self.att = max(self.att, attitude_error_deg(s.q, truth.q))
        self.tilt = max(self.tilt, tilt_error_deg(s.q, truth.q))
        h = est.health
        self.unhealthy |= {name for name in ("gyro", "accel", "mag", "baro", "fix", "attitude", "altitude", "position")
                           if not getattr(h, name)}
        if not s.valid:
            self.unhealthy.add("valid")
        return False


def test_hover_estimate_tracks_ground_truth(cl):
    take_off(cl)
    cl.run(2.0)
    worst = Worst(cl)
    cl.run(20.0, until=worst)
    assert abs(cl.altitude - cl.fsw_params["MIS_TAKEOFF_ALT"]) < 0.3
    assert worst.pos < 0.1  # the fix is good to 3 cm; 0.3 m is the controllers' tolerance
    assert worst.vel < 0.05
    assert worst.att < 3.0  # the heading, from Titan's weak field
    assert worst.tilt < 1.0
    assert not worst.unhealthy


def test_step_estimate_tracks_ground_truth(cl):
    """A 3 m step tilts the Cobot to about 30 deg: the tilt reference must not take the
    manoeuvre's acceleration for gravity."""
    take_off(cl)
    cl.run(2.0)
    x, y, z = cl.fsw.state.latest.pos
    cl.fsw.navigator.hold_at((x + 3.0, y), z)
    worst = Worst(cl)
    cl.run(12.0, until=worst)
    assert cl.fsw.estimator.truth.pos[0] - x == pytest.approx(3.0, abs=0.3)
    assert worst.pos < 0.1
    assert worst.vel < 0.08
    assert worst.tilt < 1.5
    assert worst.att < 3.0
    assert not worst.unhealthy
