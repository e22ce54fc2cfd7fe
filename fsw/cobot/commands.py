"""COMMAND_LONG / COMMAND_INT of a Cobot: what each command does, answered as PX4 answers it.

Every command maps to an Answer (a MAV_RESULT and, for refusals, the STATUSTEXT reason). A
command this flight software does not implement is UNSUPPORTED; malformed parameters are
DENIED with the reason. Positions of COMMAND_INT arrive as degrees x 1e7 in x/y; those of
COMMAND_LONG as degrees in param5/param6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_UNSUPPORTED, Answer, command_params, mav
from fsw.cobot.commander import FORCE_MAGIC
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.mission_protocol import MissionProtocol
from fsw.cobot.telemetry import Telemetry
from fsw.cobot.topics import SELECTABLE_MODES, SS_MAIN_MODE, NavState

RELATIVE_FRAMES = (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


@dataclass(frozen=True)
class Command:
    command: int
    params: tuple[float, float, float, float, float, float, float]  # param1..7; 5, 6 as degrees
    frame: int  # COMMAND_INT's frame; MAV_FRAME_GLOBAL for COMMAND_LONG
    source: tuple[int, int] = (0, 0)  # the sender's system and component


def command_of(msg) -> Command:
    source = (msg.get_srcSystem(), msg.get_srcComponent())
    frame = msg.frame if msg.get_msgId() == mav.MAVLINK_MSG_ID_COMMAND_INT else mav.MAV_FRAME_GLOBAL
    return Command(msg.command, command_params(msg), frame, source)


def nav_state_of(main_mode: int, sub_mode: int) -> NavState | None:
    """The navigation state of a PX4 (main, sub) mode pair; AUTO with sub mode 0 is MISSION. PX4
    ignores the sub mode of a main mode without sub modes; the dialect's main mode has them."""
    if main_mode == 4 and sub_mode == 0:
        sub_mode = 4
    if main_mode not in (4, SS_MAIN_MODE):
        sub_mode = 0
    return SELECTABLE_MODES.get((main_mode, sub_mode))


