"""State estimate of a Cobot from its IMU, barometer, magnetometer and navigation fix.

Attitude: PX4's attitude_estimator_q, a quaternion complementary filter that integrates the
bias-corrected gyro and steers toward two references (ATT_W_ACC, ATT_W_MAG), learning the gyro
bias from the same correction (ATT_W_GYRO_BIAS, ATT_BIAS_MAX). The tilt reference is gravity:
from the accelerometer alone while no fix is fused; with the fix, from the acceleration the
velocity filter had to add to follow it (PX4's ATT_ACC_COMP, done with the filter's own
correction), so a manoeuvre's acceleration does not pull the tilt toward the thrust axis. This
matters on Titan, where 0.9 m/s^2 of horizontal acceleration is 34 deg of "tilt" against a
gravity of 1.352 m/s^2. Titan's field (5e-5 gauss against 2e-5 gauss of noise, about 0.4 rad of
heading noise per sample) makes the magnetometer a lightly weighted, low-passed yaw reference.

Position: Kalman filters (horizontal north/east sharing one covariance, vertical with the
barometer offset as a third state) that predict with the accelerometer rotated into NED plus
gravity (SS_GRAVITY) and correct with the fix position and velocity and the barometer, each
behind an innovation gate (EKF2_*_GATE). The local origin is fixed at the first fix (one its
predecessor confirms), as PX4's EKF origin. Without a fused fix for EKF2_NOAID_TOUT the position
is not valid, and the next plausible fix restarts the filter on it.

The state is `valid` for control when both the attitude (initialised, gyro healthy) and the
position are: never before the first fix, never on a failed gyro. `health` says which sensor
and which part failed; `truth` is ground truth in the same local frame, for tests and plots.

Every sensor passes a SensorMonitor: a sample must be finite, within the sensor's full scale
and consistent with the two samples before it (wild values are not), and the monitor tells
whether the sensor is healthy: fused lately, at its rate, not stuck and not mostly rejected.
"""

from __future__ import annotations

import math

from fsw.core.geo import GeoOrigin
from fsw.core.params import ParamSpec, ParamStore, fparam, iparam
from fsw.core.rotation import (
    IDENTITY, Quat, Vec, cross, normalize, q_from_axes, q_from_euler, q_integrate, q_mul, q_rotate, q_rotate_inv, q_yaw,
)
from fsw.cobot.topics import EstimatorHealth, VehicleState
from hil.contract import NavFix, SensorStep

# Full scales (PX4 SITL's IMU ranges): a value beyond them is not a measurement.
GYRO_RANGE = math.radians(2000.0)
ACC_RANGE = 16 * 9.80665
MAG_RANGE = 16.0  # gauss
ALT_RANGE = 100_000.0  # m: pressure altitude, fix altitude and accuracy
FIX_VEL_RANGE = 100.0  # m/s
# Sample-to-sample consistency: floor + slew * time between the samples. The Cobot's largest
# angular acceleration is about 240 rad/s^2 (two rotors at 21.9 N on 0.1 m arms, Ixx 0.018) and
# its specific force reaches 80 m/s^2 within a motor time constant (20 ms): twice that passes.
GYRO_JUMP, GYRO_SLEW = 0.5, 500.0  # rad/s, rad/s^2
ACC_JUMP, ACC_SLEW = 2.0, 8000.0  # m/s^2, m/s^3
MAG_JUMP_NORMS = 3.0  # a step of 3 field strengths is about 7 sigma of Titan's noise
MAG_NORM_ALPHA = 0.01  # EMA of the field strength (0.4 s at 250 Hz)
BARO_JUMP_SIGMAS, FIX_JUMP_SIGMAS = 10.0, 10.0  # of EKF2_BARO_NOISE / EKF2_GPS_P_NOISE
CLIMB_SLEW, SPEED_SLEW = 20.0, 20.0  # m/s: faster than the Cobot flies

