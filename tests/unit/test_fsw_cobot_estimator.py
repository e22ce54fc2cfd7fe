"""Estimator on the simulator's own sensor models (seeded noise, bias and drift) along scripted
trajectories: convergence, gyro bias, moving fix, baro between fixes, sensor failures, gates."""

import math
import random

import pytest

from fsw.cobot.estimator import Estimator
from fsw.core.geo import SOTRA_PATERA
from fsw.core.params import ParamStore
from fsw.core.rotation import q_conj, q_from_euler, q_mul, q_rotate
from hil.contract import SensorStep, TruthState
from sim_bridge.params import ALL as SIM_PARAMS
from sim_bridge.sensors import SensorSuite

DT_US = 4000  # 250 Hz, as SIM_RATE
FIX_US = 100_000  # 10 Hz, as SIM_NAV_RATE


class Bench:
    """An Estimator fed by SensorSuite on a kinematic trajectory (no physics): the vehicle moves
    with `vel` and `acc` (NED) and holds attitude `q`; `fault` may rewrite each step."""

    def __init__(self, params, seed=1, **sim):
        sim_params = ParamStore(SIM_PARAMS)
        for name, value in sim.items():
            sim_params.set(name, value)
        self.sensors = SensorSuite(sim_params, SOTRA_PATERA, seed)
        self.est = Estimator(params)
        self.t = 0
        self.pos = (0.0, 0.0, 0.0)
        self.vel = (0.0, 0.0, 0.0)
        self.acc = (0.0, 0.0, 0.0)
        self.q = (1.0, 0.0, 0.0, 0.0)
        self.fault = None
        self.state = None

    def step(self):
        dt = DT_US * 1e-6
        self.vel = tuple(v + a * dt for v, a in zip(self.vel, self.acc))
        self.pos = tuple(p + v * dt for p, v in zip(self.pos, self.vel))
        north, east, down = self.pos
        imu = self.sensors.imu(self.q, (0.0, 0.0, 0.0), self.acc, SOTRA_PATERA.alt_m - down, dt)
        fix = self.sensors.nav_fix(north, east, -down, self.vel, FIX_US * 1e-6) if self.t % FIX_US == 0 else None
        lat, lon, alt = SOTRA_PATERA.to_global(north, east, -down)
        truth = TruthState(self.q, (0.0, 0.0, 0.0), lat, lon, alt, self.vel, self.acc)
        step = SensorStep(self.t, imu, truth, fix, None)
        if self.fault is not None:
            self.fault(step)
        self.state = self.est.update(step)
        self.t += DT_US
        return self.state

    def run(self, seconds, each=None):
        for _ in range(round(seconds * 1e6 / DT_US)):
            self.step()
            if each is not None:
                each(self)
        return self.state


def attitude_error_deg(a, b):
    d = q_mul(q_conj(a), b)
    return math.degrees(2 * math.acos(min(1.0, abs(d[0]))))


def tilt_error_deg(a, b):
    za, zb = q_rotate(a, (0, 0, 1)), q_rotate(b, (0, 0, 1))
    return math.degrees(math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(za, zb))))))


def finite(state):
    values = (*state.pos, *state.vel, *state.q, *state.rates, state.yaw, state.lat, state.lon, state.alt)
    return all(math.isfinite(v) for v in values)


def pos_error(bench):
    return math.dist(bench.state.pos, bench.est.truth.pos)


@pytest.fixture
def bench(params):
    return Bench(params)


# --- convergence -------------------------------------------------------------------------------

@pytest.mark.parametrize("euler", [(0.0, 0.0, 0.0), (0.0, 0.0, 2.0), (0.1, -0.05, -1.2)])
def test_static_vehicle_converges_to_true_attitude_and_zero_velocity(bench, euler):
    bench.q = q_from_euler(*euler)
    s = bench.run(5.0)
    assert s.valid
    assert attitude_error_deg(s.q, bench.q) < 1.5  # the heading: Titan's field is weak
    assert tilt_error_deg(s.q, bench.q) < 0.5  # gyro bias not learnt yet: about 0.3 deg
    assert math.hypot(*s.vel) < 0.03
    assert pos_error(bench) < 0.05
    assert s.rates == pytest.approx((0, 0, 0), abs=0.02)
    h = bench.est.health
    assert all((h.gyro, h.accel, h.mag, h.baro, h.fix, h.attitude, h.altitude, h.position))


