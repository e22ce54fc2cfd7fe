"""Manual control: MANUAL_CONTROL decoding, input freshness, stick shaping and the manual modes' setpoints."""

import math

import pytest

from fsw.cobot.control.position import PositionController
from fsw.cobot.control.position import position_gains
from fsw.cobot.manual_control import (INT16_MAX, ManualFlight, ManualInput, Sticks, deadzone, expo, expo_deadzone,
                                      sticks_from_manual_control, superexpo)
from fsw.cobot.topics import AttitudeSetpoint, NavState, PositionSetpoint, RateSetpoint, VehicleState
from fsw.core.rotation import q_rotate, q_to_euler

NAN = float("nan")
DT = 0.02
EAST = math.pi / 2


def vs(pos=(0.0, 0.0, -5.0), vel=(0.0, 0.0, 0.0), yaw=0.0):
    return VehicleState(0, pos, vel, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, 0.0, 0.0, 100.0, True)


def is_nan(v):
    return all(math.isnan(x) for x in v)


@pytest.fixture
def flight(params):
    return ManualFlight(params)


def fly(flight, mode, sticks, state):
    flight.enter(mode, state)
    return flight.update(mode, sticks, state, DT)


# MANUAL_CONTROL decoding

def test_decode_axes_and_full_deflections():
    s = sticks_from_manual_control(1000, -1000, 1000, 1000)
    assert (s.pitch, s.roll, s.throttle, s.yaw) == (1.0, -1.0, 1.0, 1.0)
    assert sticks_from_manual_control(0, 0, 500, 0) == Sticks(0.0, 0.0, 0.0, 0.5)
    assert sticks_from_manual_control(0, 0, 0, 0).throttle == 0.0


def test_decode_mavsdk_scaling():
    """MAVSDK sends int16(value * 1000), throttle z in 0..1 as 0..1000."""
    s = sticks_from_manual_control(int(0.25 * 1000), int(-0.5 * 1000), int(0.75 * 1000), int(0.1 * 1000))
    assert (s.pitch, s.roll, s.throttle, s.yaw) == pytest.approx((0.25, -0.5, 0.75, 0.1))


def test_decode_clamps_out_of_range():
    s = sticks_from_manual_control(1500, -2000, -300, -32768)
    assert (s.pitch, s.roll, s.throttle, s.yaw) == (1.0, -1.0, 0.0, -1.0)
    assert sticks_from_manual_control(0, 0, 1200, 0).throttle == 1.0


def test_decode_int16_max_axis_is_centred():
    s = sticks_from_manual_control(INT16_MAX, INT16_MAX, INT16_MAX, INT16_MAX)
    assert s == Sticks(roll=0.0, pitch=0.0, yaw=0.0, throttle=0.5)
    assert sticks_from_manual_control(INT16_MAX, 400, 800, INT16_MAX) == Sticks(0.4, 0.0, 0.0, 0.8)


# Freshness (COM_RC_LOSS_T)

def test_no_input_is_not_fresh(params):
    assert not ManualInput(params).fresh(0)


def test_fresh_until_com_rc_loss_t(params):
    m = ManualInput(params)
    m.update(Sticks(pitch=0.3), 1_000_000)
    assert m.sticks == Sticks(pitch=0.3) and m.time_usec == 1_000_000
    assert m.fresh(1_500_000)
    assert not m.fresh(1_500_001)
    params.set("COM_RC_LOSS_T", 2.0)
    assert m.fresh(2_900_000)
    m.update(Sticks(), 5_000_000)
    assert m.fresh(6_000_000) and m.sticks == Sticks()


# Stick shaping (PX4 mathlib)

def test_deadzone_zeroes_the_centre_and_stays_continuous():
    assert deadzone(0.1, 0.1) == 0.0
    assert deadzone(0.55, 0.1) == pytest.approx(0.5)
    assert deadzone(-0.55, 0.1) == pytest.approx(-0.5)
    assert deadzone(1.0, 0.1) == 1.0 and deadzone(2.0, 0.1) == 1.0


def test_expo_and_superexpo():
    assert expo(0.5, 0.6) == pytest.approx(0.4 * 0.5 + 0.6 * 0.125)
    assert expo(-1.0, 0.6) == -1.0 and expo(0.5, 0.0) == 0.5
    assert superexpo(0.5, 0.0, 0.7) == pytest.approx(0.5 * 0.3 / 0.65)
    assert superexpo(1.0, 0.5, 0.7) == pytest.approx(1.0)
    assert expo_deadzone(0.55, 0.6, 0.1) == pytest.approx(expo(0.5, 0.6))


# POSCTL

