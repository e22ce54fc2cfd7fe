"""Setpoint ramp: limited speed and acceleration, reaching the goal and stopping there."""

import math

import pytest

from fsw.cobot.control.trajectory import Ramp


def run(ramp, goal, v_max, acc, dt, max_steps=100_000):
    trace = []
    for _ in range(max_steps):
        prev_vel = list(ramp.vel)
        ramp.step(goal, v_max, acc, dt)
        trace.append((list(ramp.pos), list(ramp.vel), prev_vel))
        if list(ramp.pos) == list(goal) and all(v == 0 for v in ramp.vel):
            break
    return trace


@pytest.mark.parametrize("goal,v_max,acc,dt", [
    ((10.0,), 1.7, 1.0, 0.02), ((-5.0,), 1.0, 0.8, 0.004), ((50.0,), 3.0, 1.0, 0.1), ((0.1,), 1.7, 1.0, 0.02),
])
def test_reaches_goal_and_stops(goal, v_max, acc, dt):
    r = Ramp(1)
    r.reset((0.0,))
    trace = run(r, goal, v_max, acc, dt)
    assert r.pos == list(goal) and r.vel == [0.0]
    # not much slower than the time-optimal profile
    d = abs(goal[0])
    t_opt = 2 * math.sqrt(d / acc) if d < v_max ** 2 / acc else d / v_max + v_max / acc
    assert len(trace) * dt < 1.3 * t_opt + 0.5
    # it stays at the goal
    r.step(goal, v_max, acc, dt)
    assert r.pos == list(goal) and r.vel == [0.0]


@pytest.mark.parametrize("v_max,acc,dt", [(1.7, 1.0, 0.02), (2.0, 1.5, 0.02), (3.0, 1.0, 0.1)])
def test_respects_v_max_and_acceleration(v_max, acc, dt):
    r = Ramp(2)
    r.reset((0.0, 0.0))
    trace = run(r, (30.0, -40.0), v_max, acc, dt)
    speeds = [math.hypot(*v) for _, v, _ in trace]
    assert max(speeds) <= v_max + 1e-9
    assert max(speeds) == pytest.approx(v_max)  # cruises at v_max on a long leg
    # every step but the final snap onto the goal changes the velocity by at most acc * dt
    for _, v, pv in trace[:-1]:
        assert math.hypot(v[0] - pv[0], v[1] - pv[1]) <= acc * dt + 1e-9


def test_moves_along_the_straight_line():
    r = Ramp(2)
    r.reset((1.0, 1.0))
    trace = run(r, (4.0, 5.0), 1.7, 1.0, 0.02)
    for pos, _, _ in trace:
        # on the segment from (1, 1) to (4, 5): 4 (x - 1) = 3 (y - 1)
        assert 4 * (pos[0] - 1) == pytest.approx(3 * (pos[1] - 1), abs=1e-9)


def test_initial_velocity_is_braked_with_limited_acceleration():
    r = Ramp(1)
    r.reset((0.0,), (2.0,))  # moving away from the goal
    prev = 2.0
    for _ in range(20):
        r.step((0.0,), 1.7, 1.0, 0.02)
        assert abs(r.vel[0] - prev) <= 0.02 + 1e-12
        prev = r.vel[0]
    assert r.vel[0] < 2.0


def test_reset():
    r = Ramp(3)
    r.reset((1.0, 2.0, 3.0))
    assert r.pos == [1.0, 2.0, 3.0] and r.vel == [0.0, 0.0, 0.0]
    r.reset((0.0, 0.0, 0.0), (1.0, 0.0, -1.0))
    assert r.vel == [1.0, 0.0, -1.0]


def test_at_goal_does_nothing():
    r = Ramp(2)
    r.reset((3.0, 4.0))
    r.step((3.0, 4.0), 1.7, 1.0, 0.02)
    assert r.pos == [3.0, 4.0] and r.vel == [0.0, 0.0]