IMU_TIMEOUT_US = 50_000  # a dozen missed 250 Hz samples
FIX_TIMEOUT_US = 500_000  # five missed 10 Hz fixes
FIX_RATE_HZ = 10.0  # the HIL contract's SIM_NAV_RATE: the rate the filter is tuned for
AID_WINDOW_US = 250_000  # the fix's velocity correction steers the tilt for 2.5 fix periods
IMU_STUCK, FIX_STUCK = 10, 3  # identical samples: noise never repeats a float exactly
# Rate: an EMA of the samples missed before each one that arrives (at most MISSED_CAP, so that
# one outage, which the timeout covers, does not read as slow). Above SLOW_MISSED (one sample in
# three lost) the sensor is slow or intermittent; it recovers below RECOVERED_MISSED, which takes
# some 20 samples in a row: a sensor that loses every other sample never gets there.
MISSED_ALPHA, MISSED_CAP, SLOW_MISSED, RECOVERED_MISSED = 0.1, 4.0, 0.5, 0.1
REJECT_ALPHA, REJECT_MAX = 0.1, 0.5  # EMA of the rejected share; above REJECT_MAX unhealthy

INIT_SAMPLES = 250  # 1 s of a static vehicle: tilt to 0.2 deg, heading to about 1.5 deg
FIX_SETTLE = 10  # fixes fused after a (re)start before the position is usable (1 s)
ACC_NORM_TOL = 0.1  # unaided, the accelerometer is gravity only within 10 % of it (PX4)
SPIN_MAX = 0.175  # rad/s: the gyro bias is learnt only below this rate (PX4)
MAG_LPF_TAU = 0.5  # s, low pass of the earth-frame field (the yaw loop's is 1 / ATT_W_MAG)
ACC_LOST_NOISE = 2.0  # m/s^2: process noise without an accelerometer (twice the Cobot's manoeuvres)
BARO_DRIFT = 0.01  # m/sqrt(s): random walk of the barometer offset (weather, temperature)
DT_MAX = 0.05  # s: a longer gap is integrated as this (a stalled process, not motion)


class SensorMonitor:
    """Health bookkeeping of one sensor: plausibility of each sample, rate, stuck, rejections."""

    __slots__ = ("timeout_us", "stuck_samples", "prev", "prev_t", "prev2", "prev2_t", "repeats", "clock", "missed",
                 "rate_ok", "reject_share", "rejected", "fused_us")

    def __init__(self, timeout_us: int, stuck_samples: int):
        self.timeout_us = timeout_us
        self.stuck_samples = stuck_samples
        self.prev: tuple | None = None
        self.prev_t = 0
        self.prev2: tuple | None = None
        self.prev2_t = 0
        self.repeats = 0
        self.clock: float | None = None
        self.missed = 0.0
        self.rate_ok = True
        self.reject_share = 0.0
        self.rejected = 0  # samples refused by a check or a gate, since start
        self.fused_us: int | None = None

    @property
    def stuck(self) -> bool:
        return self.repeats >= self.stuck_samples

    def sample(self, value: tuple, t: int, clock: float, limit: float, jump: float, slew: float) -> bool:
        """Note a sample (`clock` counts the samples expected so far); True when it may be fused:
        finite, within `limit` on every component, not stuck, and within jump + slew * dt of the two
        samples before it."""
        if self.clock is not None:
            missed = min(max(clock - self.clock - 1.0, 0.0), MISSED_CAP)
            self.missed += MISSED_ALPHA * (missed - self.missed)
            self.rate_ok = self.missed < (SLOW_MISSED if self.rate_ok else RECOVERED_MISSED)
        self.clock = clock
        prev, prev2 = self.prev, self.prev2
        self.repeats = self.repeats + 1 if value == prev else 0
        if prev is None:
            ok = _bounded(value, limit)
        else:
            near = jump + slew * max(t - self.prev_t, 0) * 1e-6
            far = jump + slew * max(t - self.prev2_t, 0) * 1e-6 if prev2 is not None else math.inf
            ok = _consistent(value, prev, prev2 or prev, limit, near, far)
        self.prev2, self.prev2_t = prev, self.prev_t
        self.prev, self.prev_t = value, t
        if self.repeats >= self.stuck_samples:
            return False
        if not ok:
            self.reject()
        return ok

    def fuse(self, t: int) -> None:
        self.fused_us = t
        self.reject_share -= REJECT_ALPHA * self.reject_share

    def reject(self) -> None:
        self.rejected += 1
        self.reject_share += REJECT_ALPHA * (1.0 - self.reject_share)

    def fresh(self, t: int) -> bool:
        return self.fused_us is not None and t - self.fused_us <= self.timeout_us

    def healthy(self, t: int) -> bool:
        return self.fresh(t) and self.rate_ok and self.reject_share < REJECT_MAX and not self.stuck


