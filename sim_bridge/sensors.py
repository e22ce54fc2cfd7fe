"""Sensor models of one Cobot: IMU, barometer, magnetometer and the VIO navigation fix.

Each model adds seeded Gaussian noise (and bias or drift random walks) to ground truth, so a run
is reproducible for a given SIM_SEED and system id. The noise comes from `NormalSource`, drawn
by numpy in blocks: a dozen draws per step and vehicle, one at a time through `random.gauss`,
were a tenth of the simulator's step.
"""

from __future__ import annotations

import math

import numpy as np

from fsw.core.geo import GeoOrigin
from fsw.core.params import ParamStore
from fsw.core.rotation import Quat, Vec, q_rotate_inv
from hil.contract import ImuSample, NavFix

GAS_CONSTANT = 8.314462618
NOISE_BLOCK = 4096  # standard normal draws per refill (about 1.2 s of one vehicle's sensors)


class NormalSource:
    """Standard normal draws from a seeded generator, taken one at a time from blocks."""

    def __init__(self, seed: int):
        self._rng = np.random.default_rng(seed)
        self._block: list[float] = []
        self._at = 0

    def __call__(self) -> float:
        at = self._at
        if at == len(self._block):
            self._block, at = self._rng.standard_normal(NOISE_BLOCK).tolist(), 0
        self._at = at + 1
        return self._block[at]


class SensorSuite:
    def __init__(self, params: ParamStore, origin: GeoOrigin, seed: int):
        self.p = params
        self.origin = origin
        self.normal = NormalSource(seed)
        self.gyro_bias = [0.0, 0.0, 0.0]
        self.nav_drift = [0.0, 0.0, 0.0]
        self._load()
        params.on_change(lambda name, value: self._load())

    def _load(self) -> None:
        p = self.p
        # Scale height of an isothermal atmosphere, H = R T / (M g).
        self.scale_height = GAS_CONSTANT * p["SIM_T_SURF"] / (p["SIM_MOLAR_M"] * p["SIM_GRAVITY"])
        self.mag_ned = (p["SIM_MAG_N"], p["SIM_MAG_E"], p["SIM_MAG_D"])
        self.gravity = p["SIM_GRAVITY"]
        self.acc_noise, self.gyro_noise, self.mag_noise = p["SIM_ACC_NOISE"], p["SIM_GYRO_NOISE"], p["SIM_MAG_NOISE"]
        self.gyro_bias_rw, self.baro_noise = p["SIM_GYRO_BIAS_RW"], p["SIM_BARO_NOISE"]
        self.p_surf, self.temperature_c = p["SIM_P_SURF"], p["SIM_T_SURF"] - 273.15

    def _noisy(self, v: Vec, sigma: float) -> Vec:
        n = self.normal
        return (v[0] + sigma * n(), v[1] + sigma * n(), v[2] + sigma * n())

    def imu(self, q_ned_frd: Quat, rates_frd: Vec, accel_ned: Vec, alt_m: float, dt: float) -> ImuSample:
        n = self.normal
        specific = (accel_ned[0], accel_ned[1], accel_ned[2] - self.gravity)
        accel = self._noisy(q_rotate_inv(q_ned_frd, specific), self.acc_noise)
        walk = self.gyro_bias_rw * math.sqrt(dt)
        bias = self.gyro_bias
        bias[0] += walk * n()
        bias[1] += walk * n()
        bias[2] += walk * n()
        sigma = self.gyro_noise
        gyro = (rates_frd[0] + sigma * n() + bias[0], rates_frd[1] + sigma * n() + bias[1],
                rates_frd[2] + sigma * n() + bias[2])
        mag = self._noisy(q_rotate_inv(q_ned_frd, self.mag_ned), self.mag_noise)
        pressure_alt = alt_m + self.baro_noise * n()
        pressure = self.p_surf * math.exp(-(pressure_alt - self.origin.alt_m) / self.scale_height)
        return ImuSample(accel, gyro, mag, pressure, pressure_alt, self.temperature_c)

    def nav_fix(self, north: float, east: float, up: float, vel_ned: Vec, dt: float) -> NavFix:
        p = self.p
        walk = p["SIM_NAV_DRIFT"] * math.sqrt(dt)
        normal, drift = self.normal, self.nav_drift
        for i in range(3):
            drift[i] += walk * normal()
        sigma = p["SIM_NAV_NOISE"]
        n = north + drift[0] + sigma * normal()
        e = east + drift[1] + sigma * normal()
        u = up + drift[2] + sigma * normal()
        lat, lon, alt = self.origin.to_global(n, e, u)
        vel = self._noisy(vel_ned, p["SIM_NAV_VNOISE"])
        return NavFix(lat, lon, alt, vel, sigma + abs(self.nav_drift[0]), sigma + abs(self.nav_drift[2]))
