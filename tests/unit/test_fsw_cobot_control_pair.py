"""The docked pair's allocation against the report's M and its (n1, n5) rule, and its frames."""

import itertools

import numpy as np
import pytest

from fsw.core.params import ParamStore
from fsw.core.rotation import q_from_axes, q_from_euler, q_rotate
from fsw.cobot.control.allocation import rotors
from fsw.cobot.control.pair import PairMixer, flying_demand, opposite_rotors, pair_attitude, pair_rates
from fsw.cobot.params import ALL

P = ParamStore(ALL)
ROTORS = rotors(P)
C = 0.1  # the report's c = a / sqrt(2): the rotors' offset along x and y
K_TAU = abs(ROTORS[0][2])


def report_m() -> np.ndarray:
    """The report's M ("Torque allocation strategy"): [f_cmd; tau] = M [f_A f_B f_C f_D]."""
    return np.array([[1, 1, 1, 1], [-C, C, C, -C], [-C, -C, C, C], [-K_TAU, K_TAU, -K_TAU, K_TAU]])


def test_each_of_the_top_s_rotors_has_the_base_rotor_at_its_mirror_image_opposite_it():
    assert opposite_rotors(ROTORS) == [1, 0, 3, 2]
    for i, j in enumerate(opposite_rotors(ROTORS)):
        assert ROTORS[i][0] == ROTORS[j][0] and ROTORS[i][1] == -ROTORS[j][1]


def test_a_geometry_without_mirror_rotors_is_refused():
    with pytest.raises(ValueError):
        opposite_rotors([(0.1, 0.1, 0.01), (0.1, -0.2, -0.01), (-0.1, 0.1, 0.01), (-0.1, -0.1, -0.01)])


DEMANDS = [(0.0, (0.002, 0.0, 0.0)), (0.0, (0.0, -0.003, 0.0)), (0.0, (0.001, 0.002, 0.0005)),
           (0.02, (0.003, -0.001, 0.0002)), (0.0, (-0.004, 0.0, 0.0))]


@pytest.mark.parametrize("thrust,torque", DEMANDS)
def test_the_pair_forces_solve_the_report_s_m_and_one_rotor_of_each_pair_gives_its_force(thrust, torque):
    mixer = PairMixer(ROTORS)
    forces = mixer.pair_forces(thrust, torque)
    top, base = mixer.share(forces, top=True), mixer.share(forces, top=False)
    f_max = 1.0  # in units of one rotor's full thrust
    f_pairs = np.array([top[i] - base[j] for i, j in enumerate(opposite_rotors(ROTORS))]) * f_max
    # the demand in physical units: collective 1 = four rotors; torque 1 = one side's two rotors x arm c
    wanted = np.array([thrust * 4, torque[0] * 2 * C, torque[1] * 2 * C, torque[2] * 2 * K_TAU])
    assert report_m() @ f_pairs == pytest.approx(wanted, abs=1e-12)
    for i, j in enumerate(opposite_rotors(ROTORS)):  # the (n1, n5) rule: one of the two idles
        assert top[i] == 0.0 or base[j] == 0.0
        assert (top[i] > 0) == (forces[i] > 0) and (base[j] > 0) == (forces[i] < 0)


def test_pure_torque_leaves_no_net_thrust_and_a_pure_roll_torque_no_yaw_from_identical_spins():
    mixer = PairMixer(ROTORS)
    forces = mixer.pair_forces(0.0, (0.002, 0.0, 0.0))
    assert sum(forces) == pytest.approx(0.0, abs=1e-15)
    top, base = mixer.share(forces, True), mixer.share(forces, False)
    # identical Cobots: a pair's two rotors turn the same way, so their reaction torques add
    yaw = sum(km * (top[i] + base[j]) for i, (j, (_, _, km)) in enumerate(zip(opposite_rotors(ROTORS), ROTORS)))
    assert yaw == pytest.approx(0.0, abs=1e-15)


def test_a_demand_beyond_a_pair_s_force_keeps_the_collective_and_scales_the_torque():
    mixer = PairMixer(ROTORS)
    forces = mixer.pair_forces(0.5, (2.0, 0.0, 0.0))
    assert mixer.saturated and max(abs(f) for f in forces) == pytest.approx(1.0)
    assert sum(forces) / 4 == pytest.approx(0.5)
    mixer.pair_forces(0.1, (0.01, 0.0, 0.0))
    assert not mixer.saturated


@pytest.mark.parametrize("roll,pitch,yaw", list(itertools.product((0.0, 0.7, -2.5), (0.0, 0.4), (0.0, 1.9))))
def test_the_base_s_own_attitude_and_rates_give_the_pair_s_frame(roll, pitch, yaw):
    q_top = q_from_euler(roll, pitch, yaw)
    # the base's body is the top's turned a half turn about x: its y and z point the other way
    q_base = q_from_axes(q_rotate(q_top, (1.0, 0.0, 0.0)), q_rotate(q_top, (0.0, -1.0, 0.0)), q_rotate(q_top, (0.0, 0.0, -1.0)))
    q_pair = pair_attitude(q_base, top=False)
    for v in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.3, -0.2, 0.9)):
        assert q_rotate(q_pair, v) == pytest.approx(q_rotate(q_top, v), abs=1e-9)
    assert pair_attitude(q_top, top=True) == q_top
    assert pair_rates((0.1, 0.2, 0.3), top=False) == (0.1, -0.2, -0.3)
    assert pair_rates((0.1, 0.2, 0.3), top=True) == (0.1, 0.2, 0.3)


def test_one_cobot_s_demand_becomes_the_pair_s_weight_and_inertia():
    thrust, torque = flying_demand(0.01, (0.1, -0.2, 0.3), P)
    assert thrust == pytest.approx(0.02)
    assert torque == pytest.approx((0.1 * 3.2, -0.2 * 3.2, 0.3 * 2.0))
