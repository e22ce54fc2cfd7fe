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
behind an innovation gate (EKF2_*_GATE). The local origin is the first fused fix, as PX4's EKF
origin. Without a fused fix for EKF2_NOAID_TOUT the position is not valid, and the next
plausible fix resets the filter to it.

Every sensor passes a SensorMonitor: a sample must be finite, within the sensor's full scale
and consistent with the two samples before it (wild values are not), and the monitor tells
whether the sensor is healthy: fused lately, at its rate, not stuck and not mostly rejected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.geo import GeoOrigin
from fsw.core.params import ParamStore
from fsw.core.rotation import (
    IDENTITY, Quat, Vec, cross, normalize, q_from_axes, q_from_euler, q_integrate, q_mul, q_rotate, q_rotate_inv, q_yaw,
)
from fsw.cobot.topics import VehicleState
from hil.contract import NavFix, SensorStep

# Full scales (PX4 SITL's IMU ranges): a value beyond them is not a measurement.
GYRO_RANGE = math.radians(2000.0)
ACC_RANGE = 16 * 9.80665
MAG_RANGE = 16.0  # gauss
BARO_RANGE = 100_000.0  # m of pressure altitude
FIX_RANGE_M = 1_000_000.0  # from the projection's centre: a third of Titan's circumference
FIX_VEL_RANGE = 100.0  # m/s
# Sample-to-sample consistency: floor + slew * time between the samples. The Cobot's largest
# angular acceleration is about 240 rad/s^2 (two rotors at 21.9 N on 0.1 m arms, Ixx 0.018) and
# its specific force reaches 80 m/s^2 within a motor time constant (20 ms): twice that passes.
GYRO_JUMP, GYRO_SLEW = 0.5, 500.0  # rad/s, rad/s^2
ACC_JUMP, ACC_SLEW = 2.0, 8000.0  # m/s^2, m/s^3
MAG_JUMP_NORMS = 3.0  # a step of 3 field strengths is 6 sigma of Titan's noise
MAG_NORM_ALPHA = 0.01  # EMA of the field strength (0.4 s at 250 Hz)
BARO_JUMP_SIGMAS, FIX_JUMP_SIGMAS = 10.0, 10.0  # of EKF2_BARO_NOISE / EKF2_GPS_P_NOISE
CLIMB_SLEW, SPEED_SLEW = 20.0, 20.0  # m/s: faster than the Cobot flies

IMU_TIMEOUT_US = 50_000  # a dozen missed 250 Hz samples
FIX_TIMEOUT_US = 500_000  # five missed 10 Hz fixes
FIX_RATE_HZ = 10.0  # the HIL contract's SIM_NAV_RATE: the rate the filter is tuned for
AID_WINDOW_US = 250_000  # the fix's velocity correction steers the tilt for 2.5 fix periods
IMU_STUCK, FIX_STUCK = 10, 3  # identical samples: noise never repeats a float exactly
IMU_RATE_ALPHA, FIX_RATE_ALPHA = 0.02, 0.05  # EMA of the share of expected samples that arrive
RATE_LOW, RATE_HIGH = 0.75, 0.9  # share below which a sensor is slow, above which it recovers
REJECT_ALPHA, REJECT_MAX = 0.1, 0.5  # EMA of the rejected share; above REJECT_MAX unhealthy

INIT_SAMPLES = 250  # 1 s of a static vehicle: tilt to 0.2 deg, heading to about 1.5 deg
FIX_SETTLE = 10  # fixes fused after a (re)start before the position is usable (1 s)
ACC_NORM_TOL = 0.1  # unaided, the accelerometer is gravity only within 10 % of it (PX4)
SPIN_MAX = 0.175  # rad/s: the gyro bias is learnt only below this rate (PX4)
MAG_LPF_TAU = 1.0  # s, low pass of the earth-frame field (the yaw loop's is 1 / ATT_W_MAG)
ACC_LOST_NOISE = 2.0  # m/s^2: process noise without an accelerometer (twice the Cobot's manoeuvres)
BARO_DRIFT = 0.01  # m/sqrt(s): random walk of the barometer offset (weather, temperature)
DT_MAX = 0.05  # s: a longer gap is integrated as this (a stalled process, not motion)


