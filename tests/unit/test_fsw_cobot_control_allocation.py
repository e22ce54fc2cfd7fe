"""Control allocation: effectiveness matrix, mixing signs, saturation handling."""

import random

import numpy as np
import pytest

from fsw.cobot.control.allocation import Mixer, effectiveness, thrust_to_output
from fsw.cobot.control.allocation import rotors
from fsw.cobot.params import ALL
from fsw.core.params import ParamStore


@pytest.fixture
def geometry():
    return rotors(ParamStore(ALL))


@pytest.fixture
def mixer(geometry):
    return Mixer(geometry)


def report_m(c, k):
    """The report's allocation matrix M (rows after the collective: roll, pitch, yaw)."""
    return np.array([
        [1, 1, 1, 1],
        [-c, c, c, -c],
        [-c, -c, c, c],
        [-k, k, -k, k],
    ], dtype=float)


def test_geometry_is_the_report_layout(geometry):
    # rotor 1 rear right, 2 rear left, 3 front left, 4 front right; 1 and 3 one way, 2 and 4 the other
    (x1, y1, k1), (x2, y2, k2), (x3, y3, k3), (x4, y4, k4) = geometry
    assert x1 < 0 < y1 and x2 < 0 and y2 < 0 and x3 > 0 > y3 and x4 > 0 and y4 > 0
    assert k1 == k3 < 0 < k2 == k4


@pytest.mark.parametrize("c,k", [(0.1, 0.0102), (0.25, 0.02), (0.05, 0.5)])
def test_effectiveness_is_normalized_report_m(c, k):
    geo = [(-c, c, -k), (-c, -c, k), (c, -c, -k), (c, c, k)]
    b = effectiveness(geo)
    m = report_m(c, k)
    expected = np.array([row / row[row > 0].sum() for row in m])
    assert np.allclose(b, expected)
    assert np.allclose(b[0], 0.25)
    assert np.allclose(b[1:], np.sign(m[1:]) * 0.5)  # one side at full thrust gives a torque of 1


def test_effectiveness_of_param_geometry(geometry):
    assert np.allclose(effectiveness(geometry), np.array([row / row[row > 0].sum() for row in report_m(0.1, 0.0102)]))


def test_degenerate_geometry_refused():
    with pytest.raises(ValueError):
        effectiveness([(0.0, 0.1, 0.01), (0.0, -0.1, -0.01), (0.0, -0.1, 0.01), (0.0, 0.1, -0.01)])  # no pitch arm
    with pytest.raises(ValueError):
        Mixer([(-0.1, 0.1, -0.01), (-0.1, -0.1, 0.01), (0.1, -0.1, 0.01), (0.1, 0.1, -0.01)])  # yaw row = roll row: singular


@pytest.mark.parametrize("thrust", [0.0, 0.0068, 0.3, 0.5, 1.0])
def test_pure_thrust_equal_outputs(mixer, thrust):
    out = mixer.mix(thrust, 0, 0, 0)
    assert out == pytest.approx([thrust] * 4)


def test_positive_roll_raises_left_rotors(mixer, geometry):
    out = mixer.mix(0.5, 0.1, 0, 0)
    for (_, y, _), t in zip(geometry, out):
        assert (t > 0.5) == (y < 0)
    assert sum(out) == pytest.approx(2.0)


def test_positive_pitch_raises_front_rotors(mixer, geometry):
    out = mixer.mix(0.5, 0, 0.1, 0)
    for (x, _, _), t in zip(geometry, out):
        assert (t > 0.5) == (x > 0)
    assert sum(out) == pytest.approx(2.0)


def test_yaw_sign_follows_km(mixer, geometry):
    out = mixer.mix(0.5, 0, 0, 0.1)
    for (_, _, km), t in zip(geometry, out):
        assert (t > 0.5) == (km > 0)
    assert sum(out) == pytest.approx(2.0)


def test_unsaturated_mix_inverts_effectiveness(mixer, geometry):
    b = effectiveness(geometry)
    rng = random.Random(7)
    for _ in range(200):
        u = (rng.uniform(0.3, 0.7), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1))
        out = np.array(mixer.mix(*u))
        assert np.allclose(b @ out, u, atol=1e-12)


