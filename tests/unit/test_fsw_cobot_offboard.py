"""Offboard setpoints: type masks, frames, refusals, attitude and rate targets, freshness."""

import math

import pytest

from fsw.cobot.offboard import (
    ACC_IGNORE, ATT_ATTITUDE_IGNORE, ATT_RATES_IGNORE, ATT_THRUST_IGNORE, FORCE_SET, POS_IGNORE, VEL_IGNORE,
    YAW_IGNORE, YAW_RATE_IGNORE, OffboardError, OffboardInput,
)
from fsw.cobot.topics import AttitudeSetpoint, PositionSetpoint, RateSetpoint, VehicleState
from fsw.core.mavlink import mav
from fsw.core.rotation import q_from_euler

S = 1_000_000
NAN = math.nan
NAN3 = (NAN, NAN, NAN)
LOCAL, LOCAL_OFFSET = mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED
BODY, BODY_OFFSET = mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED
POS, VEL, ACC = (1.0, 2.0, -3.0), (0.5, -0.25, 0.1), (0.2, 0.3, -0.4)
HERE = (10.0, 20.0, -5.0)
EAST = math.pi / 2  # heading east: body forward = east, body right = south


def state(yaw=0.0, pos=HERE):
    return VehicleState(0, pos, (0.0, 0.0, 0.0), q_from_euler(0.0, 0.0, yaw), (0.0, 0.0, 0.0), yaw, 0.0, 0.0, 0.0, True)


def same(a, b, tol=1e-9):
    """Tuples equal component-wise, NaN equal to NaN."""
    return len(a) == len(b) and all(
        (math.isnan(x) and math.isnan(y)) or (not math.isnan(x) and not math.isnan(y) and abs(x - y) <= tol)
        for x, y in zip(a, b))


@pytest.fixture
def ob(params):
    return OffboardInput(params)


def target(ob, mask, frame=LOCAL, vehicle=None, pos=POS, vel=VEL, acc=ACC, yaw=0.3, yaw_rate=0.1, now=0):
    ob.position_target(now, frame, mask, pos, vel, acc, yaw, yaw_rate, vehicle)
    return ob.setpoint


# --- type masks --------------------------------------------------------------------------------

@pytest.mark.parametrize("mask,pos,vel,acc", [
    (VEL_IGNORE | ACC_IGNORE, POS, NAN3, NAN3),  # position only
    (POS_IGNORE | ACC_IGNORE, NAN3, VEL, NAN3),  # velocity only
    (POS_IGNORE | VEL_IGNORE, NAN3, NAN3, ACC),  # acceleration only
    (ACC_IGNORE, POS, VEL, NAN3),  # position with a velocity feed-forward
    (POS_IGNORE, NAN3, VEL, ACC),  # velocity with an acceleration feed-forward
    (0, POS, VEL, ACC),
    (VEL_IGNORE | ACC_IGNORE | 0b100, (1.0, 2.0, NAN), NAN3, NAN3),  # z ignored: velocity control on z
    (POS_IGNORE | ACC_IGNORE | 0b011000, NAN3, (NAN, NAN, 0.1), NAN3),  # vz only
], ids=["pos", "vel", "acc", "pos+vel", "vel+acc", "all", "pos-xy", "vz"])
def test_type_mask_selects_the_used_fields(ob, mask, pos, vel, acc):
    sp = target(ob, mask)
    assert isinstance(sp, PositionSetpoint)
    assert same(sp.pos, pos) and same(sp.vel, vel) and same(sp.acc, acc)


@pytest.mark.parametrize("bits,yaw,yaw_rate", [
    (0, 0.3, 0.1),
    (YAW_IGNORE, NAN, 0.1),
    (YAW_RATE_IGNORE, 0.3, NAN),
    (YAW_IGNORE | YAW_RATE_IGNORE, NAN, NAN),
])
def test_yaw_and_yaw_rate_ignore_bits(ob, bits, yaw, yaw_rate):
    sp = target(ob, VEL_IGNORE | ACC_IGNORE | bits)
    assert same((sp.yaw, sp.yaw_rate), (yaw, yaw_rate))