@dataclass(slots=True)
class EstimatorHealth:
    """Each sensor flag: its data is fresh, at its rate, not stuck and passing its checks."""
    gyro: bool = False
    accel: bool = False
    mag: bool = False
    baro: bool = False
    fix: bool = False
    attitude: bool = False  # initialised and the gyro healthy: PX4 fails safe without it
    altitude: bool = False  # the fix or the barometer fused within EKF2_NOAID_TOUT
    position: bool = False  # the fix fused within EKF2_NOAID_TOUT (PX4's dead-reckoning limit)


class SensorMonitor:
    """Health bookkeeping of one sensor: plausibility of each sample, rate, stuck, rejections."""

    __slots__ = ("timeout_us", "stuck_samples", "rate_alpha", "prev", "prev_t", "prev2", "prev2_t", "repeats",
                 "clock", "rate", "rate_ok", "reject_share", "rejected", "fused_us")

    def __init__(self, timeout_us: int, stuck_samples: int, rate_alpha: float):
        self.timeout_us = timeout_us
        self.stuck_samples = stuck_samples
        self.rate_alpha = rate_alpha
        self.prev: tuple | None = None
        self.prev_t = 0
        self.prev2: tuple | None = None
        self.prev2_t = 0
        self.repeats = 0
        self.clock: float | None = None
        self.rate = 1.0
        self.rate_ok = True
        self.reject_share = 0.0
        self.rejected = 0  # samples refused by a check or a gate, since start
        self.fused_us: int | None = None

    @property
    def stuck(self) -> bool:
        return self.repeats >= self.stuck_samples

    def sample(self, value: tuple, t: int, clock: float, limit: float, jump: float, slew: float) -> bool:
        """Note a sample (clock counts expected samples); True when it may be fused: finite, within
        `limit` on every component, not stuck, and within jump + slew * dt of the two before it."""
        if self.clock is not None:
            gap = clock - self.clock
            self.rate += self.rate_alpha * ((1.0 if gap <= 1.0 else 1.0 / gap) - self.rate)
            self.rate_ok = self.rate > (RATE_LOW if self.rate_ok else RATE_HIGH)
        self.clock = clock
        prev, prev2 = self.prev, self.prev2
        self.repeats = self.repeats + 1 if value == prev else 0
        ok = (_bounded(value, limit)
              and (prev is None or _within(value, prev, jump + slew * (t - self.prev_t) * 1e-6))
              and (prev2 is None or _within(value, prev2, jump + slew * (t - self.prev2_t) * 1e-6)))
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


def _within(a: tuple, b: tuple, limit: float) -> bool:
    for x, y in zip(a, b):
        if not abs(x - y) <= limit:
            return False
    return True