def test_not_valid_before_the_first_fix_but_attitude_is_estimated(bench):
    bench.q = q_from_euler(0.05, 0.0, 1.0)

    def no_fix(step):
        step.fix = None
    bench.fault = no_fix
    s = bench.run(2.0)
    assert not s.valid and not bench.est.health.position
    assert bench.est.truth is None and bench.est.origin is None
    assert bench.est.health.attitude
    assert tilt_error_deg(s.q, bench.q) < 0.5
    bench.fault = None
    assert not bench.run(0.5).valid  # FIX_SETTLE fixes first
    assert bench.run(1.0).valid


def test_local_origin_is_the_first_confirmed_fix_and_truth_shares_it(bench):
    bench.run(0.2)
    origin = bench.est.origin
    assert origin is not None
    bench.vel = (1.0, -0.5, -0.2)
    bench.run(2.0)
    assert bench.est.origin is origin  # fixed for good
    truth = bench.est.truth
    north, east, up = origin.to_local(truth.lat, truth.lon, truth.alt)
    assert truth.pos == pytest.approx((north, east, -up))
    assert truth.pos == pytest.approx(bench.pos, abs=0.1)  # the origin is within fix noise of where it started
    s = bench.state
    assert (s.lat, s.lon, s.alt) == pytest.approx(origin.to_global(s.pos[0], s.pos[1], -s.pos[2]))


def test_bad_first_fixes_do_not_become_the_origin(bench):
    bad = iter([(math.inf, 0.0), (math.nan, 0.0), (40.0, 100.0), (-14.5, 170.0)])

    def first_fixes(step):
        if step.fix is not None:
            step.fix.lat_deg, step.fix.lon_deg = next(bad, (step.fix.lat_deg, step.fix.lon_deg))
    bench.fault = first_fixes
    s = bench.run(3.0)
    assert s.valid
    assert math.dist(bench.est.truth.pos, bench.pos) < 0.1  # the origin is where the vehicle stands
    assert bench.est.fix_mon.rejected >= 4


def test_gyro_bias_is_estimated(params):
    bench = Bench(params, SIM_GYRO_BIAS_RW=0.0)
    bench.sensors.gyro_bias = [0.01, -0.008, 0.005]
    bench.q = q_from_euler(0.0, 0.0, 0.7)
    s = bench.run(60.0)
    assert bench.est.att.bias[:2] == pytest.approx((0.01, -0.008), abs=0.0005)
    assert bench.est.att.bias[2] == pytest.approx(0.005, abs=0.0015)  # learnt from the noisy heading
    assert s.rates == pytest.approx((0, 0, 0), abs=0.015)  # gyro noise 0.004 rad/s
    assert tilt_error_deg(s.q, bench.q) < 0.2
    assert attitude_error_deg(s.q, bench.q) < 1.5


def test_gyro_bias_learning_is_limited_by_att_bias_max(params):
    bench = Bench(params, SIM_GYRO_BIAS_RW=0.0)
    params.set("ATT_BIAS_MAX", 0.004)  # a parameter change applies at once
    bench.sensors.gyro_bias = [0.01, 0.0, 0.0]
    bench.run(15.0)
    assert bench.est.att.bias[0] == pytest.approx(0.004)


# --- position ----------------------------------------------------------------------------------

def test_position_follows_a_moving_fix(bench):
    bench.run(2.0)
    worst_pos = worst_vel = 0.0

    def track(b):
        nonlocal worst_pos, worst_vel
        worst_pos = max(worst_pos, pos_error(b))
        worst_vel = max(worst_vel, math.dist(b.state.vel, b.vel))
    bench.acc = (0.5, 0.25, -0.15)
    bench.run(2.0, each=track)
    bench.acc = (0.0, 0.0, 0.0)
    bench.run(8.0, each=track)
    assert bench.vel == pytest.approx((1.0, 0.5, -0.3))
    assert bench.pos[0] > 9.0
    assert worst_pos < 0.08
    assert worst_vel < 0.05


def test_tilt_holds_while_accelerating(bench):
    """0.5 m/s^2 of horizontal acceleration keeps the specific force within 10 % of Titan's gravity,
    so plain accelerometer levelling would take a reference up to 20 deg off; the fix-aided one
    does not."""
    bench.run(3.0)
    worst_tilt = worst_pos = 0.0

    def swing(b):
        nonlocal worst_tilt, worst_pos
        phase = 2 * math.pi * b.t * 1e-6 / 8.0
        b.acc = (0.5 * math.sin(phase), 0.4 * math.cos(phase), 0.0)
        worst_tilt = max(worst_tilt, tilt_error_deg(b.state.q, b.q))
        worst_pos = max(worst_pos, pos_error(b))
    bench.run(24.0, each=swing)
    assert worst_tilt < 1.0
    assert worst_pos < 0.1