def test_outputs_always_in_unit_range(mixer):
    rng = random.Random(8)
    for _ in range(5000):
        u = (rng.uniform(-0.2, 1.2), rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2))
        out = mixer.mix(*u)
        assert len(out) == 4
        assert all(0.0 <= t <= 1.0 for t in out), (u, out)


def test_airmode_keeps_roll_pitch_torque_at_low_thrust_by_raising_collective(geometry):
    b = effectiveness(geometry)
    mixer = Mixer(geometry, airmode=True)
    rng = random.Random(9)
    for _ in range(300):
        thrust = rng.uniform(0.0, 0.02)
        roll, pitch = rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)
        out = np.array(mixer.mix(thrust, roll, pitch, 0.0))
        achieved = b @ out
        assert achieved[1] == pytest.approx(roll, abs=1e-12)
        assert achieved[2] == pytest.approx(pitch, abs=1e-12)
        assert achieved[0] >= thrust - 1e-12  # the collective only went up
        assert min(out) == pytest.approx(0.0, abs=1e-12) or achieved[0] == pytest.approx(thrust)


def test_without_airmode_low_thrust_keeps_the_collective_and_cuts_roll_pitch(mixer, geometry):
    """PX4's default (MC_AIRMODE 0): the collective never rises; the torque keeps its direction."""
    b = effectiveness(geometry)
    rng = random.Random(10)
    for _ in range(300):
        thrust = rng.uniform(0.001, 0.02)
        roll, pitch = rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)
        out = np.array(mixer.mix(thrust, roll, pitch, 0.0))
        achieved = b @ out
        assert achieved[0] == pytest.approx(thrust, abs=1e-12)
        assert min(out) >= -1e-12
        cut = mixer.saturation[:2] != (0, 0)
        if cut:
            assert min(out) == pytest.approx(0.0, abs=1e-12)
            assert mixer.saturation[:2] == (np.sign(roll), np.sign(pitch))
            k = achieved[1] / roll
            assert 0 <= k < 1 and achieved[2] == pytest.approx(k * pitch, abs=1e-12)
        else:
            assert achieved[1:3] == pytest.approx([roll, pitch], abs=1e-12)


def test_no_saturation_reported_for_a_mix_that_fits(mixer):
    mixer.mix(0.5, 0.01, -0.01, 0.01)
    assert mixer.saturation == (0, 0, 0)


def test_yaw_saturation_reported(mixer):
    mixer.mix(0.05, 0.0, 0.0, -0.5)
    assert mixer.saturation == (0, 0, -1)


def test_high_thrust_keeps_roll_pitch_torque_by_lowering_collective(mixer, geometry):
    b = effectiveness(geometry)
    out = np.array(mixer.mix(0.99, 0.1, -0.05, 0.0))
    achieved = b @ out
    assert achieved[1:3] == pytest.approx([0.1, -0.05])
    assert achieved[0] < 0.99
    assert max(out) == pytest.approx(1.0)


def test_yaw_reduced_first_roll_kept(mixer, geometry):
    b = effectiveness(geometry)
    out = np.array(mixer.mix(0.05, 0.05, 0.0, 0.5))
    achieved = b @ out
    assert achieved[1] == pytest.approx(0.05)
    assert 0 < achieved[3] < 0.5  # yaw kept in sign, reduced in size


def test_excess_torque_scaled_keeps_direction(mixer, geometry):
    b = effectiveness(geometry)
    out = np.array(mixer.mix(0.5, 1.5, 0.75, 0.0))
    achieved = b @ out
    assert achieved[1] > 0 and achieved[2] > 0
    assert achieved[1] / achieved[2] == pytest.approx(2.0)
    assert max(out) - min(out) == pytest.approx(1.0)


@pytest.mark.parametrize("t,out", [(0.0, 0.0), (0.25, 0.5), (1.0, 1.0), (-0.1, 0.0)])
def test_thrust_to_output_sqrt(t, out):
    assert thrust_to_output(t) == pytest.approx(out)
