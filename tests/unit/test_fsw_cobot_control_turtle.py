"""Turning over with the rotors: the PD law's choice of side and direction, and the real turn in
pybullet (a shell tipped onto its back and righted again)."""

import math

import pytest

from fsw.cobot.control.turtle import ON_ITS_BACK, UPRIGHT, Turtle
from fsw.core.rotation import q_from_euler, q_to_euler
from tests.closed_loop import ClosedLoop

RIGHT_SIDE_Y = [0.1, -0.1, -0.1, 0.1]  # CA_ROTORn_PY of the Cobot
HOVER = 0.0068


def test_upright_it_pushes_with_forward_thrust_on_the_side_that_rises():
    t = Turtle(ON_ITS_BACK, HOVER, RIGHT_SIDE_Y)
    out = t.update(0, q_from_euler(-0.01, 0.0, 0.0), 0.0)  # leaning left: it turns on to the left
    assert out[0] > 0 and out[3] > 0 and out[1] == out[2] == 0.0  # the right side rises


def test_on_its_back_it_pushes_by_spinning_backwards():
    t = Turtle(UPRIGHT, HOVER, RIGHT_SIDE_Y)
    out = t.update(0, q_from_euler(math.radians(170), 0.0, 0.0), 0.0)
    assert min(out) < 0.0 and max(out) == 0.0
    assert sum(1 for o in out if o < 0) == 2


def test_it_never_pushes_more_than_most_of_its_weight():
    t = Turtle(UPRIGHT, HOVER, RIGHT_SIDE_Y)
    out = t.update(0, q_from_euler(0.0, 0.0, 0.0), 50.0)  # a wild rate asks for a huge torque
    per_rotor = max(o * o for o in out)
    assert per_rotor == pytest.approx(2 * 0.8 * HOVER)  # two rotors carry 0.8 of the weight


def test_still_at_the_target_for_half_a_second_is_done():
    t = Turtle(UPRIGHT, HOVER, RIGHT_SIDE_Y)
    level = q_from_euler(0.05, 0.0, 0.0)
    t.update(0, level, 0.0)
    assert not t.done
    t.update(400_000, level, 0.0)
    assert not t.done
    assert t.update(500_000, level, 0.0) == [0.0] * 4 and t.done


def run_turtle(cl, turtle, seconds):
    end = cl.time_usec + int(seconds * 1e6)
    while cl.time_usec < end and not turtle.done:
        step = cl.vehicle.sense(cl.time_usec, cl.dt_usec * 1e-6)
        cl.vehicle.set_controls(turtle.update(cl.time_usec, step.truth.q, step.truth.rates[0]), True)
        cl.vehicle.apply_controls(cl.dt_usec * 1e-6)
        cl.world.step()
        cl.time_usec += cl.dt_usec
    return turtle.done


def test_a_cobot_turns_onto_its_back_and_rights_itself_in_pybullet():
    cl = ClosedLoop()
    try:
        cl.run(1.0)
        assert run_turtle(cl, Turtle(ON_ITS_BACK, HOVER, RIGHT_SIDE_Y), 8.0)
        roll = q_to_euler(cl.vehicle.sense(cl.time_usec, 0.004).truth.q)[0]
        assert abs(abs(roll) - math.pi) < math.radians(12)
        assert cl.vehicle.state[0][2] < 0.15  # on the ground, resting on its dome
        assert run_turtle(cl, Turtle(UPRIGHT, HOVER, RIGHT_SIDE_Y), 8.0)
        roll = q_to_euler(cl.vehicle.sense(cl.time_usec, 0.004).truth.q)[0]
        assert abs(roll) < math.radians(12)
    finally:
        cl.close()