def _bounded(v: tuple, limit: float) -> bool:
    for x in v:
        if not abs(x) <= limit:  # NaN fails every comparison
            return False
    return True


def _consistent(v: tuple, prev: tuple, prev2: tuple, limit: float, near: float, far: float) -> bool:
    """Every component within `limit`, within `near` of the sample before and `far` of the one
    before that: one pass, as this runs for four sensors at 250 Hz."""
    for x, p, q in zip(v, prev, prev2):
        if not (abs(x) <= limit and abs(x - p) <= near and abs(x - q) <= far):  # NaN fails every comparison
            return False
    return True


class AttitudeFilter:
    """PX4's attitude_estimator_q on the Cobot's IMU, with the fix-aided tilt reference."""

    def __init__(self) -> None:
        self.q: Quat = IDENTITY
        self.bias: Vec = (0.0, 0.0, 0.0)  # gyro error: rates = gyro - bias
        self.ready = False
        self._acc_sum = [0.0, 0.0, 0.0, 0]
        self._mag_sum = [0.0, 0.0, 0.0, 0]
        self._mag_lp = (0.0, 0.0)  # earth-frame horizontal field, low-passed
        self._headings = 0  # magnetometer samples in the heading so far

    def load(self, p: ParamStore) -> None:
        self.w_acc, self.w_mag, self.w_bias = p["ATT_W_ACC"], p["ATT_W_MAG"], p["ATT_W_GYRO_BIAS"]
        self.bias_max, self.decl, self.gravity = p["ATT_BIAS_MAX"], math.radians(p["ATT_MAG_DECL"]), p["SS_GRAVITY"]

    def initialise(self, accel: Vec | None, mag: Vec | None) -> None:
        """Average INIT_SAMPLES of a static vehicle: down from the accelerometer, north from the field."""
        if mag is not None:
            _accumulate(self._mag_sum, mag)
        if accel is None:
            return
        acc = self._acc_sum
        _accumulate(acc, accel)
        if acc[3] < INIT_SAMPLES:
            return
        down = normalize((-acc[0], -acc[1], -acc[2]))
        m = self._mag_sum
        field = (m[0] / m[3], m[1] / m[3], m[2] / m[3]) if m[3] else (1.0, 0.0, 0.0)
        east = normalize(cross(down, field))
        if east == (0.0, 0.0, 0.0):
            east = normalize(cross(down, (1.0, 0.0, 0.0)))
        north = cross(east, down)
        # Rows of the body-to-NED matrix are NED's axes in the body: its columns follow.
        q_mag = q_from_axes((north[0], east[0], down[0]), (north[1], east[1], down[1]), (north[2], east[2], down[2]))
        self.q = q_mul(q_from_euler(0.0, 0.0, self.decl), q_mag)
        self._mag_lp = q_rotate(self.q, field)[:2]
        self._headings = int(m[3])
        self.ready = True

    def update(self, dt: float, gyro: Vec | None, accel: Vec | None, mag: Vec | None,
               aid: tuple[float, float] | None) -> None:
        """One step: gyro the last good sample (None when stale), accel and mag this step's samples
        (None when there are none), aid the fix's acceleration correction (None when unaided)."""
        q, w_acc = self.q, self.w_acc
        ex = ey = ez = 0.0  # correction, NED
        if aid is not None:
            an, ae = aid
            n = math.sqrt(an * an + ae * ae + self.gravity * self.gravity)
            ex, ey = ae / n * w_acc, -an / n * w_acc  # measured down (an, ae, g) x NED down
        elif accel is not None:
            norm = math.sqrt(accel[0] * accel[0] + accel[1] * accel[1] + accel[2] * accel[2])
            if abs(norm - self.gravity) < ACC_NORM_TOL * self.gravity:
                up = q_rotate(q, accel)  # the specific force is minus gravity when not accelerating
                ex, ey = -up[1] / norm * w_acc, up[0] / norm * w_acc
        if mag is not None and dt > 0.0:
            m = q_rotate(q, mag)
            a = min(dt / MAG_LPF_TAU, 1.0)
            ln, le = self._mag_lp
            ln, le = ln + a * (m[0] - ln), le + a * (m[1] - le)
            self._mag_lp = (ln, le)
            # A running mean of the headings since boot until ATT_W_MAG weighs more: a static start
            # averages Titan's heading noise away instead of waiting 1 / ATT_W_MAG for it.
            self._headings += 1
            w_mag = max(self.w_mag, 1.0 / (self._headings * dt))
            ez = -math.remainder(math.atan2(le, ln) - self.decl, math.tau) * w_mag
        corr = q_rotate_inv(q, (ex, ey, ez))
        if gyro is None:
            self.q = q_integrate(q, corr, dt)
            return
        gx, gy, gz = gyro
        bx, by, bz = self.bias
        if gx * gx + gy * gy + gz * gz < SPIN_MAX * SPIN_MAX:
            k, lim = self.w_bias * dt, self.bias_max
            bx = min(max(bx - corr[0] * k, -lim), lim)
            by = min(max(by - corr[1] * k, -lim), lim)
            bz = min(max(bz - corr[2] * k, -lim), lim)
            self.bias = (bx, by, bz)
        self.q = q_integrate(q, (gx - bx + corr[0], gy - by + corr[1], gz - bz + corr[2]), dt)