@pytest.mark.parametrize("value", [NAN, math.inf])
def test_non_finite_yaw_holds_heading_instead_of_refusing(ob, value):
    sp = target(ob, VEL_IGNORE | ACC_IGNORE, yaw=value, yaw_rate=value)
    assert math.isnan(sp.yaw) and math.isnan(sp.yaw_rate)
    assert ob.rejected == 0


# --- frames ------------------------------------------------------------------------------------

def test_local_ned_ignores_the_vehicle_state(ob):
    sp = target(ob, 0, LOCAL, state(yaw=EAST))
    assert same(sp.pos, POS) and same(sp.vel, VEL) and same(sp.acc, ACC)


def test_local_offset_adds_the_current_position_only(ob):
    sp = target(ob, 0, LOCAL_OFFSET, state(yaw=EAST))
    assert same(sp.pos, (11.0, 22.0, -8.0))
    assert same(sp.vel, VEL) and same(sp.acc, ACC)  # NED, not rotated


def test_local_offset_keeps_ignored_axes_nan(ob):
    sp = target(ob, VEL_IGNORE | ACC_IGNORE | 0b100, LOCAL_OFFSET, state())
    assert same(sp.pos, (11.0, 22.0, NAN))


def test_body_ned_rotates_velocity_and_acceleration_by_heading(ob):
    sp = target(ob, POS_IGNORE, BODY, state(yaw=EAST), vel=(1.0, 0.5, 0.2), acc=(0.3, 0.0, -0.1))
    assert same(sp.vel, (-0.5, 1.0, 0.2))  # forward -> east, right -> south
    assert same(sp.acc, (0.0, 0.3, -0.1))


def test_body_ned_at_heading_zero_is_ned(ob):
    sp = target(ob, POS_IGNORE | ACC_IGNORE, BODY, state(yaw=0.0))
    assert same(sp.vel, VEL)


def test_body_offset_rotates_and_adds_the_position(ob):
    sp = target(ob, VEL_IGNORE | ACC_IGNORE, BODY_OFFSET, state(yaw=EAST), pos=(1.0, 2.0, -3.0))
    # 1 m forward (east) and 2 m right (south) of (10, 20), 3 m up
    assert same(sp.pos, (8.0, 21.0, -8.0))


def test_body_offset_at_an_oblique_heading(ob):
    yaw = math.radians(30)
    sp = target(ob, VEL_IGNORE | ACC_IGNORE, BODY_OFFSET, state(yaw=yaw, pos=(0.0, 0.0, 0.0)), pos=(2.0, 0.0, 0.0))
    assert same(sp.pos, (2 * math.cos(yaw), 2 * math.sin(yaw), 0.0))


def test_body_ned_position_is_a_local_ned_position(ob):
    sp = target(ob, VEL_IGNORE | ACC_IGNORE, BODY, state(yaw=EAST))
    assert same(sp.pos, POS)


def test_body_frame_with_one_horizontal_component_is_not_flown_unrotated(ob):
    mask = POS_IGNORE | ACC_IGNORE | 0b010000  # vy ignored: forward and down velocity only
    try:
        sp = target(ob, mask, BODY, state(yaw=EAST), vel=(2.0, 0.0, 0.0))
    except OffboardError:
        return  # refusing it is a fix too
    assert not (sp.vel[0] == pytest.approx(2.0) and math.isnan(sp.vel[1]))  # heading east: forward is not north


@pytest.mark.parametrize("frame", [LOCAL_OFFSET, BODY, BODY_OFFSET])
def test_relative_frames_need_a_vehicle_state(ob, frame):
    with pytest.raises(OffboardError, match="no vehicle state"):
        target(ob, 0, frame, None)
    assert ob.rejected == 1 and ob.setpoint is None and ob.received_at is None


