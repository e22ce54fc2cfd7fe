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

from fsw.core.bus import Topic
from fsw.core.fsm import StateMachine
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, RESULT_UNSUPPORTED, Answer
from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.cobot.failsafe import Action, Failsafe, Flags
from fsw.cobot.topics import Battery, NavState, VehicleStatus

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

# What a navigation state needs (PX4 mode_requirements): "rates" a working gyro, "attitude" an
# attitude estimate, "altitude" a height estimate, "position" a valid local position, "home" a
# home position, "manual" a fresh manual-control (RC or MANUAL_CONTROL) stream, "offboard" a
# fresh offboard setpoint stream, "mission" a valid mission; the dialect's: "docked_top" docked as
# a pair's top Cobot, "docked_base" as its base, "level" not a docked pair lying on its side.
MODE_REQUIREMENTS: dict[NavState, tuple[str, ...]] = {
    NavState.AUTO_LOITER: ("attitude", "altitude", "position"),
    NavState.AUTO_TAKEOFF: ("attitude", "altitude", "position", "home", "level"),
    NavState.AUTO_LAND: ("attitude", "altitude", "position"),
    NavState.DESCEND: ("attitude",),
    NavState.AUTO_RTL: ("attitude", "altitude", "position", "home"),
    NavState.AUTO_MISSION: ("attitude", "altitude", "position", "home", "mission"),
    NavState.POSCTL: ("attitude", "altitude", "position", "manual"),
    NavState.ALTCTL: ("attitude", "altitude", "manual"),
    NavState.MANUAL: ("attitude", "manual"),
    NavState.STABILIZED: ("attitude", "manual"),
    NavState.ACRO: ("rates", "manual"),
    NavState.OFFBOARD: ("attitude", "altitude", "position", "offboard"),
    NavState.ROLL: ("attitude", "docked_top"),
    NavState.PAIR_FOLLOW: ("attitude", "docked_base"),
}

# The modes a user (MAVLink DO_SET_MODE, NAV_* commands, RC) may select. AUTO_READY is never
# flown and DESCEND is entered by failsafes only.
USER_MODES = frozenset({
    NavState.MANUAL, NavState.ALTCTL, NavState.POSCTL, NavState.AUTO_TAKEOFF, NavState.AUTO_LOITER,
    NavState.AUTO_MISSION, NavState.AUTO_RTL, NavState.AUTO_LAND, NavState.ACRO, NavState.OFFBOARD,
    NavState.STABILIZED, NavState.ROLL,
})

# The mode transitions a user request may make, one row per current mode. PX4 puts no pairwise
# restriction between user modes (a switch is refused only for a missing requirement, during a
# failsafe that forbids takeover, or after flight termination), so every row lists every user
# mode; the table makes that rule explicit and lets tests walk it.
MODE_TRANSITIONS: dict[NavState, frozenset[NavState]] = {
    NavState.MANUAL: USER_MODES,
    NavState.ALTCTL: USER_MODES,
    NavState.POSCTL: USER_MODES,
    NavState.AUTO_READY: USER_MODES,
    NavState.AUTO_TAKEOFF: USER_MODES,
    NavState.AUTO_LOITER: USER_MODES,
    NavState.AUTO_MISSION: USER_MODES,
    NavState.AUTO_RTL: USER_MODES,
    NavState.AUTO_LAND: USER_MODES,
    NavState.DESCEND: USER_MODES,
    NavState.ACRO: USER_MODES,
    NavState.OFFBOARD: USER_MODES,
    NavState.STABILIZED: USER_MODES,
    NavState.ROLL: USER_MODES,
    NavState.PAIR_FOLLOW: USER_MODES,
}

# Modes that may be active at the moment of arming (PX4 mode_req_prevent_arming: LAND, RTL,
# DESCEND); a docked base arms to follow its top Cobot.
ARMABLE_MODES = (USER_MODES - {NavState.AUTO_LAND, NavState.AUTO_RTL}) | {NavState.PAIR_FOLLOW}
# The docked pair's modes: its own control drives the rotors (fsw/cobot/pair_control.py), not the
# control chain, and being on the ground is no reason to disarm.
PAIR_MODES = frozenset({NavState.ROLL, NavState.PAIR_FOLLOW})