class PositionFilter:
    """Kalman filters of the local NED position: north and east share one covariance
    [[pa, pb], [pb, pc]] (they see the same measurements); the vertical one carries the
    barometer offset, baro height = -down + offset, with covariance v00 .. v22."""

    def __init__(self) -> None:
        self.pn = self.pe = self.vn = self.ve = 0.0
        self.pa = self.pb = self.pc = 0.0
        self.pd = self.vd = self.bo = 0.0
        self.v00 = self.v01 = self.v02 = self.v11 = self.v12 = self.v22 = 0.0
        self.baro_ready = False

    def load(self, p: ParamStore) -> None:
        self.acc_noise, self.baro_var = p["EKF2_ACC_NOISE"], p["EKF2_BARO_NOISE"] ** 2
        self.gate_p, self.gate_v, self.gate_baro = p["EKF2_GPS_P_GATE"], p["EKF2_GPS_V_GATE"], p["EKF2_BARO_GATE"]

    def reset(self, pos: Vec, vel: Vec, pos_var: float, hgt_var: float, vel_var: float) -> None:
        self.pn, self.pe, self.pd = pos
        self.vn, self.ve, self.vd = vel
        self.pa, self.pb, self.pc = pos_var, 0.0, vel_var
        self.v00, self.v01, self.v11 = hgt_var, 0.0, vel_var
        self.v02 = self.v12 = 0.0
        self.baro_ready = False

    def predict(self, dt: float, acc: Vec | None) -> None:
        """Propagate with the NED acceleration (None: no accelerometer, constant velocity)."""
        if acc is None:
            an = ae = ad = 0.0
            q_acc = (ACC_LOST_NOISE * dt) ** 2
        else:
            an, ae, ad = acc
            q_acc = (self.acc_noise * dt) ** 2
        h = 0.5 * dt * dt
        self.pn += self.vn * dt + an * h
        self.pe += self.ve * dt + ae * h
        self.vn += an * dt
        self.ve += ae * dt
        self.pa += dt * (2.0 * self.pb + dt * self.pc)
        self.pb += dt * self.pc
        self.pc += q_acc
        self.pd += self.vd * dt + ad * h
        self.vd += ad * dt
        self.v00 += dt * (2.0 * self.v01 + dt * self.v11)
        self.v01 += dt * self.v11
        self.v02 += dt * self.v12
        self.v11 += q_acc
        self.v22 += BARO_DRIFT * BARO_DRIFT * dt

    def fuse_position(self, n: float, e: float, r: float) -> bool:
        """Fuse a north/east fix position; False when the gate refuses it."""
        return self._fuse_horizontal(1.0, 0.0, n - self.pn, e - self.pe, r, self.gate_p)

    def fuse_velocity(self, vn: float, ve: float, r: float) -> bool:
        return self._fuse_horizontal(0.0, 1.0, vn - self.vn, ve - self.ve, r, self.gate_v)

    def _fuse_horizontal(self, h0: float, h1: float, en: float, ee: float, r: float, gate: float) -> bool:
        """Fuse the north and east innovations of a measurement h . (position, velocity), gated
        together on the larger one."""
        a, b, c = self.pa, self.pb, self.pc
        p0, p1 = a * h0 + b * h1, b * h0 + c * h1  # P h
        s = h0 * p0 + h1 * p1 + r
        if max(en * en, ee * ee) > gate * gate * s:
            return False
        k0, k1 = p0 / s, p1 / s
        self.pn += k0 * en
        self.pe += k0 * ee
        self.vn += k1 * en
        self.ve += k1 * ee
        self.pa, self.pb, self.pc = a - p0 * k0, b - p0 * k1, c - p1 * k1
        return True

    def fuse_down(self, down: float, r: float) -> bool:
        return self._fuse_vertical((1.0, 0.0, 0.0), down - self.pd, r, self.gate_p)

    def fuse_down_velocity(self, vd: float, r: float) -> bool:
        return self._fuse_vertical((0.0, 1.0, 0.0), vd - self.vd, r, self.gate_v)

    def fuse_baro(self, height: float) -> bool:
        """Fuse a barometric height above the origin, learning the offset at the first one."""
        if not self.baro_ready:
            # the offset is as uncertain as the height it is taken against
            self.bo = height + self.pd
            self.v02, self.v12, self.v22 = self.v00, self.v01, self.v00 + self.baro_var
            self.baro_ready = True
            return True
        return self._fuse_vertical((-1.0, 0.0, 1.0), height + self.pd - self.bo, self.baro_var, self.gate_baro)

    def _fuse_vertical(self, h: Vec, innov: float, r: float, gate: float) -> bool:
        """Fuse a scalar measurement h . (down, down velocity, offset); False when gated."""
        h0, h1, h2 = h
        v00, v01, v02, v11, v12, v22 = self.v00, self.v01, self.v02, self.v11, self.v12, self.v22
        p0 = v00 * h0 + v01 * h1 + v02 * h2  # P h
        p1 = v01 * h0 + v11 * h1 + v12 * h2
        p2 = v02 * h0 + v12 * h1 + v22 * h2
        s = h0 * p0 + h1 * p1 + h2 * p2 + r
        if innov * innov > gate * gate * s:
            return False
        k = innov / s
        self.pd += p0 * k
        self.vd += p1 * k
        self.bo += p2 * k
        self.v00, self.v01, self.v02 = v00 - p0 * p0 / s, v01 - p0 * p1 / s, v02 - p0 * p2 / s
        self.v11, self.v12, self.v22 = v11 - p1 * p1 / s, v12 - p1 * p2 / s, v22 - p2 * p2 / s
        return True


