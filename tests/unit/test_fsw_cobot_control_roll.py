"""Rolling control: the PI on the pair's rates, its turn torque, and the rates for a velocity."""

import math

import pytest

from fsw.core.rotation import q_from_euler
from fsw.cobot.control.roll import (
    RollController, RollGains, Steering, parking_rate, rates_for_velocity, roll_angle, rolling_direction,
)

GAINS = RollGains(roll_p=0.002, roll_i=0.004, roll_lim=0.01, turn_p=0.01, turn_i=0.01, turn_lim=0.08)
AXIS_EAST = q_from_euler(0.0, 0.0, math.pi / 2)  # lying top up, its axis (x) pointing east
STEER = Steering(radius=0.2, heading_p=1.0, turn_max=0.3, park_p=1.0, park_rate=1.0)


def test_a_positive_rate_about_the_axis_rolls_the_axle_to_the_right_of_the_axis():
    assert rolling_direction(q_from_euler(0.0, 0.0, 0.0)) == pytest.approx((0.0, 1.0))  # axis north: east
    assert rolling_direction(AXIS_EAST) == pytest.approx((-1.0, 0.0))  # axis east: south
    for roll in (0.4, 2.0, -2.9):  # the direction does not turn as the pair rolls
        assert rolling_direction(q_from_euler(roll, 0.0, math.pi / 2)) == pytest.approx((-1.0, 0.0))


def test_the_roll_angle_is_how_far_it_rolled_from_top_up():
    for roll in (0.0, 0.5, -1.2, 3.0):
        assert roll_angle(q_from_euler(roll, 0.0, 0.3)) == pytest.approx(roll)
    assert parking_rate(q_from_euler(0.5, 0.0, 0.0), STEER) == pytest.approx(-0.5)
    assert parking_rate(q_from_euler(-2.5, 0.0, 0.0), STEER) == pytest.approx(1.0)  # limited


def test_a_velocity_along_the_rolling_direction_rolls_at_speed_over_radius_without_turning():
    roll, turn = rates_for_velocity((-0.2, 0.0), AXIS_EAST, STEER)
    assert roll == pytest.approx(1.0) and turn == 0.0
    roll, turn = rates_for_velocity((0.2, 0.0), AXIS_EAST, STEER)  # behind: rolls backwards
    assert roll == pytest.approx(-1.0) and turn == 0.0
    roll, turn = rates_for_velocity((-0.2, 0.2 * math.tan(math.radians(7.0))), AXIS_EAST, STEER)
    assert turn == 0.0  # within HEADING_TOL: no turning


def test_a_velocity_a_little_off_the_rolling_direction_is_turned_onto_rolling():
    error = math.radians(15.0)
    roll, turn = rates_for_velocity((-0.2 * math.cos(error), 0.2 * math.sin(error)), AXIS_EAST, STEER)
    assert turn == pytest.approx(-error)  # counter-clockwise seen from above
    assert roll == pytest.approx(0.2 * math.cos(error) / 0.2)


def test_a_large_turn_first_rolls_the_pair_onto_its_side_and_turns_it_there():
    roll, turn = rates_for_velocity((-0.2, 0.2), AXIS_EAST, STEER)  # south-east: 45 deg to turn
    assert turn == pytest.approx(-0.3)  # limited
    assert roll == pytest.approx(1.0)  # toward a side (from 0, the +90 deg one), limited
    on_side = q_from_euler(math.radians(-80.0), 0.0, math.pi / 2)
    roll, turn = rates_for_velocity((-0.2, 0.2), on_side, STEER)
    assert roll == pytest.approx(-math.radians(10.0)) and turn == pytest.approx(-0.3)
    roll, turn = rates_for_velocity((0.0, 0.2), AXIS_EAST, STEER)  # east: along the axis
    assert abs(turn) == pytest.approx(0.3)
    assert rates_for_velocity((0.0, 0.0), AXIS_EAST, STEER) == (0.0, 0.0)


def test_the_rate_pi_gives_a_pure_roll_torque_and_integrates_toward_its_limit():
    c = RollController(GAINS)
    torque = c.update(AXIS_EAST, (0.0, 0.0, 0.0), 1.0, 0.0, 0.1)
    assert torque == pytest.approx((0.002 + 0.0004, 0.0, 0.0))
    for _ in range(1000):
        torque = c.update(AXIS_EAST, (0.0, 0.0, 0.0), 1.0, 0.0, 0.1)
    assert torque[0] == pytest.approx(0.01)  # SS_ROLL_LIM
    c.reset()
    assert c.update(AXIS_EAST, (1.0, 0.0, 0.0), 1.0, 0.0, 0.1) == (0.0, 0.0, 0.0)


def test_the_turn_torque_goes_on_the_pair_s_y_by_the_share_of_it_along_the_vertical():
    c = RollController(GAINS)
    assert c.update(AXIS_EAST, (0.0, 0.0, 0.0), 0.0, 0.2, 0.1)[1] == pytest.approx(0.0)  # y horizontal: none
    c.reset()
    side = q_from_euler(math.pi / 2, 0.0, 0.0)  # rolled a quarter turn: its y points down
    torque = c.update(side, (0.0, 0.0, 0.0), 0.0, 0.2, 0.1)
    assert torque[1] == pytest.approx(0.01 * 0.2 + 0.01 * 0.2 * 0.1)  # all of it
    assert torque[2] == 0.0  # the M's yaw row is not asked (identical spins do not give it)
    c.reset()
    turning = c.update(side, (0.0, 0.2, 0.0), 0.0, 0.2, 0.1)  # turning at the rate asked: nothing
    assert turning == pytest.approx((0.0, 0.0, 0.0))
