"""Commander: arming state machine, navigation-state (mode) requests, arming checks, auto-disarm.

Two explicit tables drive it. ARMING_TABLE is the arming state machine. MODE_REQUIREMENTS says
what each navigation state needs before the commander switches to it; a mode outside the table
is not flown by this flight software and is refused as PX4 refuses an unsupported mode. Every
refusal carries a reason, which the MAVLink endpoint sends as a STATUSTEXT with the COMMAND_ACK.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import Enum

from fsw.core.fsm import StateMachine
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, RESULT_UNSUPPORTED
from fsw.core.params import ParamStore
from fsw.cobot.topics import Battery, NavState

log = logging.getLogger("commander")

FORCE_MAGIC = 21196  # PX4/MAVLink: param2 of ARM_DISARM that forces the transition


class ArmingState(Enum):
    INIT = "init"  # waiting for sensors
    STANDBY = "standby"
    ARMED = "armed"


class ArmingEvent(Enum):
    SENSORS_READY = "sensors ready"
    SENSORS_LOST = "sensors lost"
    ARM = "arm"
    DISARM = "disarm"
    AUTO_DISARM = "auto disarm"


ARMING_TABLE: dict[tuple[ArmingState, ArmingEvent], ArmingState] = {
    (ArmingState.INIT, ArmingEvent.SENSORS_READY): ArmingState.STANDBY,
    (ArmingState.STANDBY, ArmingEvent.SENSORS_LOST): ArmingState.INIT,
    (ArmingState.STANDBY, ArmingEvent.ARM): ArmingState.ARMED,
    (ArmingState.ARMED, ArmingEvent.ARM): ArmingState.ARMED,
    (ArmingState.ARMED, ArmingEvent.DISARM): ArmingState.STANDBY,
    (ArmingState.ARMED, ArmingEvent.AUTO_DISARM): ArmingState.STANDBY,
    (ArmingState.STANDBY, ArmingEvent.DISARM): ArmingState.STANDBY,
}

# What a navigation state needs: "position" a valid local position, "home" a home position,
# "manual" a manual-control (RC or MANUAL_CONTROL) stream, "offboard" an offboard setpoint
# stream, "mission" a valid mission. Manual, offboard and mission inputs arrive with the mission
# and offboard work; until then those modes are refused for want of their input.
MODE_REQUIREMENTS: dict[NavState, tuple[str, ...]] = {
    NavState.AUTO_LOITER: ("position",),
    NavState.AUTO_TAKEOFF: ("position", "home"),
    NavState.AUTO_LAND: (),
    NavState.AUTO_RTL: ("position", "home"),
    NavState.AUTO_MISSION: ("position", "home", "mission"),
    NavState.POSCTL: ("position", "manual"),
    NavState.ALTCTL: ("manual",),
    NavState.MANUAL: ("manual",),
    NavState.STABILIZED: ("manual",),
    NavState.ACRO: ("manual",),
    NavState.OFFBOARD: ("position", "offboard"),
}

# Modes that may be active at the moment of arming (PX4 refuses to arm in LAND and RTL).
ARMABLE_MODES = {NavState.AUTO_LOITER, NavState.AUTO_TAKEOFF, NavState.AUTO_MISSION, NavState.POSCTL,
                 NavState.ALTCTL, NavState.MANUAL, NavState.STABILIZED, NavState.ACRO, NavState.OFFBOARD}

REQUIREMENT_TEXT = {
    "position": "no valid position estimate",
    "home": "no home position",
    "manual": "no manual control input",
    "offboard": "no offboard setpoint stream",
    "mission": "no valid mission",
}


@dataclass
class Conditions:
    """What the commander knows about the vehicle at a request."""
    position: bool = False
    home: bool = False
    manual: bool = False
    offboard: bool = False
    mission: bool = False
    imu: bool = False
    nav_fix: bool = False
    landed: bool = True
    battery: Battery | None = None


@dataclass
class Answer:
    result: int
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.result == RESULT_ACCEPTED


class Commander:
    def __init__(self, params: ParamStore, on_event=None):
        self.p = params
        self.arming = StateMachine("arming", ARMING_TABLE, ArmingState.INIT, self._on_arming_change)
        self.nav_state = NavState.AUTO_LOITER
        self.cond = Conditions()
        self._on_event = on_event or (lambda severity, text: None)
        self._armed_at: int | None = None
        self._landed_since: int | None = None
        self._took_off = False

    @property
    def armed(self) -> bool:
        return self.arming.state is ArmingState.ARMED

    def _on_arming_change(self, old: ArmingState, new: ArmingState, event: ArmingEvent) -> None:
        if new is ArmingState.ARMED:
            self._on_event(6, "Armed")
        elif old is ArmingState.ARMED:
            self._on_event(6, "Disarmed" + (" (auto, landed)" if event is ArmingEvent.AUTO_DISARM else ""))

    # --- checks ------------------------------------------------------------------------------
    def arming_check(self) -> str:
        """The first reason arming would be refused now, or '' when it is allowed."""
        c = self.cond
        if self.arming.state is ArmingState.INIT:
            return "system not ready (sensors)"
        if not c.imu:
            return "no IMU data"
        if not c.nav_fix:
            return "no navigation fix"
        if not c.position:
            return "no valid position estimate"
        if not c.home:
            return "no home position"
        b = c.battery
        if b is None or b.remaining < 0:
            return "no battery data"
        if b.remaining < self.p["BAT_LOW_THR"]:
            return f"low battery ({b.remaining * 100:.0f}% < {self.p['BAT_LOW_THR'] * 100:.0f}%)"
        if self.nav_state not in ARMABLE_MODES:
            return f"mode {self.nav_state.name} is not armable"
        return ""

    def mode_check(self, target: NavState) -> str:
        needs = MODE_REQUIREMENTS.get(target)
        if needs is None:
            return f"mode {target.name} not supported"
        for need in needs:
            if not getattr(self.cond, need):
                return f"{target.name}: {REQUIREMENT_TEXT[need]}"
        return ""

    # --- requests ----------------------------------------------------------------------------
    def request_arm(self, now: int, force: bool = False) -> Answer:
        if self.armed:
            return Answer(RESULT_ACCEPTED)
        reason = "" if force and self.arming.state is not ArmingState.INIT else self.arming_check()
        if reason:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Arming denied: {reason}")
        self.arming.handle(ArmingEvent.ARM)
        self._armed_at = now
        self._landed_since = None
        self._took_off = False
        return Answer(RESULT_ACCEPTED)

    def request_disarm(self, force: bool = False) -> Answer:
        if not self.armed:
            return Answer(RESULT_ACCEPTED)
        if not self.cond.landed and not force:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Disarming denied: not landed")
        self.arming.handle(ArmingEvent.DISARM)
        self._after_disarm()
        return Answer(RESULT_ACCEPTED)

    def request_mode(self, target: NavState) -> Answer:
        if target is self.nav_state:
            return Answer(RESULT_ACCEPTED)
        reason = self.mode_check(target)
        if reason:
            result = RESULT_UNSUPPORTED if target not in MODE_REQUIREMENTS else RESULT_TEMPORARILY_REJECTED
            return Answer(result, f"Mode change denied: {reason}")
        self.set_nav_state(target)
        return Answer(RESULT_ACCEPTED)

    def set_nav_state(self, target: NavState) -> None:
        if target is not self.nav_state:
            log.info("nav state %s -> %s", self.nav_state.name, target.name)
            self.nav_state = target

    # --- periodic ----------------------------------------------------------------------------
    def update(self, now: int) -> None:
        c = self.cond
        if self.arming.state is ArmingState.INIT and c.imu and c.nav_fix:
            self.arming.handle(ArmingEvent.SENSORS_READY)
        elif self.arming.state is ArmingState.STANDBY and not (c.imu and c.nav_fix):
            self.arming.handle(ArmingEvent.SENSORS_LOST)
        if not self.armed:
            return
        if not c.landed:
            self._took_off = True
            self._landed_since = None
            return
        if self._landed_since is None:
            self._landed_since = now
        if self._took_off:
            delay = self.p["COM_DISARM_LAND"]
            since = self._landed_since
        else:
            delay = self.p["COM_DISARM_PRFLT"]
            since = self._armed_at if self._armed_at is not None else now
        if delay > 0 and now - since >= delay * 1e6:
            self.arming.handle(ArmingEvent.AUTO_DISARM)
            self._after_disarm()

    def _after_disarm(self) -> None:
        self._armed_at = None
        self._landed_since = None
        self._took_off = False
        if self.nav_state in (NavState.AUTO_LAND, NavState.AUTO_RTL, NavState.AUTO_TAKEOFF):
            self.set_nav_state(NavState.AUTO_LOITER)