class Estimator:
    """The attitude and position filters behind one monitor per sensor; one update per HIL step."""

    def __init__(self, params: ParamStore):
        self.p = params
        self.att = AttitudeFilter()
        self.pos = PositionFilter()
        self._load_params()
        params.on_change(lambda name, value: self._load_params())
        self.gyro_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK)
        self.accel_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK)
        self.mag_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK)
        self.baro_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK)
        self.fix_mon = SensorMonitor(FIX_TIMEOUT_US, FIX_STUCK)
        self.health = EstimatorHealth()
        self.origin: GeoOrigin | None = None
        self._truth_step: SensorStep | None = None  # ground truth of the last step: tests and plots only
        self.last_time: int | None = None
        self.updates = 0  # the IMU monitors' clock: one sample is expected per step
        self._gyro: Vec = (0.0, 0.0, 0.0)  # the last fused samples
        self._accel: Vec = (0.0, 0.0, 0.0)
        self._mag_norm = 0.0  # field strength, learnt
        self._aid = (0.0, 0.0)  # NED acceleration the last fix's velocity correction asked for
        self._aid_us: int | None = None
        self._hpos_us = 0  # last fused fix position
        self._hgt_us = 0  # last fused height (fix or barometer)
        self._fixes = 0  # fused since the position filter (re)started
        self._provisional: GeoOrigin | None = None  # projection of the fixes before the origin exists

    def _load_params(self) -> None:
        p = self.p
        self.att.load(p)
        self.pos.load(p)
        self.gravity = p["SS_GRAVITY"]
        self.fix_p_noise, self.fix_v_noise = p["EKF2_GPS_P_NOISE"], p["EKF2_GPS_V_NOISE"]
        self.fix_jump = FIX_JUMP_SIGMAS * p["EKF2_GPS_P_NOISE"]
        self.baro_jump = BARO_JUMP_SIGMAS * p["EKF2_BARO_NOISE"]
        self.noaid_us = p["EKF2_NOAID_TOUT"]

    def update(self, step: SensorStep) -> VehicleState:
        t = step.time_usec
        dt = 0.0 if self.last_time is None else min(max((t - self.last_time) * 1e-6, 0.0), DT_MAX)
        self.last_time = t
        self.updates += 1
        imu = step.imu
        gyro = imu.gyro
        if gyro is not None and self.gyro_mon.sample(gyro, t, self.updates, GYRO_RANGE, GYRO_JUMP, GYRO_SLEW):
            self._gyro = gyro
            self.gyro_mon.fuse(t)
        accel = imu.accel
        if accel is not None and self.accel_mon.sample(accel, t, self.updates, ACC_RANGE, ACC_JUMP, ACC_SLEW):
            self._accel = accel
            self.accel_mon.fuse(t)
        else:
            accel = None
        mag = imu.mag if imu.mag is not None and self._mag_sample(imu.mag, t) else None
        accel_fresh = self.accel_mon.fresh(t)
        att = self.att
        if att.ready:
            aided = accel_fresh and self._aid_us is not None and t - self._aid_us <= AID_WINDOW_US
            att.update(dt, self._gyro if self.gyro_mon.fresh(t) else None, accel, mag, self._aid if aided else None)
        else:
            att.initialise(accel, mag)
            if att.ready:
                self._aid_us = None  # the velocity corrections so far were made without an attitude
        if self.origin is not None:
            acc = None
            if att.ready and accel_fresh:
                an, ae, ad = q_rotate(att.q, self._accel)
                acc = (an, ae, ad + self.gravity)
            self.pos.predict(dt, acc)
        if step.fix is not None:
            self._fix(t, step.fix)
        if imu.pressure_alt is not None:
            self._baro(t, imu.pressure_alt)
        self._update_health(t)
        self._truth_step = step
        return self._state(t)

    def _mag_sample(self, mag: Vec, t: int) -> bool:
        """A magnetometer sample, its consistency scaled by the field strength learnt so far."""
        jump = MAG_JUMP_NORMS * self._mag_norm if self._mag_norm else math.inf
        if not self.mag_mon.sample(mag, t, self.updates, MAG_RANGE, jump, 0.0):
            return False
        norm = math.sqrt(mag[0] * mag[0] + mag[1] * mag[1] + mag[2] * mag[2])
        self._mag_norm = self._mag_norm + MAG_NORM_ALPHA * (norm - self._mag_norm) if self._mag_norm else norm
        self.mag_mon.fuse(t)
        return True

    def _fix(self, t: int, fix: NavFix) -> None:
        mon = self.fix_mon
        if not (abs(fix.lat_deg) < 90.0 and abs(fix.lon_deg) <= 180.0 and abs(fix.alt_m) <= ALT_RANGE
                and _bounded(fix.vel_ned, FIX_VEL_RANGE) and _bounded((fix.eph_m, fix.epv_m), ALT_RANGE)):
            mon.reject()
            return
        projection = self.origin or self._provisional
        if projection is None:
            projection = self._provisional = GeoOrigin(fix.lat_deg, fix.lon_deg, fix.alt_m)
        n, e, up = projection.to_local(fix.lat_deg, fix.lon_deg, fix.alt_m)
        if not mon.sample((n, e, up), t, t * 1e-6 * FIX_RATE_HZ, math.inf, self.fix_jump, SPEED_SLEW):
            return
        if self.origin is None and mon.prev2 is None:
            return  # the origin is for good: take it from a fix its predecessor confirms
        pos_var = max(fix.eph_m, self.fix_p_noise) ** 2
        hgt_var = max(fix.epv_m, self.fix_p_noise) ** 2
        vel_var = self.fix_v_noise ** 2
        if self.origin is None or t - self._hpos_us > self.noaid_us:
            self._restart(t, fix, pos_var, hgt_var, vel_var)
            return
        pf = self.pos
        vn0, ve0 = pf.vn, pf.ve
        if pf.fuse_position(n, e, pos_var):
            mon.fuse(t)
            self._hpos_us = t
            self._fixes += 1
        else:
            mon.reject()
        if pf.fuse_down(-up, hgt_var):
            self._hgt_us = t
        vn, ve, vd = fix.vel_ned
        pf.fuse_velocity(vn, ve, vel_var)
        pf.fuse_down_velocity(vd, vel_var)
        if self._aid_us is None:
            self._aid = (0.0, 0.0)  # no fix fused since the filter or the attitude (re)started
        else:
            span = max((t - self._aid_us) * 1e-6, 1.0 / FIX_RATE_HZ)  # a burst does not amplify noise
            self._aid = ((pf.vn - vn0) / span, (pf.ve - ve0) / span)
        self._aid_us = t

    def _restart(self, t: int, fix: NavFix, pos_var: float, hgt_var: float, vel_var: float) -> None:
        """Start the position filter on a fix: at boot, or after EKF2_NOAID_TOUT without a fused
        fix (PX4 resets to the GNSS then too)."""
        if self.origin is None:
            self.origin = GeoOrigin(fix.lat_deg, fix.lon_deg, fix.alt_m)
        n, e, up = self.origin.to_local(fix.lat_deg, fix.lon_deg, fix.alt_m)
        self.pos.reset((n, e, -up), fix.vel_ned, pos_var, hgt_var, vel_var)
        self._aid_us = None
        self._fixes = 1
        self._hpos_us = self._hgt_us = t
        self.fix_mon.fuse(t)

    def _baro(self, t: int, alt: float) -> None:
        mon = self.baro_mon
        if not mon.sample((alt,), t, self.updates, ALT_RANGE, self.baro_jump, CLIMB_SLEW):
            return
        if self.origin is not None:
            if mon.fused_us is not None and t - mon.fused_us > self.noaid_us:
                self.pos.baro_ready = False  # rejected or absent this long: learn the offset again
            if not self.pos.fuse_baro(alt - self.origin.alt_m):
                mon.reject()
                return
            self._hgt_us = t
        mon.fuse(t)

    def _update_health(self, t: int) -> None:
        h = self.health
        h.gyro = self.gyro_mon.healthy(t)
        h.accel = self.accel_mon.healthy(t)
        h.mag = self.mag_mon.healthy(t)
        h.baro = self.baro_mon.healthy(t)
        h.fix = self.fix_mon.healthy(t)
        h.attitude = self.att.ready and h.gyro
        settled = self.origin is not None and self._fixes >= FIX_SETTLE
        h.position = settled and t - self._hpos_us <= self.noaid_us
        h.altitude = settled and t - self._hgt_us <= self.noaid_us

    def _state(self, t: int) -> VehicleState:
        q, pf = self.att.q, self.pos
        if self.gyro_mon.fresh(t):
            g, b = self._gyro, self.att.bias
            rates = (g[0] - b[0], g[1] - b[1], g[2] - b[2])
        else:
            rates = (0.0, 0.0, 0.0)
        lat, lon, alt = self.origin.to_global(pf.pn, pf.pe, -pf.pd) if self.origin is not None else (0.0, 0.0, 0.0)
        h = self.health
        return VehicleState(t, (pf.pn, pf.pe, pf.pd), (pf.vn, pf.ve, pf.vd), q, rates, q_yaw(q),
                            lat, lon, alt, h.attitude and h.position)

    @property
    def truth(self) -> VehicleState | None:
        """The simulator's ground truth of the last step in the estimator's local frame (None before
        the origin): for tests and plots, worked out only when asked for."""
        step = self._truth_step
        if self.origin is None or step is None:
            return None
        tr = step.truth
        n, e, up = self.origin.to_local(tr.lat_deg, tr.lon_deg, tr.alt_m)
        return VehicleState(step.time_usec, (n, e, -up), tr.vel_ned, tr.q, tr.rates, q_yaw(tr.q),
                            tr.lat_deg, tr.lon_deg, tr.alt_m, True)


