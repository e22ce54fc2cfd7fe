"""The pair module: a docked pair's own control, decentralised over its two flight softwares.

Ground control drives a docked pair through its top Cobot. In the dialect's ROLL mode the top
rolls the pair: the rates come from MANUAL_CONTROL (pitch stick: the rate about the axis, yaw
stick: the turn rate, as the report's pilot flew it), else from a fresh velocity setpoint
(SET_POSITION_TARGET_LOCAL_NED), else from the stored mission once MISSION_START is sent in ROLL
(its waypoints on the ground, at SS_ROLL_SPEED), else the pair rolls back to lying top Cobot up,
ready to take off. Flying docked, the top's usual control chain flies the pair (the allocation
scales its demand to the pair's weight and inertia).

Either way the top sends its base the pair's setpoint (SS_PAIR_SETPOINT: the rates, or the
attitude and thrust) at 10 Hz over the radio, and each Cobot computes the pair's allocation from
its own IMU and drives only its own rotors (control/pair.py). The base, hearing it, arms in
PAIR_FOLLOW and follows the last setpoint for SS_PAIR_TOUT; it idles when it stops hearing one
and disarms when told the pair is idle. A few lost frames cost nothing: every one carries the
whole setpoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, mav, Answer
from fsw.core.params import ParamStore
from fsw.core.rotation import Quat, q_rotate
from fsw.core.schedule import Module
from fsw.cobot.commander import Commander
from fsw.cobot.control.attitude import attitude_controller
from fsw.cobot.control.pair import flying_demand, pair_attitude, pair_rates
from fsw.cobot.control.rate import RateController, rate_gains
from fsw.cobot.control.roll import RollController, parking_rate, rates_for_velocity, roll_gains, steering
from fsw.cobot.manual_control import ManualInput
from fsw.cobot.mission_runner import MissionRunner
from fsw.cobot.offboard import OffboardInput
from fsw.cobot.topics import CobotBus, NavState, PairDemand, PositionSetpoint, Spool, VehicleState

IDLE, ROLL, FLY = mav.SS_PAIR_MODE_IDLE, mav.SS_PAIR_MODE_ROLL, mav.SS_PAIR_MODE_FLY
IDLE_FOR_S = 2.0  # after the pair stops, the top keeps telling the base so this long
PARK_RATE_MAX = 1.0  # rad/s rolling back to lying top Cobot up
MISSION_SLOW_M = 1.0  # within this of a waypoint the pair slows down


@dataclass
class PairSetpoint:
    """SS_PAIR_SETPOINT's content."""
    mode: int
    q: Quat
    thrust: float
    roll_rate: float
    turn_rate: float
    trim: tuple[float, float]  # ROLL: the top's integrator terms