@pytest.mark.parametrize("frame", [
    mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_MISSION, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_LOCAL_ENU,
    mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_BODY_FRD, mav.MAV_FRAME_LOCAL_FRD,
])
def test_unsupported_frames_refused(ob, frame):
    with pytest.raises(OffboardError, match="unsupported frame"):
        target(ob, 0, frame, state())
    assert ob.rejected == 1 and ob.setpoint is None


# --- refusals ----------------------------------------------------------------------------------

def test_force_setpoint_refused(ob):
    with pytest.raises(OffboardError, match="force"):
        target(ob, POS_IGNORE | VEL_IGNORE | FORCE_SET)
    assert ob.rejected == 1


@pytest.mark.parametrize("field", ["pos", "vel", "acc"])
@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("bad", [NAN, math.inf, -math.inf])
def test_non_finite_used_component_refused(ob, field, axis, bad):
    values = {"pos": list(POS), "vel": list(VEL), "acc": list(ACC)}
    values[field][axis] = bad
    with pytest.raises(OffboardError, match="non-finite"):
        target(ob, 0, **values)
    assert ob.rejected == 1


@pytest.mark.parametrize("field,mask", [("pos", POS_IGNORE), ("vel", VEL_IGNORE), ("acc", ACC_IGNORE)])
def test_non_finite_ignored_component_accepted(ob, field, mask):
    sp = target(ob, mask, **{field: (NAN, math.inf, NAN)})
    assert same(getattr(sp, field), NAN3)
    assert ob.rejected == 0


@pytest.mark.parametrize("extra", [0, YAW_IGNORE, YAW_RATE_IGNORE, YAW_IGNORE | YAW_RATE_IGNORE])
def test_everything_ignored_refused(ob, extra):
    with pytest.raises(OffboardError, match="ignores position, velocity and acceleration"):
        target(ob, POS_IGNORE | VEL_IGNORE | ACC_IGNORE | extra)


def test_refused_setpoint_keeps_the_previous_one_and_its_time(ob):
    good = target(ob, VEL_IGNORE | ACC_IGNORE, now=1 * S)
    for bad in (lambda: target(ob, 0, mav.MAV_FRAME_GLOBAL, now=2 * S),
                lambda: ob.attitude_target(2 * S, 0, (1.0, 0, 0, 0), (0, 0, 0), 2.0)):
        with pytest.raises(OffboardError):
            bad()
    assert ob.setpoint is good and ob.received_at == 1 * S
    assert ob.rejected == 2


# --- attitude and rate targets -----------------------------------------------------------------

def test_attitude_target_normalizes_the_quaternion(ob):
    q = q_from_euler(0.1, -0.2, 1.0)
    ob.attitude_target(5, ATT_RATES_IGNORE, tuple(3.0 * x for x in q), (9.0, 9.0, 9.0), 0.4)
    sp = ob.setpoint
    assert isinstance(sp, AttitudeSetpoint)
    assert same(sp.q, q, tol=1e-12)
    assert sp.thrust == 0.4 and sp.yaw_rate == 0.0  # every rate ignored
    assert ob.received_at == 5


def test_attitude_target_takes_the_yaw_rate_as_feed_forward(ob):
    ob.attitude_target(0, 0b011, (1.0, 0.0, 0.0, 0.0), (5.0, 5.0, 0.7), 0.5)
    assert ob.setpoint.yaw_rate == 0.7
    ob.attitude_target(0, 0, (1.0, 0.0, 0.0, 0.0), (5.0, 5.0, NAN), 0.5)
    assert ob.setpoint.yaw_rate == 0.0  # a NaN yaw rate is no feed-forward


@pytest.mark.parametrize("thrust", [0.0, 0.5, 1.0])
def test_attitude_thrust_in_range_accepted(ob, thrust):
    ob.attitude_target(0, 0, (1.0, 0.0, 0.0, 0.0), (0, 0, 0), thrust)
    assert ob.setpoint.thrust == thrust


