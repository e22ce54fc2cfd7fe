"""Failsafes as PX4's commander defines them (src/modules/commander/failsafe/failsafe.cpp).

Each condition (data link lost, manual control lost, battery levels, geofence, failure detector,
too cold: `fsw.cobot.thermal_control`)
maps through its parameter to an action. Conditions trigger on their rising edge and the action
then stays latched until its clear condition (mode change, disarm, condition gone, never). Mode
fallbacks (offboard signal lost, the intended mode can no longer run) are level-triggered and
end when the condition ends. The most severe action wins; actions that cannot run fall back
(Hold or RTL without a position → Land → Descend), as PX4's framework does.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from enum import Enum, IntEnum
from typing import Callable

from fsw.core.params import ParamSpec, ParamStore, fparam, iparam
from fsw.cobot.topics import NavState

log = logging.getLogger("failsafe")


class Action(IntEnum):
    """PX4 FailsafeBase::Action, ordered by severity."""
    NONE = 0
    WARN = 1
    FALLBACK_POSCTL = 2
    FALLBACK_ALTCTL = 3
    FALLBACK_STAB = 4
    HOLD = 5
    RTL = 6
    LAND = 7
    DESCEND = 8
    DISARM = 9
    TERMINATE = 10


class Clear(Enum):
    WHEN_CONDITION_CLEARS = "when the condition clears"
    ON_MODE_CHANGE_OR_DISARM = "on mode change or disarm"
    ON_DISARM = "on disarm"
    NEVER = "never"


@dataclass(frozen=True)
class Option:
    action: Action
    clear: Clear = Clear.ON_MODE_CHANGE_OR_DISARM
    takeover: bool = True  # the user may leave the failsafe by switching mode


NO_ACTION = Option(Action.NONE)

# NAV_DLL_ACT and NAV_RCL_ACT (gcs_connection_loss_failsafe_mode)
LINK_LOSS_OPTIONS: dict[int, Option] = {
    0: NO_ACTION,
    1: Option(Action.HOLD),
    2: Option(Action.RTL),
    3: Option(Action.LAND),
    4: NO_ACTION,  # PX4: "Hold mode, no failsafe"
    5: Option(Action.TERMINATE, Clear.NEVER, takeover=False),
    6: Option(Action.DISARM, takeover=False),
}

# GF_ACTION (geofence_violation_action)
GEOFENCE_OPTIONS: dict[int, Option] = {
    0: NO_ACTION,
    1: Option(Action.WARN),
    2: Option(Action.HOLD),
    3: Option(Action.RTL),
    4: Option(Action.TERMINATE, Clear.NEVER, takeover=False),
    5: Option(Action.LAND),
}

# SS_COLD_ACT: COM_WIND_MAX_ACT's values, which are GF_ACTION's (none, warn, hold, return, terminate, land)
COLD_OPTIONS = GEOFENCE_OPTIONS

# COM_ACT_FAIL_ACT (actuator_failure_failsafe_mode)
MOTOR_FAILURE_OPTIONS: dict[int, Option] = {
    0: Option(Action.WARN),
    1: Option(Action.HOLD, Clear.WHEN_CONDITION_CLEARS),
    2: Option(Action.LAND),
    3: Option(Action.RTL),
    4: Option(Action.TERMINATE, Clear.NEVER),
}

# COM_OBL_RC_ACT (offboard_loss_failsafe_mode): the action of the mode fallback
OFFBOARD_LOSS_ACTIONS: dict[int, Action] = {
    0: Action.FALLBACK_POSCTL,
    1: Action.FALLBACK_ALTCTL,
    2: Action.FALLBACK_STAB,
    3: Action.RTL,
    4: Action.LAND,
    5: Action.HOLD,
    6: Action.TERMINATE,
    7: Action.DISARM,
}

# Battery warning (MAV_BATTERY_CHARGE_STATE: 2 low, 3 critical, 4 emergency) x COM_LOW_BAT_ACT
BATTERY_OPTIONS: dict[tuple[int, int], Option] = {
    (2, 0): Option(Action.WARN), (2, 1): Option(Action.WARN), (2, 2): Option(Action.WARN), (2, 3): Option(Action.WARN),
    (3, 0): Option(Action.WARN), (3, 1): Option(Action.RTL), (3, 2): Option(Action.LAND), (3, 3): Option(Action.RTL),
    (4, 0): Option(Action.WARN), (4, 1): Option(Action.RTL), (4, 2): Option(Action.LAND), (4, 3): Option(Action.LAND),
}
BATTERY_WARNING_TEXT = {2: "Low battery", 3: "Critical battery", 4: "Emergency battery level"}

# The nav state each action flies, and what it falls back to when that cannot run.
ACTION_STATES: dict[Action, NavState] = {
    Action.FALLBACK_POSCTL: NavState.POSCTL,
    Action.FALLBACK_ALTCTL: NavState.ALTCTL,
    Action.FALLBACK_STAB: NavState.STABILIZED,
    Action.HOLD: NavState.AUTO_LOITER,
    Action.RTL: NavState.AUTO_RTL,
    Action.LAND: NavState.AUTO_LAND,
    Action.DESCEND: NavState.DESCEND,
}
ACTION_FALLBACK: dict[Action, Action] = {
    Action.FALLBACK_POSCTL: Action.FALLBACK_ALTCTL,
    Action.FALLBACK_ALTCTL: Action.FALLBACK_STAB,
    Action.FALLBACK_STAB: Action.RTL,
    Action.HOLD: Action.LAND,
    Action.RTL: Action.LAND,
    Action.LAND: Action.DESCEND,
    Action.DESCEND: Action.TERMINATE,  # not even an attitude: PX4's framework terminates
}
MANUAL_FALLBACKS = (Action.FALLBACK_POSCTL, Action.FALLBACK_ALTCTL, Action.FALLBACK_STAB)

# COM_DLL_EXCEPT / COM_RCL_EXCEPT bits (LinkLossExceptionBits)
EXCEPT_MISSION, EXCEPT_AUTO, EXCEPT_OFFBOARD = 1, 2, 4
AUTO_MODES = (NavState.AUTO_LOITER, NavState.AUTO_TAKEOFF, NavState.AUTO_LAND, NavState.AUTO_RTL, NavState.DESCEND)
MANUAL_MODES = (NavState.POSCTL, NavState.ALTCTL, NavState.STABILIZED, NavState.MANUAL, NavState.ACRO)


@dataclass
class Flags:
    """The failsafe conditions (PX4 failsafe_flags) as the commander sees them now."""
    gcs_connection_lost: bool = False
    manual_control_lost: bool = True
    offboard_signal_lost: bool = True
    battery_warning: int = 0
    geofence_breached: bool = False
    fd_critical_failure: bool = False
    fd_motor_failure: bool = False
    too_cold: bool = False


@dataclass
class Decision:
    action: Action
    nav_state: NavState  # what to fly now (the intended mode when action <= WARN)
    causes: list[str] = field(default_factory=list)

    @property
    def takes_control(self) -> bool:
        return self.action > Action.WARN


@dataclass
class _Latched:
    option: Option
    cause: str


class Failsafe:
    def __init__(self, params: ParamStore, on_event: Callable[[int, str], None]):
        self.p = params
        self._on_event = on_event
        self._last: dict[str, bool] = {}
        self._latched: dict[str, _Latched] = {}
        self._was_armed = False
        self._armed_at = 0
        self._manual_lost_at_arming = True
        self._battery_at_arming = 0
        self.decision = Decision(Action.NONE, NavState.AUTO_LOITER)

    # --- user interaction -------------------------------------------------------------------
    def takeover_allowed(self) -> bool:
        return all(l.option.takeover for l in self._latched.values() if l.option.action > Action.WARN)

    def user_mode_changed(self) -> None:
        """A mode switch by the user ends the failsafes that clear on a mode change."""
        self._drop(lambda l: l.option.clear is Clear.ON_MODE_CHANGE_OR_DISARM)

    # --- evaluation -------------------------------------------------------------------------
    def update(self, now: int, flags: Flags, armed: bool, intended: NavState, can_run: Callable[[NavState], bool]) -> Decision:
        self._update_arming(now, armed, flags)
        if armed:
            self._check_conditions(now, flags, intended)
        action, state = self._mode_fallback(flags, intended, can_run)
        causes = []
        for latched in self._latched.values():
            if latched.option.action > action:
                action, causes = latched.option.action, [latched.cause]
            elif latched.option.action == action and action > Action.WARN:
                causes.append(latched.cause)
        if action in ACTION_STATES:
            action, state = self._runnable(action, can_run, intended)
        elif action in (Action.DISARM, Action.TERMINATE):
            state = intended  # the commander disarms or cuts the motors; the mode stays
        if not armed:
            action, state = Action.NONE, intended
        decision = Decision(action, state if action > Action.WARN else intended, causes)
        if decision.action != self.decision.action and decision.takes_control:
            self._on_event(2, f"Failsafe activated: {decision.nav_state.name if decision.action in ACTION_STATES else decision.action.name}"
                           + (f" ({', '.join(causes)})" if causes else ""))
        elif self.decision.takes_control and not decision.takes_control and armed:
            self._on_event(5, "Failsafe cleared")
        self.decision = decision
        return decision

    def _update_arming(self, now: int, armed: bool, flags: Flags) -> None:
        if armed and not self._was_armed:
            self._armed_at = now
            self._manual_lost_at_arming = flags.manual_control_lost
            self._battery_at_arming = flags.battery_warning
        elif not armed:
            self._manual_lost_at_arming = flags.manual_control_lost
            self._drop(lambda l: l.option.clear is not Clear.NEVER)
        if not flags.manual_control_lost:
            self._manual_lost_at_arming = False
        self._was_armed = armed

    def _check_conditions(self, now: int, flags: Flags, intended: NavState) -> None:
        p = self.p
        rcl_ignored = _excepted(intended, int(p["COM_RCL_EXCEPT"])) or self._manual_lost_at_arming
        if not rcl_ignored:
            self._edge("manual control lost", flags.manual_control_lost, LINK_LOSS_OPTIONS[int(p["NAV_RCL_ACT"])])
        dll_ignored = _excepted(intended, int(p["COM_DLL_EXCEPT"])) or intended is NavState.AUTO_LAND
        if not dll_ignored:
            self._edge("data link lost", flags.gcs_connection_lost, LINK_LOSS_OPTIONS[int(p["NAV_DLL_ACT"])])
        self._edge("geofence breached", flags.geofence_breached, GEOFENCE_OPTIONS[int(p["GF_ACTION"])])
        self._edge("motor failure", flags.fd_motor_failure, MOTOR_FAILURE_OPTIONS[int(p["COM_ACT_FAIL_ACT"])])
        self._edge("too cold", flags.too_cold, COLD_OPTIONS[int(p["SS_COLD_ACT"])])
        spoolup = now < self._armed_at + p["COM_SPOOLUP_TIME"] * 1e6 + 3e6
        if spoolup:
            critical = Option(Action.DISARM, takeover=False)
        elif p["CBRK_FLIGHTTERM"] != 121212:
            critical = Option(Action.TERMINATE, Clear.NEVER, takeover=False)
        else:
            critical = Option(Action.WARN)
        self._edge("attitude failure", flags.fd_critical_failure, critical)
        # A battery already low at arming only warns until it gets worse (COM_ARM_BAT_MIN logic).
        act = int(p["COM_LOW_BAT_ACT"]) if flags.battery_warning > self._battery_at_arming else 0
        for level in (2, 3, 4):
            self._edge(BATTERY_WARNING_TEXT[level], flags.battery_warning == level, BATTERY_OPTIONS[(level, act)])

    def _edge(self, cause: str, condition: bool, option: Option) -> None:
        """Trigger `option` on the rising edge of `condition`; drop it when it clears, if so configured."""
        rising = condition and not self._last.get(cause, False)
        self._last[cause] = condition
        if rising and option.action > Action.NONE:
            log.info("failsafe condition: %s -> %s", cause, option.action.name)
            if option.action is Action.WARN:
                self._on_event(4, f"Failsafe warning: {cause}")
            self._latched[cause] = _Latched(option, cause)
        elif not condition and cause in self._latched:
            if self._latched[cause].option.clear is Clear.WHEN_CONDITION_CLEARS or self._latched[cause].option.action is Action.WARN:
                del self._latched[cause]

    def _mode_fallback(self, flags: Flags, intended: NavState, can_run: Callable[[NavState], bool]) -> tuple[Action, NavState]:
        """PX4 checkModeFallback: level-triggered replacement of a mode that cannot run."""
        action, state = Action.NONE, intended
        if flags.offboard_signal_lost and intended is NavState.OFFBOARD:
            action = OFFBOARD_LOSS_ACTIONS[int(self.p["COM_OBL_RC_ACT"])]
            if action is Action.DISARM:
                return action, intended
            state = ACTION_STATES.get(action, intended)
        if state is NavState.POSCTL and not can_run(state):
            action, state = Action.FALLBACK_ALTCTL, NavState.ALTCTL
        if state is NavState.ALTCTL and not can_run(state):
            action, state = Action.FALLBACK_STAB, NavState.STABILIZED
        if flags.manual_control_lost and action in MANUAL_FALLBACKS:
            action = LINK_LOSS_OPTIONS[int(self.p["NAV_RCL_ACT"])].action
            action = action if action > Action.WARN else Action.HOLD
            state = ACTION_STATES.get(action, state)
        if not can_run(state) and action < Action.RTL:
            action, state = Action.RTL, NavState.AUTO_RTL
        return action, state

    @staticmethod
    def _runnable(action: Action, can_run: Callable[[NavState], bool], intended: NavState) -> tuple[Action, NavState]:
        while action in ACTION_FALLBACK and not can_run(ACTION_STATES[action]):
            action = ACTION_FALLBACK[action]
        return action, ACTION_STATES.get(action, intended)

    def _drop(self, which: Callable[[_Latched], bool]) -> None:
        for cause in [c for c, l in self._latched.items() if which(l)]:
            del self._latched[cause]

    def active(self) -> list[str]:
        return sorted(f"{c}: {l.option.action.name}" for c, l in self._latched.items())


def _excepted(intended: NavState, mask: int) -> bool:
    """PX4 isFailsafeIgnored: the link-loss exception bits for the intended mode."""
    if intended is NavState.AUTO_MISSION:
        return bool(mask & EXCEPT_MISSION)
    if intended in AUTO_MODES:
        return bool(mask & EXCEPT_AUTO)
    if intended is NavState.OFFBOARD:
        return bool(mask & EXCEPT_OFFBOARD)
    return False


PARAMS: list[ParamSpec] = [
    # Data link (PX4 commander): loss of the ground station's HEARTBEAT
    fparam("COM_DL_LOSS_T", 10.0, 5.0, 300.0, "s", "Data-link loss time-out"),
    iparam("NAV_DLL_ACT", 0, 0, 6, "", "Data-link loss action: 0 off, 1 hold, 2 return, 3 land, 5 terminate, 6 disarm"),
    iparam("COM_DLL_EXCEPT", 0, 0, 31, "", "Data-link loss exceptions: 1 mission, 2 hold/auto modes, 4 offboard"),
    # Manual control (RC or MANUAL_CONTROL)
    iparam("NAV_RCL_ACT", 2, 0, 6, "", "Manual-control loss action (as NAV_DLL_ACT)"),
    iparam("COM_RCL_EXCEPT", 0, 0, 31, "", "Manual-control loss exceptions (as COM_DLL_EXCEPT)"),
    # Offboard
    fparam("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s", "Offboard setpoint loss time-out"),
    iparam("COM_OBL_RC_ACT", 0, 0, 7, "", "Offboard loss action: 0 position, 1 altitude, 2 stabilized, 3 return, 4 land, "
           "5 hold, 6 terminate, 7 disarm"),
    # Battery
    iparam("COM_LOW_BAT_ACT", 0, 0, 3, "", "Battery failsafe: 0 warn, 1 return (critical), 2 land (critical), "
           "3 return at critical, land at emergency"),
    # Geofence (the cylinder around home)
    fparam("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "Max horizontal distance from home (0: off)"),
    fparam("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "Max height above home (0: off)"),
    iparam("GF_ACTION", 1, 0, 5, "", "Geofence action: 0 none, 1 warn, 2 hold, 3 return, 4 terminate, 5 land"),
    # Failure detector and actuator failures
    iparam("COM_ACT_FAIL_ACT", 0, 0, 4, "", "Motor failure action: 0 warn, 1 hold, 2 land, 3 return, 4 terminate"),
    iparam("CBRK_FLIGHTTERM", 121212, 0, 121212, "", "Circuit breaker of flight termination (121212: disabled)"),
    fparam("COM_SPOOLUP_TIME", 1.0, 0.0, 5.0, "s", "After arming, failures disarm instead of terminating"),
]
