"""State estimate of the vehicle from the HIL contract.

For now this passes the simulator's ground truth (HIL_STATE_QUATERNION) through, expressed in
the local NED frame around the local origin, which is fixed at the first position received (as
PX4's EKF fixes its origin at the first navigation fix). It is the seam where a filter on the
IMU and the navigation fix replaces ground truth.
"""

from __future__ import annotations

import math

from fsw.core.geo import GeoOrigin
from fsw.core.rotation import q_to_euler
from fsw.cobot.topics import VehicleState
from hil.contract import SensorStep


class GroundTruthEstimator:
    def __init__(self) -> None:
        self.origin: GeoOrigin | None = None

    def update(self, step: SensorStep) -> VehicleState:
        t = step.truth
        if self.origin is None:
            self.origin = GeoOrigin(t.lat_deg, t.lon_deg, t.alt_m)
        north, east, up = self.origin.to_local(t.lat_deg, t.lon_deg, t.alt_m)
        yaw = q_to_euler(t.q)[2]
        valid = all(math.isfinite(v) for v in (north, east, up, yaw))
        return VehicleState(step.time_usec, (north, east, -up), t.vel_ned, t.q, t.rates, yaw,
                            t.lat_deg, t.lon_deg, t.alt_m, valid)
