"""Navigator: turns the navigation state into position setpoints for the position controller.

AUTO.TAKEOFF climbs to MIS_TAKEOFF_ALT above home (or the commanded altitude) and then hands
over to AUTO.LOITER at the takeoff point; AUTO.LOITER holds where it was entered (braking to a
stop first); AUTO.LAND holds the horizontal position and descends at MPC_LAND_SPEED near the
ground; AUTO.RTL climbs to RTL_RETURN_ALT, returns above home at MPC_XY_CRUISE, descends to
RTL_DESCEND_ALT and lands; AUTO.MISSION flies the MissionRunner's items (taking off first
when it starts on the ground, as PX4 does); DESCEND lands without a position estimate. In
AUTO.LOITER the hold point can also move along a route (the comm chain's way to its station),
to the next point each time the vehicle is within NAV_ACC_RAD of the current one.
Setpoints move along ramps limited by the MPC_ACC_* accelerations.
"""

from __future__ import annotations

import math
from enum import Enum

from fsw.core.mavlink import mav
from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.cobot.control.trajectory import Ramp
from fsw.cobot.mission_runner import MissionRunner, Target
from fsw.cobot.topics import Home, NavState, PositionSetpoint, VehicleState

NAN = float("nan")
TAKEOFF_DONE_M = 0.3
ALT_ACCEPTANCE_M = 0.8  # PX4 NAV_MC_ALT_RAD
HEADING_MIN_DIST_M = 2.0  # closer than this the heading toward a waypoint is not updated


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
        self.route: list[tuple[float, float]] = []  # hold points still to come after goal_xy (AUTO_LOITER)
        self.takeoff_alt: float | None = None  # AMSL from NAV_TAKEOFF param7, else MIS_TAKEOFF_ALT
        self.rtl_phase = RtlPhase.CLIMB
        self.finished = False  # the current mode's manoeuvre is complete (takeoff reached)
        self.mission = MissionRunner()
        self.cruise_override: float | None = None  # DO_CHANGE_SPEED / DO_REPOSITION ground speed, m/s
        self._item_seq: int | None = None  # the mission item being flown
        self._reached_at: int | None = None  # when the item's position was reached (for its hold)
        self._mission_takeoff = False  # climbing before the first item (mission started landed)
        self._mission_landing = False  # the active item lands (NAV_LAND, or RTL's final phase)
        self._mission_landed = False  # a landing item completed: stay down until disarmed
        self.wants_rtl = False  # the mission reached a NAV_RETURN_TO_LAUNCH: the commander switches to RTL

    def enter(self, mode: NavState, state: VehicleState, home: Home | None) -> None:
        self.mode = mode
        self.finished = False
        self.route = []
        x, y, z = state.pos
        self.hor.reset((x, y), (state.vel[0], state.vel[1]))
        self.ver.reset((z,), (state.vel[2],))
        self.goal_xy = (x, y)
        self.goal_z = z
        self.yaw = state.yaw
        if mode is NavState.AUTO_LOITER:
            # brake: the hold point is where the ramp comes to rest
            gx, gy = _stopping_point((x, y), (state.vel[0], state.vel[1]), self.p["MPC_ACC_HOR"])
            self.goal_xy = (gx, gy)
            self.goal_z = _stopping_point((z,), (state.vel[2],), self.p["MPC_ACC_UP_MAX"])[0]
        elif mode is NavState.AUTO_TAKEOFF and home is not None:
            # PX4 Takeoff: a commanded altitude below home + MIS_TAKEOFF_ALT is raised to it
            minimum = home.alt + self.p["MIS_TAKEOFF_ALT"]
            alt = max(self.takeoff_alt, minimum) if self.takeoff_alt is not None else minimum
            self.goal_z = home.pos[2] - (alt - home.alt)
        elif mode is NavState.AUTO_RTL:
            self._start_rtl(z, home)
        elif mode is NavState.AUTO_MISSION:
            self._item_seq = None
            self._reached_at = None
            self._mission_landing = False
            self._mission_landed = False
            first = self.mission.active(home) if home is not None else None
            on_ground = home is not None and z > home.pos[2] - TAKEOFF_DONE_M
            self._mission_takeoff = on_ground and first is not None and first.command != mav.MAV_CMD_NAV_TAKEOFF
            if self._mission_takeoff and home is not None:
                self.goal_z = home.pos[2] - self.p["MIS_TAKEOFF_ALT"]

    def _start_rtl(self, z: float, home: Home | None) -> None:
        self.rtl_phase = RtlPhase.CLIMB
        if home is not None:
            self.goal_z = min(z, home.pos[2] - self.p["RTL_RETURN_ALT"])

    def reposition(self, state: VehicleState, xy: tuple[float, float], z: float, yaw: float) -> None:
        """DO_REPOSITION: loiter at a new point, reached along the ramps (PX4 goto)."""
        if self.mode is not NavState.AUTO_LOITER:
            self.enter(NavState.AUTO_LOITER, state, None)
        self.route = []
        self.goal_xy = xy
        self.goal_z = z
        if math.isfinite(yaw):
            self.yaw = yaw

    def follow(self, state: VehicleState, route: list[tuple[float, float]], z: float) -> None:
        """Loiter along a route of local points at one height, holding at the last (comm chain)."""
        if self.mode is not NavState.AUTO_LOITER:
            self.enter(NavState.AUTO_LOITER, state, None)
        self.route = list(route)
        self.goal_z = z
        self._next_leg(state)

    def _next_leg(self, state: VehicleState) -> None:
        """The route's next point becomes the hold point; the vehicle heads toward it."""
        self.goal_xy = self.route.pop(0)
        dn, de = self.goal_xy[0] - state.pos[0], self.goal_xy[1] - state.pos[1]
        if math.hypot(dn, de) > HEADING_MIN_DIST_M:
            self.yaw = math.atan2(de, dn)

    @property
    def landing(self) -> bool:
        """The setpoint is a landing (PX4 reports LANDED_STATE_LANDING then)."""
        if self.mode in (NavState.AUTO_LAND, NavState.DESCEND):
            return True
        if self.mode is NavState.AUTO_RTL:
            return self.rtl_phase is RtlPhase.LAND
        return self.mode is NavState.AUTO_MISSION and (self._mission_landing or self._mission_landed)

    def cruise(self) -> float:
        """Horizontal speed of auto modes: a mission's DO_CHANGE_SPEED, else a commanded one, else MPC_XY_CRUISE."""
        return self.mission.speed or self.cruise_override or self.p["MPC_XY_CRUISE"]

    def hold_at(self, xy: tuple[float, float], z: float) -> None:
        """Loiter exactly at a point (the takeoff point after a takeoff)."""
        self.mode = NavState.AUTO_LOITER
        self.finished = False
        self.goal_xy = xy
        self.goal_z = z

    def update(self, state: VehicleState, home: Home | None, landed: bool, dt: float, now: int = 0) -> PositionSetpoint:
        p = self.p
        mode = self.mode
        if mode is NavState.AUTO_MISSION and home is not None:
            return self._mission(state, home, landed, dt, now)
        if mode is NavState.DESCEND:
            return PositionSetpoint((NAN, NAN, NAN), (NAN, NAN, p["MPC_LAND_SPEED"]), NAN, (0.0, 0.0, NAN))
        v_xy = self.cruise()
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
        elif mode is NavState.AUTO_LOITER and self.route and math.dist(state.pos[:2], self.goal_xy) < p["NAV_ACC_RAD"]:
            self._next_leg(state)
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


    # --- mission ----------------------------------------------------------------------------
    def _mission(self, state: VehicleState, home: Home, landed: bool, dt: float, now: int) -> PositionSetpoint:
        p = self.p
        cruise = self.cruise()
        if self._mission_landed:
            return self._land(state, home, dt)
        if self._mission_takeoff:
            if abs(state.pos[2] - self.goal_z) < TAKEOFF_DONE_M:
                self._mission_takeoff = False
            return self._ramped(cruise, p["MPC_TKO_SPEED"], p["MPC_Z_VEL_MAX_DN"], dt)
        target = self.mission.active(home)
        if target is None:  # finished: hold where the last item left the vehicle
            self.finished = True
            return self._ramped(cruise, p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"], dt)
        if target.seq != self._item_seq:
            self._start_item(target, state, home)
        if target.command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.mission.hand_over()
            self.wants_rtl = True
            return self._ramped(cruise, p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"], dt)
        if self._mission_landing:
            if landed:
                self.mission.complete()
                self._mission_landed = True
            return self._land(state, home, dt)
        self._steer(state, target)
        if self._item_reached(state, target):
            if self._reached_at is None:
                self._reached_at = now
            if target.command == mav.MAV_CMD_NAV_LAND:
                self._mission_landing = True
            elif now - self._reached_at >= target.hold_s * 1e6:
                self.mission.complete()
        v_up = p["MPC_TKO_SPEED"] if target.command == mav.MAV_CMD_NAV_TAKEOFF else p["MPC_Z_VEL_MAX_UP"]
        return self._ramped(cruise, v_up, p["MPC_Z_VEL_MAX_DN"], dt)

    def _start_item(self, target: Target, state: VehicleState, home: Home) -> None:
        self._item_seq = target.seq
        self._reached_at = None
        self._mission_landing = False
        x, y, z = target.pos
        if not math.isnan(x):
            self.goal_xy = (x, y)
        if not math.isnan(z):
            self.goal_z = z
        if math.isfinite(target.yaw):
            self.yaw = target.yaw

    def _steer(self, state: VehicleState, target: Target) -> None:
        """PX4 MPC_YAW_MODE 0: without a yaw in the item, head toward the waypoint."""
        dn, de = self.goal_xy[0] - state.pos[0], self.goal_xy[1] - state.pos[1]
        if math.isnan(target.yaw) and math.hypot(dn, de) > HEADING_MIN_DIST_M:
            self.yaw = math.atan2(de, dn)

    def _item_reached(self, state: VehicleState, target: Target) -> bool:
        radius = target.acceptance_m or self.p["NAV_ACC_RAD"]
        near_xy = math.dist(state.pos[:2], self.goal_xy) < radius
        near_z = abs(state.pos[2] - self.goal_z) < (TAKEOFF_DONE_M if target.command == mav.MAV_CMD_NAV_TAKEOFF else ALT_ACCEPTANCE_M)
        if target.command == mav.MAV_CMD_NAV_TAKEOFF:
            return near_z
        if target.command == mav.MAV_CMD_NAV_LAND:
            return near_xy
        return near_xy and near_z


def _stopping_point(pos: tuple[float, ...], vel: tuple[float, ...], acc: float) -> tuple[float, ...]:
    """Where a point moving at `vel` stops when it brakes at `acc`."""
    speed = math.sqrt(sum(v * v for v in vel))
    if speed < 1e-6:
        return pos
    d = speed * speed / (2 * acc)
    return tuple(pos[k] + vel[k] / speed * d for k in range(len(pos)))


PARAMS: list[ParamSpec] = [
    fparam("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, "m", "Takeoff altitude above home (PX4 default)"),
    fparam("NAV_ACC_RAD", 1.0, 0.05, 200.0, "m", "Acceptance radius"),
    fparam("RTL_RETURN_ALT", 10.0, 0.0, 150.0, "m", "Return altitude above home (Cobot default)"),
    fparam("RTL_DESCEND_ALT", 5.0, 0.0, 100.0, "m", "Height above home at which RTL starts the descent"),
    fparam("MIS_DIST_1WP", 500.0, -1.0, 10000.0, "m", "Max distance from home to the first waypoint (<= 0: no check)"),
    fparam("MIS_DIST_WPS", 1000.0, -1.0, 10000.0, "m", "Max distance between two waypoints (<= 0: no check)"),
]