REQUIREMENT_TEXT = {
    "rates": "no angular rate (gyro) data",
    "attitude": "no attitude estimate",
    "altitude": "no altitude estimate",
    "position": "no valid position estimate",
    "home": "no home position",
    "manual": "no manual control input",
    "offboard": "no offboard setpoint stream",
    "mission": "no valid mission",
    "docked_top": "not docked as a pair's top Cobot",
    "docked_base": "not docked as a pair's base",
    "level": "the docked pair lies on its side (roll it upright first)",
}


@dataclass
class Conditions:
    """What the commander knows about the vehicle at a request."""
    rates: bool = False
    attitude: bool = False
    altitude: bool = False
    position: bool = False
    home: bool = False
    manual: bool = False
    offboard: bool = False
    mission: bool = False
    docked_top: bool = False
    docked_base: bool = False
    level: bool = True
    imu: bool = False
    nav_fix: bool = False
    landed: bool = True
    battery: Battery | None = None


class Commander:
    """Arming, the user's intended mode, and the mode actually flown (the failsafe may override)."""

    def __init__(self, params: ParamStore, on_event=None, refresh=None, status: Topic[VehicleStatus] | None = None):
        self.p = params
        # what it publishes after every change: at its periodic update and at each request
        self.status: Topic[VehicleStatus] = status if status is not None else Topic(
            "vehicle_status", VehicleStatus(False, NavState.AUTO_LOITER, False, True, False, False))
        self._on_event = on_event or (lambda severity, text: None)
        self._refresh = refresh or (lambda: None)  # brings `cond` up to date before a request
        self.arming = StateMachine("arming", ARMING_TABLE, ArmingState.INIT, self._on_arming_change)
        self.intended = NavState.AUTO_LOITER
        self.nav_state = NavState.AUTO_LOITER
        self.cond = Conditions()
        self.flags = Flags()
        self.failsafe = Failsafe(params, self._on_event)
        self.terminated = False  # flight termination: outputs off until the process restarts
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
        if self.terminated:
            return "flight termination active"
        if self.arming.state is ArmingState.INIT:
            return "system not ready (sensors)"
        if not c.imu:
            return "no IMU data"
        if not c.attitude:
            return "no attitude estimate"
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
        if self.flags.too_cold and self.p["SS_COLD_ACT"] > 1:
            return f"too cold (below {self.p['SS_COLD_TEMP']:g} C)"
        if self.intended not in ARMABLE_MODES:
            return f"mode {self.intended.name} is not armable"
        if self.failsafe.decision.takes_control:
            return "failsafe active"
        return ""

    def can_run(self, mode: NavState) -> bool:
        """Whether a mode flown now may keep flying. A mission that became invalid in flight does
        not end AUTO.MISSION (PX4 loiters in it), so "mission" is only checked on entry."""
        return all(getattr(self.cond, need) for need in MODE_REQUIREMENTS.get(mode, ("never",)) if need != "mission")

    def mode_check(self, target: NavState) -> str:
        if self.terminated:
            return "flight termination active"
        if target not in MODE_TRANSITIONS[self.nav_state]:
            return f"mode {target.name} not supported"
        for need in MODE_REQUIREMENTS[target]:
            if not getattr(self.cond, need):
                return f"{target.name}: {REQUIREMENT_TEXT[need]}"
        if not self.failsafe.takeover_allowed():
            return "failsafe active, takeover not allowed"
        return ""

    # --- requests ----------------------------------------------------------------------------
    def publish_status(self) -> None:
        """vehicle_status, when anything in it changed."""
        status = VehicleStatus(self.armed, self.nav_state, self.terminated, self.arming.state is ArmingState.INIT,
                               self.failsafe.decision.takes_control, self.armed or not self.arming_check())
        if status != self.status.latest:
            self.status.publish(status)

    def request_arm(self, now: int, force: bool = False) -> Answer:
        answer = self._arm(now, force)
        self.publish_status()
        return answer

    def _arm(self, now: int, force: bool) -> Answer:
        self._refresh()
        if self.armed:
            return Answer(RESULT_ACCEPTED)
        if force and self.arming.state is not ArmingState.INIT and not self.terminated:
            reason = ""
        else:
            reason = self.arming_check()
        if reason:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Arming denied: {reason}")
        self.arming.handle(ArmingEvent.ARM)
        self._armed_at = now
        self._landed_since = None
        self._took_off = False
        return Answer(RESULT_ACCEPTED)

    def request_disarm(self, force: bool = False) -> Answer:
        answer = self._disarm_request(force)
        self.publish_status()
        return answer

    def _disarm_request(self, force: bool) -> Answer:
        if not self.armed:
            return Answer(RESULT_ACCEPTED)
        if not self.cond.landed and not force:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Disarming denied: not landed")
        self._disarm(ArmingEvent.DISARM)
        return Answer(RESULT_ACCEPTED)

    def request_mode(self, target: NavState) -> Answer:
        """A user's mode switch: it becomes the intended mode and ends a failsafe that allows it."""
        answer = self._switch(target)
        self.publish_status()
        return answer

    def _switch(self, target: NavState) -> Answer:
        if target is self.intended and not self.failsafe.decision.takes_control:
            return Answer(RESULT_ACCEPTED)
        self._refresh()
        reason = self.mode_check(target)
        if reason:
            result = RESULT_UNSUPPORTED if target not in USER_MODES else RESULT_TEMPORARILY_REJECTED
            return Answer(result, f"Mode change denied: {reason}")
        self.intended = target
        self.failsafe.user_mode_changed()
        self._fly(target)
        return Answer(RESULT_ACCEPTED)

    def set_intended(self, target: NavState) -> None:
        """The flight software's own mode switch (takeover complete, mission finished)."""
        self.intended = target
        if not self.failsafe.decision.takes_control:
            self._fly(target)
        self.publish_status()

    def _fly(self, target: NavState) -> None:
        if target is not self.nav_state:
            log.info("nav state %s -> %s", self.nav_state.name, target.name)
            self.nav_state = target

    # --- periodic ----------------------------------------------------------------------------
    def update(self, now: int) -> None:
        self._update(now)
        self.publish_status()

    def _update(self, now: int) -> None:
        c = self.cond
        if self.arming.state is ArmingState.INIT and c.imu and c.nav_fix:
            self.arming.handle(ArmingEvent.SENSORS_READY)
        elif self.arming.state is ArmingState.STANDBY and not (c.imu and c.nav_fix):
            self.arming.handle(ArmingEvent.SENSORS_LOST)
        decision = self.failsafe.update(now, self.flags, self.armed, self.intended, self.can_run)
        if decision.action is Action.TERMINATE and not self.terminated:
            self.terminated = True
            self._on_event(0, "Flight termination active")
        if decision.action is Action.DISARM and self.armed:
            self._disarm(ArmingEvent.DISARM)
            return
        self._fly(decision.nav_state)
        if self.armed and self.nav_state in PAIR_MODES:  # leaving them starts the auto-disarm clocks afresh
            self._armed_at, self._landed_since = now, None
        elif self.armed:
            self._auto_disarm(now)

    def _auto_disarm(self, now: int) -> None:
        if not self.cond.landed:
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
            self._disarm(ArmingEvent.AUTO_DISARM)

    def _disarm(self, event: ArmingEvent) -> None:
        self.arming.handle(event)
        self._armed_at = None
        self._landed_since = None
        self._took_off = False
        if self.intended in (NavState.AUTO_LAND, NavState.AUTO_RTL, NavState.AUTO_TAKEOFF):
            self.intended = NavState.AUTO_LOITER
        self._fly(self.intended)


PARAMS: list[ParamSpec] = [
    fparam("COM_DISARM_LAND", 2.0, -1.0, 20.0, "s", "Auto-disarm this long after landing (<= 0: never)"),
    fparam("COM_DISARM_PRFLT", 10.0, -1.0, 60.0, "s", "Auto-disarm if no takeoff this long after arming (<= 0: never)"),
]