IDLE_SETPOINT = PairSetpoint(IDLE, (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, (0.0, 0.0))


class PairControl(Module):
    name = "pair_control"

    def __init__(self, bus: CobotBus, params: ParamStore, commander: Commander, manual: ManualInput,
                 offboard: OffboardInput, mission: MissionRunner, statustext: Callable[[int, str], None]):
        self.bus = bus
        self.p = params
        self.commander = commander
        self.manual = manual
        self.offboard = offboard
        self.mission = mission
        self.statustext = statustext
        self.roll = RollController(roll_gains(params))
        self.attitude = attitude_controller(params)
        self.rate = RateController(rate_gains(params))
        self.outgoing: PairSetpoint | None = None  # what the endpoint sends the base, at 10 Hz
        self.rolling_mission = False
        self._heard: PairSetpoint | None = None
        self._heard_at = -1
        self._active_at = -1  # when the top last drove the pair
        self._following = False
        self._refusal = ""  # why the base last could not arm to follow, told once

    def retune(self) -> None:
        self.roll.gains = roll_gains(self.p)
        self.attitude = attitude_controller(self.p)
        self.rate.gains = rate_gains(self.p)

    # --- input ------------------------------------------------------------------------------------
    def received(self, source: int, msg, now: int) -> None:
        """An SS_PAIR_SETPOINT: kept when it comes from the top Cobot this one is docked under."""
        dock = self.bus.dock_status.latest
        if dock.state != mav.SS_DOCK_STATE_DOCKED or dock.role != mav.SS_DOCK_ROLE_BASE or source != dock.partner:
            return
        values = (msg.thrust, msg.roll_rate, msg.yaw_rate, *msg.q, *msg.trim)
        if msg.mode not in (IDLE, ROLL, FLY) or not all(math.isfinite(v) for v in values):
            return
        q, trim = msg.q, msg.trim
        self._heard = PairSetpoint(msg.mode, (q[0], q[1], q[2], q[3]), msg.thrust, msg.roll_rate, msg.yaw_rate,
                                   (trim[0], trim[1]))
        self._heard_at = now

    def start_mission(self) -> Answer:
        """MISSION_START in ROLL: roll the stored mission's waypoints."""
        if self.bus.vehicle_status.latest.nav_state is not NavState.ROLL:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Mission start denied: not in ROLL")
        if self.bus.mission_problem.latest:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Mission start denied: {self.bus.mission_problem.latest}")
        self.rolling_mission = True
        return Answer(RESULT_ACCEPTED, "Rolling the mission")

    # --- the step ---------------------------------------------------------------------------------
    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        dock, state = bus.dock_status.latest, bus.vehicle_state.latest
        demand: PairDemand | None = None
        if dock.state == mav.SS_DOCK_STATE_DOCKED and state is not None:
            if dock.role == mav.SS_DOCK_ROLE_ACTIVE:
                demand = self._lead(state, now, dt)
            else:
                demand = self._follow(state, now, dt)
        else:
            self.outgoing = None
            if self._following:  # undocked or pulled apart under its top
                self._stop_following()
        if bus.vehicle_status.latest.nav_state is not NavState.ROLL:
            self.rolling_mission = False
        if demand is None and bus.pair_demand.latest is not None:
            self.roll.reset()
            self.rate.reset()
        if demand is not None or bus.pair_demand.latest is not None:
            bus.pair_demand.publish(demand)

    def _lead(self, state: VehicleState, now: int, dt: float) -> PairDemand | None:
        bus = self.bus
        status = bus.vehicle_status.latest
        if status.armed and status.nav_state is NavState.ROLL:
            roll_rate, turn_rate = self._rolling_rates(state, now)
            self._active_at = now
            torque = self.roll.update(state.q, state.rates, roll_rate, turn_rate, dt)
            self.outgoing = PairSetpoint(ROLL, state.q, 0.0, roll_rate, turn_rate, (self.roll.roll_int, self.roll.turn_int))
            return PairDemand(0.0, torque)
        if status.armed:  # flying docked, or spooled down on the ground (no thrust: the base idles armed)
            target = bus.attitude_target.latest
            flying = bus.spool.latest is Spool.FLYING
            self._active_at = now
            self.outgoing = PairSetpoint(FLY, target.q, target.thrust if flying else 0.0, 0.0, 0.0, (0.0, 0.0))
        elif self._active_at >= 0 and now - self._active_at < IDLE_FOR_S * 1e6:
            self.outgoing = IDLE_SETPOINT
        else:
            self.outgoing = None
        return None

    def _rolling_rates(self, state: VehicleState, now: int) -> tuple[float, float]:
        p = self.p
        sticks = self.manual.sticks
        if sticks is not None and self.manual.fresh(now):
            return sticks.pitch * p["SS_ROLL_RATE_MAX"], sticks.yaw * p["SS_ROLL_TURN_MAX"]
        steer = steering(p, PARK_RATE_MAX)
        sp = self.offboard.setpoint
        if (self.offboard.fresh(now) and isinstance(sp, PositionSetpoint)
                and math.isfinite(sp.vel[0]) and math.isfinite(sp.vel[1])):
            return rates_for_velocity((sp.vel[0], sp.vel[1]), state.q, steer)
        if self.rolling_mission:
            velocity = self._mission_velocity(state)
            if velocity is not None:
                return rates_for_velocity(velocity, state.q, steer)
        return parking_rate(state.q, steer), 0.0

    def _mission_velocity(self, state: VehicleState) -> tuple[float, float] | None:
        """Toward the mission's current waypoint on the ground; items with nowhere to roll to
        (takeoff, land here, return) count as done. None once the mission is finished."""
        home, runner = self.bus.home.latest, self.mission
        if home is None:
            return None
        target = runner.active(home)
        while target is not None and not math.isfinite(target.pos[0]):
            runner.complete()
            target = runner.active(home)
        if target is None:
            self.rolling_mission = False
            self.statustext(6, "Rolled mission finished")
            return None
        face = q_rotate(state.q, (0.0, 0.0, self.p["SS_DOCK_FACE_H"]))  # the axle: the docking plane's middle
        north, east = target.pos[0] - state.pos[0] - face[0], target.pos[1] - state.pos[1] - face[1]
        distance = math.hypot(north, east)
        if distance < (target.acceptance_m or self.p["NAV_ACC_RAD"]):
            runner.complete()
            return 0.0, 0.0
        speed = self.p["SS_ROLL_SPEED"] * min(1.0, distance / MISSION_SLOW_M)
        return speed * north / distance, speed * east / distance

    def _stop_following(self) -> None:
        self._following = False
        self.commander.request_disarm()
        self.commander.set_intended(NavState.AUTO_LOITER)

    def _follow(self, state: VehicleState, now: int, dt: float) -> PairDemand | None:
        heard, cmd = self._heard, self.commander
        fresh = heard is not None and now - self._heard_at <= self.p["SS_PAIR_TOUT"] * 1e6
        if heard is None or not fresh or heard.mode == IDLE:
            if self._following and (heard is None or heard.mode == IDLE or self.bus.land_detected.latest):
                self._stop_following()
            return None
        if not self._following or not cmd.armed:
            cmd.set_intended(NavState.PAIR_FOLLOW)
            answer = cmd.request_arm(now)
            if not answer.ok:
                if answer.reason != self._refusal:
                    self._refusal = answer.reason
                    self.statustext(4, f"Pair: cannot follow the top Cobot, {answer.reason}")
                self._following = False
                return None
            self._following = True
            self._refusal = ""
        top = False
        q, rates = pair_attitude(state.q, top), pair_rates(state.rates, top)
        if heard.mode == ROLL:
            return PairDemand(0.0, self.roll.update(q, rates, heard.roll_rate, heard.turn_rate, dt, heard.trim))
        if heard.thrust <= 0.0:
            return None
        # Flying, the base shares the tilt only: both Cobots' tilts are referenced to gravity and
        # agree, their headings each to its own magnetometer and do not, and an integrator would
        # wind up on what the top's own loops hold; the top gives the yaw and the trim.
        roll_sp, pitch_sp, _ = self.attitude.update(q, heard.q, 0.0)
        torque = self.rate.update(rates, (roll_sp, pitch_sp, rates[2]), dt, integrate=False)
        thrust, pair_torque = flying_demand(heard.thrust, (torque[0], torque[1], 0.0), self.p)
        return PairDemand(thrust, pair_torque)
