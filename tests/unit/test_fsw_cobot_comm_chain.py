"""Comm-chain stations: where each place of the chain holds, and the route that reaches it."""

import math

import pytest

from fsw.cobot.comm_chain import chain_problem, station

# the default lava tube in local (north, east) around the world origin: entrance at 60 S, 70 E, heading west
ENTRANCE = (-60.0, 70.0)
WEST = 270.0


def close(points, expected):
    return len(points) == len(expected) and all(math.dist(p, q) < 1e-9 for p, q in zip(points, expected))


def test_the_first_place_holds_at_the_start_of_the_path_in_front_of_the_entrance():
    s = station(ENTRANCE, WEST, 1, 55.0, 15.0)
    assert s.depth == -15.0
    assert close(s.route, [(-60.0, 85.0)])


def test_a_place_inside_is_reached_through_the_start_and_the_entrance():
    s = station(ENTRANCE, WEST, 4, 55.0, 15.0)
    assert s.depth == 150.0
    assert close(s.route, [(-60.0, 85.0), ENTRANCE, (-60.0, -80.0)])


def test_neighbours_are_one_spacing_apart_along_the_heading():
    holds = [station(ENTRANCE, 30.0, k, 40.0, 5.0).route[-1] for k in range(1, 6)]
    for a, b in zip(holds, holds[1:]):
        assert math.dist(a, b) == pytest.approx(40.0)
        assert math.degrees(math.atan2(b[1] - a[1], b[0] - a[0])) == pytest.approx(30.0)


def test_a_station_still_outside_skips_the_entrance():
    s = station((0.0, 0.0), 0.0, 2, 3.0, 10.0)  # 7 m in front of the entrance
    assert s.depth == -7.0
    assert close(s.route, [(-10.0, 0.0), (-7.0, 0.0)])


def test_without_an_approach_the_path_starts_at_the_entrance():
    assert close(station((0.0, 0.0), 90.0, 1, 20.0, 0.0).route, [(0.0, 0.0)])
    assert close(station((0.0, 0.0), 90.0, 3, 20.0, 0.0).route, [(0.0, 0.0), (0.0, 40.0)])


def test_valid_parameters_have_no_problem():
    assert chain_problem(3, 55.0, 1.75, 270.0, 15.0) == ""
    assert chain_problem(1, 0.1, 0.1, -90.0, 0.0) == ""


@pytest.mark.parametrize("args,reason", [
    ((0, 50, 2, 0, 5), "station 0 is not 1, 2, ..."),
    ((2.5, 50, 2, 0, 5), "station 2.5 is not 1, 2, ..."),
    ((math.nan, 50, 2, 0, 5), "station nan is not 1, 2, ..."),
    ((2, 0, 2, 0, 5), "spacing 0 m is not positive"),
    ((2, math.inf, 2, 0, 5), "spacing inf m is not positive"),
    ((2, 50, 0, 0, 5), "altitude 0 m is not above home"),
    ((2, 50, math.nan, 0, 5), "altitude nan m is not above home"),
    ((2, 50, 2, math.nan, 5), "heading is not finite"),
    ((2, 50, 2, 0, -1), "approach -1 m is not 0 or more"),
    ((2, 50, 2, 0, math.nan), "approach nan m is not 0 or more"),
])
def test_bad_parameters_name_the_problem(args, reason):
    assert chain_problem(*args) == reason