def test_posctl_centred_holds_the_entry_position_and_heading(flight):
    sp = fly(flight, NavState.POSCTL, Sticks(), vs((1.0, 2.0, -3.0), yaw=0.7))
    assert isinstance(sp, PositionSetpoint)
    assert sp.pos == (1.0, 2.0, -3.0)
    assert sp.vel == (0.0, 0.0, 0.0)
    assert sp.yaw == 0.7 and sp.yaw_rate == 0.0
    assert is_nan(sp.acc)


def test_posctl_full_pitch_flies_north_at_vel_manual(flight, params):
    sp = fly(flight, NavState.POSCTL, Sticks(pitch=1.0), vs())
    assert params["MPC_VEL_MANUAL"] == 3.0
    assert sp.vel == pytest.approx((3.0, 0.0, 0.0))
    assert is_nan(sp.pos[:2]) and sp.pos[2] == -5.0
    assert fly(flight, NavState.POSCTL, Sticks(pitch=-1.0), vs()).vel[0] == pytest.approx(-3.0)


def test_posctl_roll_right_flies_east(flight):
    sp = fly(flight, NavState.POSCTL, Sticks(roll=1.0), vs())
    assert sp.vel == pytest.approx((0.0, 3.0, 0.0), abs=1e-12)


def test_posctl_sticks_are_in_the_heading_frame(flight):
    forward = fly(flight, NavState.POSCTL, Sticks(pitch=1.0), vs(yaw=EAST))
    assert forward.vel == pytest.approx((0.0, 3.0, 0.0), abs=1e-12)
    right = fly(flight, NavState.POSCTL, Sticks(roll=1.0), vs(yaw=EAST))
    assert right.vel == pytest.approx((-3.0, 0.0, 0.0), abs=1e-12)


def test_posctl_corner_stick_is_limited_to_vel_manual(flight):
    sp = fly(flight, NavState.POSCTL, Sticks(pitch=1.0, roll=1.0), vs())
    assert math.hypot(sp.vel[0], sp.vel[1]) == pytest.approx(3.0)
    assert sp.vel[0] == pytest.approx(sp.vel[1])


def test_posctl_deadzone_and_expo(flight, params):
    assert fly(flight, NavState.POSCTL, Sticks(pitch=0.09), vs()).pos == (0.0, 0.0, -5.0)
    sp = fly(flight, NavState.POSCTL, Sticks(pitch=0.55), vs())
    assert sp.vel[0] == pytest.approx(3.0 * (0.4 * 0.5 + 0.6 * 0.125))
    params.set("MPC_XY_MAN_EXPO", 0.0)
    params.set("MPC_HOLD_DZ", 0.0)
    assert fly(flight, NavState.POSCTL, Sticks(pitch=0.5), vs()).vel[0] == pytest.approx(1.5)


def test_posctl_locks_where_the_vehicle_has_slowed(flight):
    flight.enter(NavState.POSCTL, vs())
    flight.update(NavState.POSCTL, Sticks(pitch=1.0), vs((5.0, 0.0, -5.0), (2.0, 0.0, 0.0)), DT)
    braking = flight.update(NavState.POSCTL, Sticks(), vs((8.0, 0.0, -5.0), (2.0, 0.0, 0.0)), DT)
    assert is_nan(braking.pos[:2]) and braking.vel[:2] == (0.0, 0.0)
    slowed = flight.update(NavState.POSCTL, Sticks(), vs((9.0, 0.5, -5.0), (0.5, 0.1, 0.0)), DT)
    assert slowed.pos == (9.0, 0.5, -5.0)
    held = flight.update(NavState.POSCTL, Sticks(), vs((9.2, 0.5, -5.0), (0.1, 0.0, 0.0)), DT)
    assert held.pos == (9.0, 0.5, -5.0)


def test_posctl_throttle_up_climbs_down_descends(flight, params):
    up = fly(flight, NavState.POSCTL, Sticks(throttle=1.0), vs())
    assert up.vel[2] == -params["MPC_Z_VEL_MAX_UP"] == -2.0
    assert math.isnan(up.pos[2]) and up.pos[:2] == (0.0, 0.0)
    assert fly(flight, NavState.POSCTL, Sticks(throttle=0.0), vs()).vel[2] == params["MPC_Z_VEL_MAX_DN"] == 1.0


def test_yaw_stick_right_turns_clockwise_then_holds_the_new_heading(flight, params):
    flight.enter(NavState.POSCTL, vs(yaw=0.2))
    assert flight.update(NavState.POSCTL, Sticks(), vs(yaw=0.2), DT).yaw == 0.2
    turning = flight.update(NavState.POSCTL, Sticks(yaw=1.0), vs(yaw=0.3), DT)
    assert math.isnan(turning.yaw)
    assert params["MPC_MAN_Y_MAX"] == 100.0
    assert turning.yaw_rate == pytest.approx(math.radians(100.0))
    assert flight.update(NavState.POSCTL, Sticks(yaw=-0.5), vs(yaw=0.4), DT).yaw_rate < 0
    held = flight.update(NavState.POSCTL, Sticks(), vs(yaw=0.5), DT)
    assert held.yaw == 0.5 and held.yaw_rate == 0.0
    assert flight.update(NavState.POSCTL, Sticks(), vs(yaw=0.6), DT).yaw == 0.5