@pytest.mark.parametrize("mask,thrust", [
    (0, -0.01), (0, 1.01), (0, NAN), (0, math.inf), (ATT_THRUST_IGNORE, 0.5),
    (ATT_ATTITUDE_IGNORE, 1.5), (ATT_ATTITUDE_IGNORE | ATT_THRUST_IGNORE, 0.5),
])
def test_attitude_thrust_out_of_range_or_ignored_refused(ob, mask, thrust):
    with pytest.raises(OffboardError, match="thrust"):
        ob.attitude_target(0, mask, (1.0, 0.0, 0.0, 0.0), (0.1, 0.1, 0.1), thrust)
    assert ob.rejected == 1 and ob.setpoint is None


@pytest.mark.parametrize("q,reason", [
    ((0.0, 0.0, 0.0, 0.0), "zero"), ((1.0, NAN, 0.0, 0.0), "non-finite"), ((math.inf, 0.0, 0.0, 0.0), "non-finite"),
])
def test_bad_quaternion_refused(ob, q, reason):
    with pytest.raises(OffboardError, match=reason):
        ob.attitude_target(0, 0, q, (0, 0, 0), 0.5)


def test_rates_only_target(ob):
    ob.attitude_target(7, ATT_ATTITUDE_IGNORE, (NAN, NAN, NAN, NAN), (0.1, -0.2, 0.3), 0.6)
    sp = ob.setpoint
    assert isinstance(sp, RateSetpoint)
    assert sp.rates == (0.1, -0.2, 0.3) and sp.thrust == 0.6
    assert ob.received_at == 7


def test_rates_only_ignored_axes_are_zero_even_when_not_finite(ob):
    ob.attitude_target(0, ATT_ATTITUDE_IGNORE | 0b101, (1.0, 0, 0, 0), (NAN, -0.2, math.inf), 0.6)
    assert ob.setpoint.rates == (0.0, -0.2, 0.0)


def test_rates_only_non_finite_used_rate_refused(ob):
    with pytest.raises(OffboardError, match="non-finite body rate"):
        ob.attitude_target(0, ATT_ATTITUDE_IGNORE, (1.0, 0, 0, 0), (0.1, NAN, 0.0), 0.6)


def test_attitude_and_rates_both_ignored_refused(ob):
    with pytest.raises(OffboardError, match="ignores both"):
        ob.attitude_target(0, ATT_ATTITUDE_IGNORE | ATT_RATES_IGNORE, (1.0, 0, 0, 0), (0.1, 0.1, 0.1), 0.5)


# --- freshness ---------------------------------------------------------------------------------

def test_not_fresh_before_any_setpoint(ob):
    assert not ob.fresh(0) and not ob.fresh(100 * S)


def test_fresh_for_com_of_loss_t(ob, params):
    t0 = 3 * S
    target(ob, VEL_IGNORE | ACC_IGNORE, now=t0)
    timeout = int(params["COM_OF_LOSS_T"] * S)
    assert ob.fresh(t0) and ob.fresh(t0 + timeout)
    assert not ob.fresh(t0 + timeout + 1)


def test_freshness_follows_the_parameter(ob, params):
    params.set("COM_OF_LOSS_T", 0.2)
    ob.attitude_target(0, ATT_ATTITUDE_IGNORE, (1.0, 0, 0, 0), (0, 0, 0), 0.5)
    assert ob.fresh(200_000) and not ob.fresh(200_001)
    params.set("COM_OF_LOSS_T", 5.0)
    assert ob.fresh(5 * S)


def test_refused_setpoints_do_not_keep_the_stream_fresh(ob, params):
    target(ob, VEL_IGNORE | ACC_IGNORE, now=0)
    later = int(params["COM_OF_LOSS_T"] * S) + 1
    for k in range(3):
        with pytest.raises(OffboardError):
            target(ob, POS_IGNORE | VEL_IGNORE | ACC_IGNORE, now=later + k)
    assert not ob.fresh(later + 3)
    assert ob.rejected == 3