def test_baro_holds_height_between_fixes(params):
    """The fix stops while the vehicle climbs on an accelerometer that reads 0.1 m/s^2 off: dead
    reckoning alone would drift 1.25 m in 5 s; the barometer holds the height."""
    def height_error(baro):
        bench = Bench(params)
        bench.run(3.0)
        bench.vel = (0.0, 0.0, -0.5)

        def fault(step):
            step.fix = None
            ax, ay, az = step.imu.accel
            step.imu.accel = (ax, ay, az + 0.1)
            if not baro:
                step.imu.pressure_alt = step.imu.abs_pressure_hpa = None
        bench.fault = fault
        bench.run(5.0)
        return abs(bench.state.pos[2] - bench.est.truth.pos[2])

    assert height_error(baro=True) < 0.15
    assert height_error(baro=False) > 0.8  # the test can tell


def test_baro_offset_is_learnt_from_the_fix(bench):
    def offset(step):
        step.imu.pressure_alt += 7.0  # a barometer reading 7 m high
    bench.fault = offset
    bench.run(10.0)
    assert bench.est.pos.bo == pytest.approx(7.0, abs=0.1)
    assert abs(bench.state.pos[2] - bench.est.truth.pos[2]) < 0.05


def test_baro_step_is_gated_then_the_offset_is_learnt_again(bench, params):
    bench.run(3.0)
    before = bench.est.baro_mon.rejected

    def step_up(step):
        step.imu.pressure_alt += 1.5  # within the sample-to-sample check, 7 sigma for the gate
    bench.fault = step_up
    bench.run(params["EKF2_NOAID_TOUT"] * 1e-6 - 0.1)
    assert bench.est.baro_mon.rejected - before > 400
    assert not bench.est.health.baro
    assert abs(bench.state.pos[2] - bench.est.truth.pos[2]) < 0.05  # the fix holds the height
    bench.run(1.0)
    assert bench.est.health.baro
    assert bench.est.pos.bo == pytest.approx(1.5, abs=0.1)


def test_a_mostly_rejected_sensor_is_unhealthy_though_fresh(bench):
    """One gyro sample in four is wild; it also spoils the check of the two after it."""
    bench.run(3.0)
    rng = random.Random(5)

    def one_in_four(step):
        if step.time_usec % (4 * DT_US) == 0:
            step.imu.gyro = tuple(rng.uniform(-30.0, 30.0) for _ in range(3))
    bench.fault = one_in_four
    bench.run(1.0)
    assert bench.est.gyro_mon.fresh(bench.t)
    assert not bench.est.health.gyro and not bench.state.valid
    assert tilt_error_deg(bench.state.q, bench.q) < 0.5


def test_position_valid_drops_after_the_no_aid_timeout_and_returns_with_the_fix(bench, params):
    bench.run(3.0)
    timeout_s = params["EKF2_NOAID_TOUT"] * 1e-6

    def no_fix(step):
        step.fix = None
    bench.fault = no_fix
    assert bench.run(timeout_s - 0.1).valid
    assert bench.est.health.position and bench.est.health.altitude  # the barometer keeps the height
    assert not bench.run(0.2).valid
    assert not bench.est.health.position and not bench.est.health.fix
    assert bench.est.health.altitude
    bench.fault = None
    bench.run(1.2)
    assert bench.state.valid and pos_error(bench) < 0.05


def test_fix_jump_is_gated_then_the_filter_resets_onto_it(bench, params):
    """PX4's GNSS 'wrong' failure (a 100 m jump): rejected by the gate while the vehicle dead
    reckons, then, after EKF2_NOAID_TOUT, taken as the new truth."""
    bench.run(3.0)
    before = bench.est.fix_mon.rejected

    east_100m = SOTRA_PATERA.to_global(0.0, 100.0, 0.0)[1] - SOTRA_PATERA.lon_deg

    def jump(step):
        if step.fix is not None:
            step.fix.lon_deg += east_100m
    bench.fault = jump
    bench.run(params["EKF2_NOAID_TOUT"] * 1e-6 - 0.2)
    assert pos_error(bench) < 0.1
    assert bench.est.fix_mon.rejected - before >= 17
    assert not bench.est.health.fix
    bench.run(1.5)
    assert bench.state.pos[1] - bench.est.truth.pos[1] == pytest.approx(100.0, abs=0.2)
    assert bench.state.valid


# --- sensor failures ---------------------------------------------------------------------------

