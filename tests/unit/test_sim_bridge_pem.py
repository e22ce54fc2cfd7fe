"""The docking magnets: the force law, capture within centimetres, and the dock's joint limit."""

import math

import pytest

from sim_bridge.pem import (
    CAPTURE_RANGE_M, PEM_COUNT, Dock, PemSpec, funnel_guides, pull, seated,
)

SPEC = PemSpec()
TITAN_G = 1.352
COBOT_KG = 1.1


def test_an_unpowered_pem_holds_15_n_at_contact_and_a_powered_one_about_none():
    assert pull(0.0, False, SPEC) == pytest.approx(15.0)
    assert pull(0.0, True, SPEC) == pytest.approx(0.0, abs=1e-9)


def test_the_pull_falls_off_steeply_with_the_gap():
    forces = [pull(g, False, SPEC) for g in (0.0, 0.003, 0.01, 0.03)]
    assert forces == sorted(forces, reverse=True)
    assert forces[1] == pytest.approx(15.0 / 4)  # a quarter at g0
    assert PEM_COUNT * forces[2] == pytest.approx(9.59, abs=0.01)


def test_capture_happens_within_a_few_centimetres():
    weight = COBOT_KG * TITAN_G
    assert PEM_COUNT * pull(0.03, False, SPEC) == pytest.approx(weight, rel=0.05)  # holds its weight at 3 cm
    assert PEM_COUNT * pull(0.05, False, SPEC) < 0.5 * weight  # not at 5 cm
    assert pull(CAPTURE_RANGE_M, False, SPEC) == 0.0


def test_the_funnels_catch_an_offset_and_seat_only_centred_and_square():
    assert seated(0.004, math.radians(5), 0.001, SPEC)
    assert not seated(0.01, 0.0, 0.001, SPEC) and funnel_guides(0.01, SPEC)  # caught, not yet centred
    assert not funnel_guides(0.09, SPEC) and not seated(0.09, 0.0, 0.001, SPEC)  # too far off to the side
    assert not funnel_guides(0.003, SPEC)  # centred already
    assert not seated(0.0, math.radians(15), 0.001, SPEC)  # too skewed
    assert not seated(0.0, 0.0, 0.01, SPEC)  # not down yet


def test_the_dock_holds_up_to_the_engaged_magnets_force():
    dock = Dock(SPEC, [False] * PEM_COUNT)
    assert dock.strength_n() == pytest.approx(180.0)
    assert not dock.separates(179.0, 0.0)
    assert dock.separates(181.0, 0.0)
    assert not dock.separates(-500.0, 0.0)  # pressed together it holds whatever the magnets do


def test_powered_magnets_release_the_dock():
    dock = Dock(SPEC, [True] * 6 + [False] * 6)
    assert dock.engaged == 6 and dock.strength_n() == pytest.approx(90.0)
    assert dock.separates(100.0, 0.0)
    released = Dock(SPEC, [True] * PEM_COUNT)
    assert released.separates(0.0, 0.0) and not released.separates(-1.0, 0.0)


def test_the_funnels_carry_shear_up_to_their_limit():
    dock = Dock(SPEC, [False] * PEM_COUNT)
    assert not dock.separates(0.0, SPEC.shear_n - 1)
    assert dock.separates(0.0, SPEC.shear_n + 1)


def test_only_powered_magnets_draw_power():
    assert Dock(SPEC, [False] * PEM_COUNT).power_w() == 0.0
    assert Dock(SPEC, [True] * PEM_COUNT).power_w() == pytest.approx(PEM_COUNT * SPEC.powered_w)