class CommandHandler:
    def __init__(self, fsw: FlightSoftware, telemetry: Telemetry, mission: MissionProtocol):
        self.fsw = fsw
        self.telemetry = telemetry
        self.mission = mission
        self._handlers = {
            mav.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mav.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mav.MAV_CMD_NAV_LAND: lambda c: self._mode(NavState.AUTO_LAND),
            mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c: self._mode(NavState.AUTO_RTL),
            mav.MAV_CMD_NAV_LOITER_UNLIM: lambda c: self._mode(NavState.AUTO_LOITER),
            mav.MAV_CMD_DO_SET_MODE: self._set_mode,
            mav.MAV_CMD_DO_REPOSITION: self._reposition,
            mav.MAV_CMD_SS_COMM_CHAIN: self._comm_chain,
            mav.MAV_CMD_SS_DOCK: lambda c: self.fsw.docking.dock(c.params[0], c.params[1], c.source[0], c.source,
                                                                 self.fsw.now),
            mav.MAV_CMD_SS_UNDOCK: self._undock,
            mav.MAV_CMD_SS_GO_BAY: lambda c: self.fsw.bays.go(c.params[0], self.fsw.now),
            mav.MAV_CMD_SS_SAMPLE: lambda c: self.fsw.sampler.command(c.params[0], self.fsw.now),
            mav.MAV_CMD_DO_PAUSE_CONTINUE: self._pause_continue,
            mav.MAV_CMD_MISSION_START: self._mission_start,
            mav.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_mission_current,
            mav.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            mav.MAV_CMD_INJECT_FAILURE: lambda c: self.fsw.injector.command(*c.params[:3]),
            mav.MAV_CMD_SET_MESSAGE_INTERVAL: lambda c: self.telemetry.set_interval(c.params),
            mav.MAV_CMD_REQUEST_MESSAGE: lambda c: self.telemetry.request_message(c.params[0]),
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                lambda c: self.telemetry.request_message(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
        }

    def execute(self, c: Command) -> Answer:
        handler = self._handlers.get(c.command)
        if handler is None:
            return Answer(RESULT_UNSUPPORTED)
        return handler(c)

    def _undock(self, c: Command) -> Answer:
        """From a bay's plate (the bay module's), or from a partner (the docking module's)."""
        left = self.fsw.bays.leave(self.fsw.now)
        return left if left is not None else self.fsw.docking.undock(c.source[0], self.fsw.now)

    def _mode(self, target: NavState) -> Answer:
        return self.fsw.commander.request_mode(target)

    def _arm_disarm(self, c: Command) -> Answer:
        p, cmd = c.params, self.fsw.commander
        if not math.isfinite(p[0]) or round(p[0]) not in (0, 1):
            return Answer(RESULT_DENIED, "Unsupported ARM_DISARM param")
        force = math.isfinite(p[1]) and round(p[1]) == FORCE_MAGIC
        return cmd.request_arm(self.fsw.now, force) if round(p[0]) == 1 else cmd.request_disarm(force)

    def _takeoff(self, c: Command) -> Answer:
        alt = self._amsl(c, c.params[6])
        self.fsw.navigator.takeoff_alt = alt if math.isfinite(alt) else None
        return self._mode(NavState.AUTO_TAKEOFF)

    def _set_mode(self, c: Command) -> Answer:
        p = c.params
        if not all(math.isfinite(v) for v in p[:3]) or not int(p[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Answer(RESULT_UNSUPPORTED, "Mode change denied: only custom (PX4) modes are supported")
        target = nav_state_of(int(p[1]), int(p[2]))
        if target is None:
            return Answer(RESULT_UNSUPPORTED, f"Mode change denied: unknown mode {int(p[1])}.{int(p[2])}")
        return self._mode(target)

    def _reposition(self, c: Command) -> Answer:
        p = c.params
        alt = self._amsl(c, p[6])
        lat, lon = _position_or_nan(p[4], p[5])
        change_mode = math.isfinite(p[1]) and int(p[1]) & mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
        answer = self.fsw.modes.reposition(lat, lon, alt, p[3], bool(change_mode))
        if answer.ok and math.isfinite(p[0]) and p[0] > 0:
            self.fsw.navigator.cruise_override = min(p[0], self.fsw.p["MPC_XY_VEL_MAX"])
        return answer

    def _comm_chain(self, c: Command) -> Answer:
        place, spacing, altitude, heading, lat, lon, approach = c.params
        return self.fsw.modes.comm_chain(lat, lon, place, spacing, altitude, heading, approach)

    def _amsl(self, c: Command, alt: float) -> float:
        """An altitude of a command as AMSL: COMMAND_INT's relative frames count from home."""
        home = self.fsw.home.latest
        if c.frame in RELATIVE_FRAMES and math.isfinite(alt) and home is not None:
            return alt + home.alt
        return alt

    def _pause_continue(self, c: Command) -> Answer:
        """PX4: 0 pauses (HOLD), 1 continues the mission."""
        value = c.params[0]
        if not math.isfinite(value) or round(value) not in (0, 1):
            return Answer(RESULT_DENIED, "DO_PAUSE_CONTINUE: param1 must be 0 (pause) or 1 (continue)")
        return self._mode(NavState.AUTO_LOITER if round(value) == 0 else NavState.AUTO_MISSION)

    def _mission_start(self, c: Command) -> Answer:
        """PX4 switches to AUTO.MISSION; a docked pair in ROLL rolls the mission instead."""
        if self.fsw.commander.nav_state is NavState.ROLL:
            return self.fsw.pair.start_mission()
        first = c.params[0]
        if math.isfinite(first) and first >= 0:
            result = self.mission.set_current(int(first))
            if result != RESULT_ACCEPTED:
                return Answer(RESULT_DENIED, f"Mission start denied: no item {int(first)}")
        return self._mode(NavState.AUTO_MISSION)

    def _set_mission_current(self, c: Command) -> Answer:
        seq = c.params[0]
        if not math.isfinite(seq) or self.mission.set_current(int(seq)) != RESULT_ACCEPTED:
            return Answer(RESULT_DENIED, f"Mission item {seq:g} does not exist")
        return Answer(RESULT_ACCEPTED)

    def _change_speed(self, c: Command) -> Answer:
        speed = c.params[1]
        if not math.isfinite(speed):
            return Answer(RESULT_DENIED, "DO_CHANGE_SPEED: speed must be finite")
        if speed > 0:
            self.fsw.navigator.cruise_override = min(speed, self.fsw.p["MPC_XY_VEL_MAX"])
        elif speed == -1 or speed == -2:  # MAVLink: -1 no change, -2 back to the default
            if speed == -2:
                self.fsw.navigator.cruise_override = None
        else:
            return Answer(RESULT_DENIED, f"DO_CHANGE_SPEED: invalid speed {speed:g}")
        return Answer(RESULT_ACCEPTED)


def _position_or_nan(lat: float, lon: float) -> tuple[float, float]:
    """MAVLink position fields: NaN (or 0, 0 over COMMAND_INT) mean 'keep the current position';
    an infinite one goes on, to be refused."""
    if math.isnan(lat) or math.isnan(lon) or (lat == 0 and lon == 0):
        return math.nan, math.nan
    return lat, lon
