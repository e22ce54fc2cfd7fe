"""Navigator: turns the navigation state into position setpoints for the position controller.

AUTO.TAKEOFF climbs to MIS_TAKEOFF_ALT above home (or the commanded altitude) and then hands
over to AUTO.LOITER at the takeoff point; AUTO.LOITER holds where it was entered (braking to a
stop first); AUTO.LAND holds the horizontal position and descends at MPC_LAND_SPEED near the
ground; AUTO.RTL climbs to RTL_RETURN_ALT, returns above home at MPC_XY_CRUISE, descends to
RTL_DESCEND_ALT and lands. Setpoints move along ramps limited by the MPC_ACC_* accelerations.
"""

from __future__ import annotations

import math
from enum import Enum

from fsw.core.params import ParamStore
from fsw.cobot.control.trajectory import Ramp
from fsw.cobot.topics import Home, NavState, PositionSetpoint, VehicleState

NAN = float("nan")
TAKEOFF_DONE_M = 0.3


class RtlPhase(Enum):
    CLIMB = "climb"
    RETURN = "return"
    DESCEND = "descend"
    LAND = "land"


class Navigator:
    def __init__(self, params: ParamStore):
        self.p = params
        self.mode: NavState | None = None
        self.hor = Ramp(2)
        self.ver = Ramp(1)
        self.goal_xy: tuple[float, float] = (0.0, 0.0)
        self.goal_z = 0.0
        self.yaw = 0.0
        self.takeoff_alt: float | None = None  # AMSL from NAV_TAKEOFF param7, else MIS_TAKEOFF_ALT
        self.rtl_phase = RtlPhase.CLIMB
        self.finished = False  # the current mode's manoeuvre is complete (takeoff reached)

    def enter(self, mode: NavState, state: VehicleState, home: Home | None) -> None:
        self.mode = mode
        self.finished = False
        x, y, z = state.pos
        self.hor.reset((x, y), (state.vel[0], state.vel[1]))
        self.ver.reset((z,), (state.vel[2],))
        self.goal_xy = (x, y)
        self.goal_z = z
        self.yaw = state.yaw
        if mode is NavState.AUTO_LOITER:
            # brake: the hold point is where the ramp comes to rest
            self.goal_xy = _stopping_point((x, y), (state.vel[0], state.vel[1]), self.p["MPC_ACC_HOR"])
            self.goal_z = _stopping_point((z,), (state.vel[2],), self.p["MPC_ACC_UP_MAX"])[0]
        elif mode is NavState.AUTO_TAKEOFF and home is not None:
            alt = self.takeoff_alt if self.takeoff_alt is not None else home.alt + self.p["MIS_TAKEOFF_ALT"]
            self.goal_z = home.pos[2] - (alt - home.alt)
        elif mode is NavState.AUTO_RTL:
            self.rtl_phase = RtlPhase.CLIMB
            if home is not None:
                self.goal_z = min(z, home.pos[2] - self.p["RTL_RETURN_ALT"])

    def hold_at(self, xy: tuple[float, float], z: float) -> None:
        """Loiter exactly at a point (the takeoff point after a takeoff)."""
        self.mode = NavState.AUTO_LOITER
        self.finished = False
        self.goal_xy = xy
        self.goal_z = z

    def update(self, state: VehicleState, home: Home | None, landed: bool, dt: float) -> PositionSetpoint:
        p = self.p
        mode = self.mode
        v_xy = p["MPC_XY_CRUISE"]
        v_up, v_down = p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"]
        if mode is NavState.AUTO_TAKEOFF:
            v_up = p["MPC_TKO_SPEED"]
            if abs(state.pos[2] - self.goal_z) < TAKEOFF_DONE_M and abs(self.ver.pos[0] - self.goal_z) < 1e-3:
                self.finished = True
        elif mode is NavState.AUTO_LAND:
            return self._land(state, home, dt)
        elif mode is NavState.AUTO_RTL and home is not None:
            sp = self._rtl(state, home, dt)
            if sp is not None:
                return sp
        return self._ramped(v_xy, v_up, v_down, dt)

    def _ramped(self, v_xy: float, v_up: float, v_down: float, dt: float) -> PositionSetpoint:
        p = self.p
        self.hor.step(self.goal_xy, v_xy, p["MPC_ACC_HOR"], dt)
        going_up = self.goal_z < self.ver.pos[0]
        self.ver.step((self.goal_z,), v_up if going_up else v_down,
                      p["MPC_ACC_UP_MAX"] if going_up else p["MPC_ACC_DOWN_MAX"], dt)
        return PositionSetpoint((self.hor.pos[0], self.hor.pos[1], self.ver.pos[0]),
                                (self.hor.vel[0], self.hor.vel[1], self.ver.vel[0]), self.yaw)

    def _land(self, state: VehicleState, home: Home | None, dt: float) -> PositionSetpoint:
        p = self.p
        self.hor.step(self.goal_xy, p["MPC_XY_CRUISE"], p["MPC_ACC_HOR"], dt)
        ground_z = home.pos[2] if home is not None else state.pos[2]
        height = ground_z - state.pos[2]
        speed = p["MPC_LAND_SPEED"] if height < p["MPC_LAND_ALT1"] else p["MPC_Z_VEL_MAX_DN"]
        return PositionSetpoint((self.hor.pos[0], self.hor.pos[1], NAN), (self.hor.vel[0], self.hor.vel[1], speed), self.yaw)

    def _rtl(self, state: VehicleState, home: Home, dt: float) -> PositionSetpoint | None:
        p = self.p
        if self.rtl_phase is RtlPhase.CLIMB and abs(state.pos[2] - self.goal_z) < 0.5:
            self.rtl_phase = RtlPhase.RETURN
            self.goal_xy = (home.pos[0], home.pos[1])
        elif self.rtl_phase is RtlPhase.RETURN and math.dist(state.pos[:2], self.goal_xy) < p["NAV_ACC_RAD"]:
            self.rtl_phase = RtlPhase.DESCEND
            self.goal_z = max(self.goal_z, home.pos[2] - p["RTL_DESCEND_ALT"])
        elif self.rtl_phase is RtlPhase.DESCEND and abs(state.pos[2] - self.goal_z) < 0.5:
            self.rtl_phase = RtlPhase.LAND
        if self.rtl_phase is RtlPhase.LAND:
            return self._land(state, home, dt)
        return None


def _stopping_point(pos: tuple[float, ...], vel: tuple[float, ...], acc: float) -> tuple[float, ...]:
    """Where a point moving at `vel` stops when it brakes at `acc`."""
    speed = math.sqrt(sum(v * v for v in vel))
    if speed < 1e-6:
        return pos
    d = speed * speed / (2 * acc)
    return tuple(pos[k] + vel[k] / speed * d for k in range(len(pos)))