FIELDS = {"gyro": ("gyro",), "accel": ("accel",), "mag": ("mag",), "baro": ("abs_pressure_hpa", "pressure_alt")}


def failure(sensor, kind, seed=7):
    """A step rewriter that fails one sensor as PX4's failure injection does (off, stuck, garbage:
    full-scale random, intermittent: half the samples lost, slow: one sample in five)."""
    rng = random.Random(seed)
    held = {}
    count = [0]
    full_scale = {"gyro": math.radians(2000), "accel": 16 * 9.80665, "mag": 4.0}

    def get(step):
        if sensor == "fix":
            return step.fix
        return tuple(getattr(step.imu, f) for f in FIELDS[sensor])

    def put(step, value):
        if sensor == "fix":
            step.fix = value
        else:
            for f, v in zip(FIELDS[sensor], value if value is not None else (None,) * len(FIELDS[sensor])):
                setattr(step.imu, f, v)

    def garbage(value):
        if sensor == "fix":
            value.lat_deg, value.lon_deg = rng.uniform(-90, 90), rng.uniform(-180, 180)
            value.alt_m, value.vel_ned = rng.uniform(-1e4, 1e4), tuple(rng.uniform(-50, 50) for _ in range(3))
            return value
        if sensor == "baro":
            return rng.uniform(0, 2000), rng.uniform(-1e4, 1e4)
        return (tuple(rng.uniform(-full_scale[sensor], full_scale[sensor]) for _ in range(3)),)

    def apply(step):
        value = get(step)
        if value is None:
            return
        if kind == "off":
            put(step, None)
        elif kind == "stuck":
            put(step, held.setdefault("value", value))
        elif kind == "garbage":
            put(step, garbage(value))
        elif kind == "intermittent":
            put(step, None if rng.random() < 0.5 else value)
        elif kind == "slow":
            count[0] += 1
            put(step, value if count[0] % 5 == 1 else None)
    return apply


SENSORS = ("gyro", "accel", "mag", "baro", "fix")
KINDS = ("off", "stuck", "garbage", "intermittent", "slow")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("sensor", SENSORS)
def test_failed_sensor_neither_raises_nor_nans_and_flips_its_health(bench, sensor, kind):
    bench.run(3.0)
    health = bench.est.health
    assert getattr(health, sensor)
    monitor = getattr(bench.est, f"{sensor}_mon")
    rejected = monitor.rejected
    bench.fault = failure(sensor, kind)
    flags = []
    steps = []

    def watch(b):
        assert finite(b.state)
        flags.append(getattr(health, sensor))
        steps.append(b.state)
    bench.run(4.0, each=watch)
    assert not any(flags[-250:]), f"{sensor} {kind} still healthy in the last second"
    if kind == "garbage":
        arrived = 4.0 * (10 if sensor == "fix" else 250)
        assert monitor.rejected - rejected >= 0.98 * arrived  # the checks refuse wild values
    if sensor == "gyro":
        assert not health.attitude and not any(s.valid for s in steps[-250:])  # no control on a dead gyro
    else:
        assert health.attitude
    if sensor != "fix":
        assert pos_error(bench) < 0.3
    bench.fault = None
    bench.run(6.0, each=watch)
    assert getattr(health, sensor), f"{sensor} did not recover from {kind}"
    assert bench.state.valid


def test_any_mix_of_bad_inputs_never_raises_nor_nans(bench):
    rng = random.Random(3)
    bad = (math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0)

    def chaos(step):
        imu = step.imu
        for name in ("gyro", "accel", "mag"):
            if rng.random() < 0.3:
                setattr(imu, name, rng.choice((None, tuple(rng.choice(bad) for _ in range(3)))))
        if rng.random() < 0.3:
            imu.pressure_alt = rng.choice((None,) + bad)
        if step.fix is not None and rng.random() < 0.5:
            step.fix.lat_deg, step.fix.eph_m = rng.choice(bad), rng.choice(bad)
            step.fix.vel_ned = (rng.choice(bad), 0.0, 0.0)
    bench.fault = chaos
    bench.run(8.0, each=lambda b: finite(b.state) or pytest.fail(f"non-finite state {b.state}"))
    bench.fault = None
    bench.run(8.0)
    assert bench.state.valid and pos_error(bench) < 0.1


def test_time_going_backwards_or_stalling_is_harmless(bench):
    bench.run(3.0)
    bench.t -= 50 * DT_US
    bench.run(0.2)
    bench.t += 2_000_000  # the process stalled for 2 s
    s = bench.run(0.2)
    assert finite(s)
    assert tilt_error_deg(s.q, bench.q) < 0.5
