"""Quaternion attitude control (PX4 AttitudeControl): attitude error to body-rate setpoint.

The thrust direction is corrected first (reduced attitude) and yaw with the weight
MC_YAW_WEIGHT, so a large yaw error never costs tilt authority.
"""

from __future__ import annotations

import math

from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.core.rotation import Quat, Vec, q_conj, q_from_two_vectors, q_mul, q_rotate

Z: Vec = (0.0, 0.0, 1.0)


def attitude_controller(p: ParamStore) -> "AttitudeController":
    rate_max = (math.radians(p["MC_ROLLRATE_MAX"]), math.radians(p["MC_PITCHRATE_MAX"]), math.radians(p["MC_YAWRATE_MAX"]))
    return AttitudeController((p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"]), p["MC_YAW_WEIGHT"], rate_max)


def _canonical(q: Quat) -> Quat:
    return q if q[0] >= 0 else (-q[0], -q[1], -q[2], -q[3])


class AttitudeController:
    def __init__(self, p: Vec, yaw_weight: float, rate_max: Vec):
        # PX4 compensates the yaw weight's rescaling of the yaw output in the gain
        self.p = (p[0], p[1], p[2] / yaw_weight) if yaw_weight > 1e-4 else p
        self.yaw_weight = yaw_weight
        self.rate_max = rate_max

    def update(self, q: Quat, qd: Quat, yawspeed_ff: float = 0.0) -> Vec:
        e_z = q_rotate(q, Z)
        e_z_d = q_rotate(qd, Z)
        qd_red = q_from_two_vectors(e_z, e_z_d)
        if abs(qd_red[1]) > 1 - 1e-5 or abs(qd_red[2]) > 1 - 1e-5:
            qd_red = qd  # the vehicle is upside down relative to the setpoint: take the full attitude
        else:
            qd_red = q_mul(qd_red, q)
        q_mix = _canonical(q_mul(q_conj(qd_red), qd))
        w = min(max(q_mix[0], -1.0), 1.0)
        z = min(max(q_mix[3], -1.0), 1.0)
        yw = self.yaw_weight
        qd_w = q_mul(qd_red, (math.cos(yw * math.acos(w)), 0.0, 0.0, math.sin(yw * math.asin(z))))
        qe = _canonical(q_mul(q_conj(q), qd_w))
        rates = [2.0 * qe[1] * self.p[0], 2.0 * qe[2] * self.p[1], 2.0 * qe[3] * self.p[2]]
        # yaw rate feed-forward, expressed in the body frame
        if yawspeed_ff:
            ff = q_rotate(q_conj(q), (0.0, 0.0, yawspeed_ff))
            rates = [rates[k] + ff[k] for k in range(3)]
        lim = self.rate_max
        return (min(max(rates[0], -lim[0]), lim[0]), min(max(rates[1], -lim[1]), lim[1]),
                min(max(rates[2], -lim[2]), lim[2]))


PARAMS: list[ParamSpec] = [
    fparam("MC_ROLL_P", 6.5, 0.0, 20.0, "1/s", "Roll angle P gain (PX4 default)"),
    fparam("MC_PITCH_P", 6.5, 0.0, 20.0, "1/s", "Pitch angle P gain"),
    fparam("MC_YAW_P", 2.8, 0.0, 10.0, "1/s", "Yaw angle P gain"),
    fparam("MC_YAW_WEIGHT", 0.4, 0.0, 1.0, "", "Yaw weight in the attitude error"),
    fparam("MC_ROLLRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Max roll rate"),
    fparam("MC_PITCHRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Max pitch rate"),
    fparam("MC_YAWRATE_MAX", 100.0, 0.0, 1800.0, "deg/s", "Max yaw rate"),
]
