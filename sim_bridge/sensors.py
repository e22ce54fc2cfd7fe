"""Sensor models of one Cobot: IMU, barometer, magnetometer and the VIO navigation fix.

Each model adds seeded Gaussian noise (and bias or drift random walks) to ground truth, so a run
is reproducible for a given SIM_SEED and system id.
"""

from __future__ import annotations

import math
import random

from fsw.core.geo import GeoOrigin
from fsw.core.params import ParamStore
from fsw.core.rotation import Quat, Vec, q_rotate_inv
from hil.contract import ImuSample, NavFix

GAS_CONSTANT = 8.314462618


class SensorSuite:
    def __init__(self, params: ParamStore, origin: GeoOrigin, seed: int):
        self.p = params
        self.origin = origin
        self.rng = random.Random(seed)
        self.gyro_bias = [0.0, 0.0, 0.0]
        self.nav_drift = [0.0, 0.0, 0.0]
        # Scale height of an isothermal atmosphere, H = R T / (M g).
        self.scale_height = GAS_CONSTANT * params["SIM_T_SURF"] / (params["SIM_MOLAR_M"] * params["SIM_GRAVITY"])
        self.mag_ned = (params["SIM_MAG_N"], params["SIM_MAG_E"], params["SIM_MAG_D"])

    def _noisy(self, v: Vec, sigma: float) -> Vec:
        g = self.rng.gauss
        return (v[0] + g(0.0, sigma), v[1] + g(0.0, sigma), v[2] + g(0.0, sigma))

    def imu(self, q_ned_frd: Quat, rates_frd: Vec, accel_ned: Vec, alt_m: float, dt: float) -> ImuSample:
        p = self.p
        gravity = p["SIM_GRAVITY"]
        specific = (accel_ned[0], accel_ned[1], accel_ned[2] - gravity)
        accel = self._noisy(q_rotate_inv(q_ned_frd, specific), p["SIM_ACC_NOISE"])
        walk = p["SIM_GYRO_BIAS_RW"] * math.sqrt(dt)
        for i in range(3):
            self.gyro_bias[i] += self.rng.gauss(0.0, walk)
        noisy = self._noisy(rates_frd, p["SIM_GYRO_NOISE"])
        gyro = (noisy[0] + self.gyro_bias[0], noisy[1] + self.gyro_bias[1], noisy[2] + self.gyro_bias[2])
        mag = self._noisy(q_rotate_inv(q_ned_frd, self.mag_ned), p["SIM_MAG_NOISE"])
        pressure_alt = alt_m + self.rng.gauss(0.0, p["SIM_BARO_NOISE"])
        pressure = p["SIM_P_SURF"] * math.exp(-(pressure_alt - self.origin.alt_m) / self.scale_height)
        temperature = p["SIM_T_SURF"] - 273.15
        return ImuSample(accel, gyro, mag, pressure, pressure_alt, temperature)

    def nav_fix(self, north: float, east: float, up: float, vel_ned: Vec, dt: float) -> NavFix:
        p = self.p
        walk = p["SIM_NAV_DRIFT"] * math.sqrt(dt)
        for i in range(3):
            self.nav_drift[i] += self.rng.gauss(0.0, walk)
        sigma = p["SIM_NAV_NOISE"]
        n = north + self.nav_drift[0] + self.rng.gauss(0.0, sigma)
        e = east + self.nav_drift[1] + self.rng.gauss(0.0, sigma)
        u = up + self.nav_drift[2] + self.rng.gauss(0.0, sigma)
        lat, lon, alt = self.origin.to_global(n, e, u)
        vel = self._noisy(vel_ned, p["SIM_NAV_VNOISE"])
        return NavFix(lat, lon, alt, vel, sigma + abs(self.nav_drift[0]), sigma + abs(self.nav_drift[2]))