class Estimator:
    def __init__(self, params: ParamStore):
        self.p = params
        self._load_params()
        params.on_change(lambda name, value: self._load_params())
        self.gyro_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK, IMU_RATE_ALPHA)
        self.accel_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK, IMU_RATE_ALPHA)
        self.mag_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK, IMU_RATE_ALPHA)
        self.baro_mon = SensorMonitor(IMU_TIMEOUT_US, IMU_STUCK, IMU_RATE_ALPHA)
        self.fix_mon = SensorMonitor(FIX_TIMEOUT_US, FIX_STUCK, FIX_RATE_ALPHA)
        self.health = EstimatorHealth()
        self.origin: GeoOrigin | None = None
        self.truth: VehicleState | None = None
        self.last_time: int | None = None
        self.updates = 0
        # attitude
        self.q: Quat = IDENTITY
        self.bias: Vec = (0.0, 0.0, 0.0)  # gyro error: rates = gyro - bias
        self.attitude_ready = False
        self._init_acc = [0.0, 0.0, 0.0, 0]
        self._init_mag = [0.0, 0.0, 0.0, 0]
        self._gyro: Vec = (0.0, 0.0, 0.0)  # last fused samples
        self._accel: Vec = (0.0, 0.0, 0.0)
        self._mag: Vec = (0.0, 0.0, 0.0)
        self._mag_norm = 0.0  # field strength, learnt
        self._mag_lp = (0.0, 0.0)  # earth-frame horizontal field, low-passed
        self._aid = (0.0, 0.0)  # NED acceleration the last fix's velocity correction asked for
        self._aid_us: int | None = None
        # horizontal filter: north and east states, one covariance [[pa, pb], [pb, pc]]
        self.pn = self.pe = self.vn = self.ve = 0.0
        self.pa = self.pb = self.pc = 0.0
        # vertical filter: down, down velocity, baro offset (baro = origin alt - down + offset)
        self.pd = self.vd = self.bo = 0.0
        self.v00 = self.v01 = self.v02 = self.v11 = self.v12 = self.v22 = 0.0
        self._baro_ready = False
        self._hpos_us: int | None = None  # last fused horizontal fix position
        self._hgt_us: int | None = None  # last fused height (fix or barometer)
        self._fixes = 0  # fused since the filter (re)started
        self._provisional: GeoOrigin | None = None  # projection of fixes before the origin exists

    def _load_params(self) -> None:
        p = self.p
        self.w_acc, self.w_mag, self.w_bias = p["ATT_W_ACC"], p["ATT_W_MAG"], p["ATT_W_GYRO_BIAS"]
        self.bias_max, self.decl = p["ATT_BIAS_MAX"], math.radians(p["ATT_MAG_DECL"])
        self.gravity = p["SS_GRAVITY"]
        self.acc_noise = p["EKF2_ACC_NOISE"]
        self.fix_p_noise, self.fix_v_noise = p["EKF2_GPS_P_NOISE"], p["EKF2_GPS_V_NOISE"]
        self.baro_var = p["EKF2_BARO_NOISE"] ** 2
        self.gate_p, self.gate_v, self.gate_baro = p["EKF2_GPS_P_GATE"], p["EKF2_GPS_V_GATE"], p["EKF2_BARO_GATE"]
        self.noaid_us = p["EKF2_NOAID_TOUT"]

    # --- the step ----------------------------------------------------------------------------
    def update(self, step: SensorStep) -> VehicleState:
        t = step.time_usec
        dt = 0.0 if self.last_time is None else min(max((t - self.last_time) * 1e-6, 0.0), DT_MAX)
        self.last_time = t
        self.updates += 1
        imu = step.imu
        gyro_new = imu.gyro is not None and self.gyro_mon.sample(imu.gyro, t, self.updates, GYRO_RANGE, GYRO_JUMP, GYRO_SLEW)
        if gyro_new:
            self._gyro = imu.gyro
            self.gyro_mon.fuse(t)
        accel_new = imu.accel is not None and self.accel_mon.sample(imu.accel, t, self.updates, ACC_RANGE, ACC_JUMP, ACC_SLEW)
        if accel_new:
            self._accel = imu.accel
            self.accel_mon.fuse(t)
        mag_new = imu.mag is not None and self._mag_sample(imu.mag, t)
        if self.attitude_ready:
            self._attitude(t, dt, accel_new, mag_new)
        else:
            self._initialise_attitude(accel_new, mag_new)
        if self.origin is not None:
            self._predict(t, dt)
        if step.fix is not None:
            self._fix(t, step.fix)
        if imu.pressure_alt is not None:
            self._baro(t, imu.pressure_alt)
        self._update_health(t)
        self._update_truth(step)
        return self._state(t)

    # --- attitude ----------------------------------------------------------------------------
    def _mag_sample(self, mag: Vec, t: int) -> bool:
        """A magnetometer sample, its consistency scaled by the field strength learnt so far."""
        jump = MAG_JUMP_NORMS * self._mag_norm if self._mag_norm else math.inf
        if not self.mag_mon.sample(mag, t, self.updates, MAG_RANGE, jump, 0.0):
            return False
        norm = math.sqrt(mag[0] * mag[0] + mag[1] * mag[1] + mag[2] * mag[2])
        self._mag_norm = self._mag_norm + MAG_NORM_ALPHA * (norm - self._mag_norm) if self._mag_norm else norm
        self._mag = mag
        self.mag_mon.fuse(t)
        return True

    def _initialise_attitude(self, accel_new: bool, mag_new: bool) -> None:
        """Average INIT_SAMPLES of a static vehicle: down from the accelerometer, north from the field."""
        if mag_new:
            _accumulate(self._init_mag, self._mag)
        if not accel_new:
            return
        acc = self._init_acc
        _accumulate(acc, self._accel)
        if acc[3] < INIT_SAMPLES:
            return
        down = normalize((-acc[0], -acc[1], -acc[2]))
        mag = self._init_mag
        field = (mag[0], mag[1], mag[2]) if mag[3] else (1.0, 0.0, 0.0)
        east = normalize(cross(down, field))
        if east == (0.0, 0.0, 0.0):
            east = normalize(cross(down, (1.0, 0.0, 0.0)))
        north = cross(east, down)
        # Rows of the body-to-NED matrix are NED's axes in the body: its columns follow.
        q_mag = q_from_axes((north[0], east[0], down[0]), (north[1], east[1], down[1]), (north[2], east[2], down[2]))
        self.q = q_mul(q_from_euler(0.0, 0.0, self.decl), q_mag)
        self.attitude_ready = True

    def _attitude(self, t: int, dt: float, accel_new: bool, mag_new: bool) -> None:
        q = self.q
        ex = ey = ez = 0.0  # correction, NED
        if self._aid_us is not None and t - self._aid_us <= AID_WINDOW_US:
            an, ae = self._aid
            g = self.gravity
            n = math.sqrt(an * an + ae * ae + g * g)
            ex, ey = ae / n * self.w_acc, -an / n * self.w_acc  # measured down (an, ae, g) x NED down
        elif accel_new:
            f = self._accel
            norm = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
            if abs(norm - self.gravity) < ACC_NORM_TOL * self.gravity:
                up = q_rotate(q, f)  # specific force: minus gravity when not accelerating
                ex, ey = -up[1] / norm * self.w_acc, up[0] / norm * self.w_acc
        if mag_new:
            m = q_rotate(q, self._mag)
            a = min(dt / MAG_LPF_TAU, 1.0)
            ln, le = self._mag_lp
            ln, le = ln + a * (m[0] - ln), le + a * (m[1] - le)
            self._mag_lp = (ln, le)
            err = math.atan2(le, ln) - self.decl
            ez = -math.remainder(err, math.tau) * self.w_mag
        corr = q_rotate_inv(q, (ex, ey, ez))
        if self.gyro_mon.fresh(t):
            gx, gy, gz = self._gyro
            bx, by, bz = self.bias
            if gx * gx + gy * gy + gz * gz < SPIN_MAX * SPIN_MAX:
                k, lim = self.w_bias * dt, self.bias_max
                bx = min(max(bx - corr[0] * k, -lim), lim)
                by = min(max(by - corr[1] * k, -lim), lim)
                bz = min(max(bz - corr[2] * k, -lim), lim)
                self.bias = (bx, by, bz)
            w = (gx - bx + corr[0], gy - by + corr[1], gz - bz + corr[2])
        else:
            w = corr
        self.q = q_integrate(q, w, dt)

    # --- position ----------------------------------------------------------------------------
    def _predict(self, t: int, dt: float) -> None:
        """Propagate both filters with the accelerometer in NED plus gravity."""
        if self.accel_mon.fresh(t):
            an, ae, ad = q_rotate(self.q, self._accel)
            ad += self.gravity
            q_acc = (self.acc_noise * dt) ** 2
        else:
            an = ae = ad = 0.0
            q_acc = (ACC_LOST_NOISE * dt) ** 2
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

    def _fix(self, t: int, fix: NavFix) -> None:
        projection = self.origin or self._provisional
        if projection is None:
            projection = self._provisional = GeoOrigin(fix.lat_deg, fix.lon_deg, fix.alt_m)
        n, e, up = projection.to_local(fix.lat_deg, fix.lon_deg, fix.alt_m)
        mon = self.fix_mon
        if not mon.sample((n, e, up), t, t * 1e-6 * FIX_RATE_HZ, FIX_RANGE_M, FIX_JUMP_SIGMAS * self.fix_p_noise, SPEED_SLEW):
            return
        if not (_bounded(fix.vel_ned, FIX_VEL_RANGE) and _bounded((fix.eph_m, fix.epv_m), FIX_RANGE_M)):
            mon.reject()
            return
        if self.origin is None or self._hpos_us is None or t - self._hpos_us > self.noaid_us:
            if self.attitude_ready:
                self._reset_to_fix(t, fix)
            return
        pos_var = max(fix.eph_m, self.fix_p_noise) ** 2
        hgt_var = max(fix.epv_m, self.fix_p_noise) ** 2
        vel_var = self.fix_v_noise ** 2
        vn0, ve0 = self.vn, self.ve
        if not self._fuse_horizontal(n - self.pn, e - self.pe, pos_var):
            mon.reject()
            return
        mon.fuse(t)
        self._hpos_us = t
        self._fixes += 1
        if self._fuse_vertical((1.0, 0.0, 0.0), -up - self.pd, hgt_var, self.gate_p):
            self._hgt_us = t
        vn, ve, vd = fix.vel_ned
        self._fuse_horizontal_vel(vn - self.vn, ve - self.ve, vel_var)
        self._fuse_vertical((0.0, 1.0, 0.0), vd - self.vd, vel_var, self.gate_v)
        if self._aid_us is not None:
            span = max((t - self._aid_us) * 1e-6, 1.0 / FIX_RATE_HZ)
            self._aid = ((self.vn - vn0) / span, (self.ve - ve0) / span)
        self._aid_us = t

    def _reset_to_fix(self, t: int, fix: NavFix) -> None:
        """(Re)start the position filter on a fix: at boot, or after EKF2_NOAID_TOUT without one."""
        if self.origin is None:
            self.origin = GeoOrigin(fix.lat_deg, fix.lon_deg, fix.alt_m)
        n, e, up = self.origin.to_local(fix.lat_deg, fix.lon_deg, fix.alt_m)
        self.pn, self.pe, self.pd = n, e, -up
        self.vn, self.ve, self.vd = fix.vel_ned
        pos_var = max(fix.eph_m, self.fix_p_noise) ** 2
        vel_var = self.fix_v_noise ** 2
        self.pa, self.pb, self.pc = pos_var, 0.0, vel_var
        self.v00, self.v01, self.v11 = max(fix.epv_m, self.fix_p_noise) ** 2, 0.0, vel_var
        self.v02 = self.v12 = 0.0
        self._baro_ready = False
        self._aid, self._aid_us = (0.0, 0.0), None
        self._fixes = 1
        self._hpos_us = self._hgt_us = t
        self.fix_mon.fuse(t)

    def _fuse_horizontal(self, en: float, ee: float, r: float) -> bool:
        """Fuse a north/east position innovation; False when the gate refuses it."""
        a, b, c = self.pa, self.pb, self.pc
        s = a + r
        if max(en * en, ee * ee) > self.gate_p * self.gate_p * s:
            return False
        ka, kb = a / s, b / s
        self.pn += ka * en
        self.pe += ka * ee
        self.vn += kb * en
        self.ve += kb * ee
        self.pa, self.pb, self.pc = a - a * ka, b - b * ka, c - b * kb
        return True

    def _fuse_horizontal_vel(self, en: float, ee: float, r: float) -> None:
        a, b, c = self.pa, self.pb, self.pc
        s = c + r
        if max(en * en, ee * ee) > self.gate_v * self.gate_v * s:
            return
        kb, kc = b / s, c / s
        self.pn += kb * en
        self.pe += kb * ee
        self.vn += kc * en
        self.ve += kc * ee
        self.pa, self.pb, self.pc = a - b * kb, b - c * kb, c - c * kc

    def _fuse_vertical(self, h: Vec, innov: float, r: float, gate: float) -> bool:
        """Fuse a scalar measurement h . (down, down velocity, baro offset); False when gated."""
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

    def _baro(self, t: int, alt: float) -> None:
        mon = self.baro_mon
        if not mon.sample((alt,), t, self.updates, BARO_RANGE, BARO_JUMP_SIGMAS * math.sqrt(self.baro_var), CLIMB_SLEW):
            return
        if self.origin is None:
            mon.fuse(t)  # plausible, but there is no height to compare it with yet
            return
        height = self.origin.alt_m - self.pd
        if not self._baro_ready or mon.fused_us is None or t - mon.fused_us > self.noaid_us:
            # (re)learn the offset; it is as uncertain as the height it was taken against
            self.bo = alt - height
            self.v02, self.v12, self.v22 = self.v00, self.v01, self.v00 + self.baro_var
            self._baro_ready = True
        elif not self._fuse_vertical((-1.0, 0.0, 1.0), alt - height - self.bo, self.baro_var, self.gate_baro):
            mon.reject()
            return
        mon.fuse(t)
        self._hgt_us = t

    # --- outputs -----------------------------------------------------------------------------
    def _update_health(self, t: int) -> None:
        h = self.health
        h.gyro = self.gyro_mon.healthy(t)
        h.accel = self.accel_mon.healthy(t)
        h.mag = self.mag_mon.healthy(t)
        h.baro = self.baro_mon.healthy(t)
        h.fix = self.fix_mon.healthy(t)
        h.attitude = self.attitude_ready and h.gyro
        settled = self.origin is not None and self._fixes >= FIX_SETTLE
        h.position = settled and t - self._hpos_us <= self.noaid_us
        h.altitude = settled and t - self._hgt_us <= self.noaid_us

    def _state(self, t: int) -> VehicleState:
        q = self.q
        if self.gyro_mon.fresh(t):
            g, b = self._gyro, self.bias
            rates = (g[0] - b[0], g[1] - b[1], g[2] - b[2])
        else:
            rates = (0.0, 0.0, 0.0)
        if self.origin is None:
            lat = lon = alt = 0.0
        else:
            lat, lon, alt = self.origin.to_global(self.pn, self.pe, -self.pd)
        h = self.health
        return VehicleState(t, (self.pn, self.pe, self.pd), (self.vn, self.ve, self.vd), q, rates, q_yaw(q),
                            lat, lon, alt, h.attitude and h.position)

    def _update_truth(self, step: SensorStep) -> None:
        """Ground truth in the estimate's local frame, for tests and plots (never for control)."""
        if self.origin is None:
            return
        tr = step.truth
        n, e, up = self.origin.to_local(tr.lat_deg, tr.lon_deg, tr.alt_m)
        self.truth = VehicleState(step.time_usec, (n, e, -up), tr.vel_ned, tr.q, tr.rates, q_yaw(tr.q),
                                  tr.lat_deg, tr.lon_deg, tr.alt_m, True)


def _accumulate(acc: list, v: Vec) -> None:
    acc[0] += v[0]
    acc[1] += v[1]
    acc[2] += v[2]
    acc[3] += 1