# ALTCTL

def test_altctl_centred_holds_altitude_with_no_horizontal_acceleration(flight):
    sp = fly(flight, NavState.ALTCTL, Sticks(), vs((1.0, 2.0, -3.0), yaw=0.2))
    assert isinstance(sp, PositionSetpoint)
    assert is_nan(sp.pos[:2]) and sp.pos[2] == -3.0
    assert is_nan(sp.vel[:2]) and sp.vel[2] == 0.0
    assert sp.acc[:2] == pytest.approx((0.0, 0.0)) and math.isnan(sp.acc[2])
    assert sp.yaw == 0.2


def test_altctl_full_pitch_is_g_tan_tilt_north(flight, params):
    sp = fly(flight, NavState.ALTCTL, Sticks(pitch=1.0), vs())
    a = params["SS_GRAVITY"] * math.tan(math.radians(params["MPC_MAN_TILT_MAX"]))
    assert sp.acc[:2] == pytest.approx((a, 0.0)) and a == pytest.approx(0.9467, abs=1e-4)


def test_altctl_full_stick_tilts_mpc_man_tilt_max_nose_down(flight, params):
    """Through the position controller: an acceleration-only axis tilts toward the stick."""
    state = vs()
    sp = fly(flight, NavState.ALTCTL, Sticks(pitch=1.0), state)
    out = PositionController(position_gains(params)).update(state.pos, state.vel, sp.pos, sp.vel, sp.yaw, DT, sp.acc)
    roll, pitch, _ = q_to_euler(out.q_sp)
    assert pitch == pytest.approx(-math.radians(35.0)) and roll == pytest.approx(0.0, abs=1e-12)
    thrust_dir = q_rotate(out.q_sp, (0.0, 0.0, -1.0))
    assert thrust_dir[0] > 0.5 and thrust_dir[1] == pytest.approx(0.0, abs=1e-12)


def test_altctl_heading_east_roll_right_accelerates_south(flight):
    sp = fly(flight, NavState.ALTCTL, Sticks(roll=1.0), vs(yaw=EAST))
    assert sp.acc[0] < -0.9 and sp.acc[1] == pytest.approx(0.0, abs=1e-12)


def test_altctl_throttle_deadzone_expo_and_limits(flight):
    assert fly(flight, NavState.ALTCTL, Sticks(throttle=0.54), vs()).pos[2] == -5.0
    sp = fly(flight, NavState.ALTCTL, Sticks(throttle=0.75), vs())
    shaped = (0.5 - 0.1) / 0.9
    assert sp.vel[2] == pytest.approx(-2.0 * (0.4 * shaped + 0.6 * shaped ** 3))
    assert math.isnan(sp.pos[2])
    assert fly(flight, NavState.ALTCTL, Sticks(throttle=1.0), vs()).vel[2] == -2.0


def test_altctl_relocks_altitude_after_the_climb_slows(flight):
    flight.enter(NavState.ALTCTL, vs())
    flight.update(NavState.ALTCTL, Sticks(throttle=1.0), vs((0.0, 0.0, -6.0), (0.0, 0.0, -2.0)), DT)
    assert math.isnan(flight.update(NavState.ALTCTL, Sticks(), vs((0.0, 0.0, -7.0), (0.0, 0.0, -1.0)), DT).pos[2])
    assert flight.update(NavState.ALTCTL, Sticks(), vs((0.0, 0.0, -7.2), (0.0, 0.0, -0.3)), DT).pos[2] == -7.2


# STABILIZED and MANUAL

@pytest.mark.parametrize("mode", [NavState.STABILIZED, NavState.MANUAL])
def test_stabilized_centred_is_level_at_hover_thrust(flight, params, mode):
    sp = fly(flight, mode, Sticks(), vs(yaw=1.2))
    assert isinstance(sp, AttitudeSetpoint)
    assert q_to_euler(sp.q) == pytest.approx((0.0, 0.0, 1.2), abs=1e-12)
    assert sp.thrust == pytest.approx(params["MPC_THR_HOVER"])
    assert sp.yaw_rate == 0.0


