"""The energy analysis against the flight software flying and rolling on the simulator's physics
(bench/energy_closed_loop.py, shortened: the bench runs 100 m and writes docs/energy.md)."""

import pytest

from bench.energy_closed_loop import C_RR, fly, roll
from ground.energy import flying_optimum, rolling_optimum


def test_a_cobot_flying_at_its_optimal_speed_draws_the_analysis_s_power():
    run = fly(30.0, flying_optimum().speed)
    assert run.speed == pytest.approx(flying_optimum().speed, rel=0.05)
    assert abs(run.error) <= 0.10, run


def test_the_docked_pair_rolling_at_its_optimal_speed_draws_the_analysis_s_power():
    run = roll(15.0, rolling_optimum(C_RR).speed)
    assert run.speed == pytest.approx(rolling_optimum(C_RR).speed, rel=0.05)
    assert abs(run.error) <= 0.10, run
