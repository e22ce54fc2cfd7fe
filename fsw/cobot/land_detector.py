"""Land detector (PX4 MulticopterLandDetector, simplified to its two decisive stages).

In the air -> landed when, for LNDMC_TRIG_TIME, the vehicle barely moves and either the thrust is
low or a commanded descent makes no progress (ground contact). Landed -> in the air when, armed,
it rises 0.3 m above where it landed or climbs faster than LNDMC_Z_VEL_MAX.
"""

from __future__ import annotations

import math

from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.cobot.topics import VehicleState

LIFTOFF_HEIGHT_M = 0.3


class LandDetector:
    def __init__(self, params: ParamStore):
        self.p = params
        self.landed = True
        self.ground_z = 0.0
        self._since: int | None = None

    def update(self, state: VehicleState, armed: bool, thrust: float, vel_sp_z: float) -> bool:
        p = self.p
        vz = state.vel[2]
        if not armed:
            self.landed = True
            self._since = None
            self.ground_z = state.pos[2]
            return True
        if self.landed:
            if self.ground_z - state.pos[2] > LIFTOFF_HEIGHT_M or -vz > p["LNDMC_Z_VEL_MAX"] * 2:
                self.landed = False
            else:
                self.ground_z = max(self.ground_z, state.pos[2])
            return self.landed
        still = abs(vz) < p["LNDMC_Z_VEL_MAX"] and math.hypot(state.vel[0], state.vel[1]) < p["LNDMC_XY_VEL_MAX"]
        low_thrust = thrust < 0.3 * p["MPC_THR_HOVER"]
        blocked_descent = vel_sp_z > 0.2 and vz < 0.1
        if still and (low_thrust or blocked_descent):
            if self._since is None:
                self._since = state.time_usec
            elif state.time_usec - self._since >= p["LNDMC_TRIG_TIME"] * 1e6:
                self.landed = True
                self.ground_z = state.pos[2]
                self._since = None
        else:
            self._since = None
        return self.landed


PARAMS: list[ParamSpec] = [
    fparam("LNDMC_Z_VEL_MAX", 0.25, 0.05, 5.0, "m/s", "Land detector: max vertical speed"),
    fparam("LNDMC_XY_VEL_MAX", 0.5, 0.05, 5.0, "m/s", "Land detector: max horizontal speed"),
    fparam("LNDMC_TRIG_TIME", 1.0, 0.1, 10.0, "s", "Land detector: time the conditions must hold"),
]