def test_stabilized_pitch_forward_is_nose_down_toward_the_heading(flight):
    sp = fly(flight, NavState.STABILIZED, Sticks(pitch=1.0), vs())
    assert q_to_euler(sp.q) == pytest.approx((0.0, -math.radians(35.0), 0.0), abs=1e-12)
    thrust_dir = q_rotate(sp.q, (0.0, 0.0, -1.0))
    assert thrust_dir[0] == pytest.approx(math.sin(math.radians(35.0)))
    east = fly(flight, NavState.STABILIZED, Sticks(pitch=1.0), vs(yaw=EAST))
    assert q_rotate(east.q, (0.0, 0.0, -1.0))[:2] == pytest.approx((0.0, math.sin(math.radians(35.0))), abs=1e-12)


def test_stabilized_roll_right_banks_right(flight):
    sp = fly(flight, NavState.STABILIZED, Sticks(roll=1.0), vs())
    assert q_to_euler(sp.q) == pytest.approx((math.radians(35.0), 0.0, 0.0), abs=1e-12)
    assert q_rotate(sp.q, (0.0, 0.0, -1.0))[1] > 0.5


def test_stabilized_corner_stick_is_limited_to_max_tilt(flight):
    sp = fly(flight, NavState.STABILIZED, Sticks(roll=1.0, pitch=1.0), vs())
    tilt = math.acos(q_rotate(sp.q, (0.0, 0.0, 1.0))[2])
    assert tilt == pytest.approx(math.radians(35.0))


def test_stabilized_yaw_stick_integrates_the_heading(flight):
    flight.enter(NavState.STABILIZED, vs(yaw=0.5))
    for _ in range(10):
        sp = flight.update(NavState.STABILIZED, Sticks(yaw=1.0), vs(yaw=0.5), 0.1)
    assert sp.yaw_rate == pytest.approx(math.radians(100.0))
    assert q_to_euler(sp.q)[2] == pytest.approx(0.5 + math.radians(100.0))
    held = flight.update(NavState.STABILIZED, Sticks(), vs(yaw=0.5), 0.1)
    assert q_to_euler(held.q)[2] == pytest.approx(0.5 + math.radians(100.0)) and held.yaw_rate == 0.0


def test_stabilized_low_throttle_realigns_the_heading(flight):
    flight.enter(NavState.STABILIZED, vs(yaw=0.0))
    sp = flight.update(NavState.STABILIZED, Sticks(yaw=1.0, throttle=0.0), vs(yaw=-0.3), 1.0)
    assert q_to_euler(sp.q)[2] == pytest.approx(-0.3)


def test_throttle_curve_puts_hover_at_mid_stick(flight, params):
    lo, hover, hi = params["MPC_MANTHR_MIN"], params["MPC_THR_HOVER"], params["MPC_THR_MAX"]
    thrust = {t: fly(flight, NavState.STABILIZED, Sticks(throttle=t), vs()).thrust for t in (0.0, 0.25, 0.5, 0.75, 1.0)}
    assert thrust[0.0] == pytest.approx(lo) and thrust[0.5] == pytest.approx(hover) and thrust[1.0] == pytest.approx(hi)
    assert thrust[0.25] == pytest.approx((lo + hover) / 2) and thrust[0.75] == pytest.approx((hover + hi) / 2)
    assert lo < hover < hi
    params.set("MPC_THR_CURVE", 1)
    assert fly(flight, NavState.STABILIZED, Sticks(), vs()).thrust == pytest.approx((lo + hi) / 2)


# ACRO

def test_acro_centred_is_zero_rates_at_hover_thrust(flight, params):
    sp = fly(flight, NavState.ACRO, Sticks(), vs())
    assert isinstance(sp, RateSetpoint)
    assert sp.rates == (0.0, 0.0, 0.0)
    assert sp.thrust == pytest.approx(params["MPC_THR_HOVER"])


def test_acro_full_sticks_give_max_rates_frd(flight, params):
    params.set("MC_ACRO_R_MAX", 200.0)
    sp = fly(flight, NavState.ACRO, Sticks(roll=1.0, pitch=1.0, yaw=1.0), vs())
    assert sp.rates == pytest.approx((math.radians(200.0), -math.radians(100.0), math.radians(100.0)))


def test_acro_superexpo(flight, params):
    params.set("MC_ACRO_SUPEXPO", 0.7)
    params.set("MC_ACRO_EXPO_Y", 1.0)
    sp = fly(flight, NavState.ACRO, Sticks(roll=0.5, pitch=-0.5, yaw=0.5), vs())
    rate = math.radians(100.0) * 0.5 * 0.3 / 0.65
    assert sp.rates == pytest.approx((rate, rate, math.radians(100.0) * 0.125))


def test_non_manual_mode_is_refused(flight):
    with pytest.raises(ValueError):
        flight.update(NavState.AUTO_LOITER, Sticks(), vs(), DT)