def _accumulate(acc: list, v: Vec) -> None:
    acc[0] += v[0]
    acc[1] += v[1]
    acc[2] += v[2]
    acc[3] += 1


PARAMS: list[ParamSpec] = [
    # Estimator (PX4 attitude_estimator_q ATT_* / EKF2_* names).
    fparam("ATT_W_ACC", 0.2, 0.0, 1.0, "1/s", "Weight of the gravity (tilt) reference in the attitude filter"),
    # Titan's field is 5e-5 gauss against 2e-5 gauss of noise: a light weight, as PX4's default.
    fparam("ATT_W_MAG", 0.1, 0.0, 1.0, "1/s", "Weight of the magnetometer (yaw) reference"),
    # The bias integrates the weighted correction: 0.05 damps the tilt loop critically (PX4's 0.1:
    # 0.71) and the yaw loop at 0.71 (0.5), and feeds half as much heading noise into the bias.
    fparam("ATT_W_GYRO_BIAS", 0.05, 0.0, 1.0, "1/s", "Gyro bias learning weight (Cobot default)"),
    fparam("ATT_BIAS_MAX", 0.05, 0.0, 2.0, "rad/s", "Max gyro bias the filter learns"),
    fparam("ATT_MAG_DECL", 0.0, -180.0, 180.0, "deg", "Magnetic declination"),
    fparam("EKF2_ACC_NOISE", 0.35, 0.01, 5.0, "m/s^2", "Accelerometer noise of the velocity prediction (1 sigma a step)"),
    # The VIO fix is good to a few cm (SIM_NAV_NOISE 0.03 m, SIM_NAV_VNOISE 0.02 m/s): PX4's GNSS
    # figures (0.5 m, 0.3 m/s) would ignore most of it.
    fparam("EKF2_GPS_P_NOISE", 0.1, 0.01, 10.0, "m", "Min fix position noise (eph, epv when larger) (Cobot default)"),
    fparam("EKF2_GPS_V_NOISE", 0.05, 0.01, 5.0, "m/s", "Fix velocity noise (Cobot default)"),
    fparam("EKF2_BARO_NOISE", 0.2, 0.01, 15.0, "m", "Barometer noise (Cobot default; SIM_BARO_NOISE 0.1 m)"),
    fparam("EKF2_GPS_P_GATE", 5.0, 1.0, 10.0, "SD", "Gate of the fix position innovation"),
    fparam("EKF2_GPS_V_GATE", 5.0, 1.0, 10.0, "SD", "Gate of the fix velocity innovation"),
    fparam("EKF2_BARO_GATE", 5.0, 1.0, 10.0, "SD", "Gate of the barometer innovation"),
    # A 2 deg tilt error is 0.047 m/s^2 of acceleration on Titan: 0.1 m of drift in 2 s (PX4: 5 s).
    iparam("EKF2_NOAID_TOUT", 2_000_000, 500_000, 10_000_000, "us", "Dead reckoning limit: position invalid this long "
           "after the last fused fix (Cobot default)"),
]
