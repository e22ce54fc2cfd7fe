"""The Cobot's MAVLink endpoint: routes received messages and sends what the Cobot has to say.

Telemetry streams live in `telemetry.py`, commands in `commands.py`, the mission protocol in
`mission_protocol.py`; this module owns the parameter protocol, offboard and manual-control
inputs, the ground station's HEARTBEAT (for the data-link-loss failsafe) and the glue between
the stored mission and the navigator. Every COMMAND_LONG / COMMAND_INT addressed to this system
gets a COMMAND_ACK; refusals also get a STATUSTEXT with the reason. Messages for other systems
or components are ignored (mavlink-router rules), as PX4 ignores them.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable

from fsw.core.mavlink import (
    STATUSTEXT_LEN, statustext_messages,
    RESULT_ACCEPTED, RESULT_IN_PROGRESS, Codec, MAVLinkMessage, frame_target, mav, param_value_from_wire,
    param_value_to_wire,
)
from fsw.core.keys import HOMEBASE_SYSID, is_cobot
from fsw.core.params import INT, ParamError, ParamStore
from fsw.cobot.commands import CommandHandler, command_of
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.manual_control import sticks_from_manual_control
from fsw.cobot.mission import MISSION, MissionStore
from fsw.cobot.mission_protocol import MissionProtocol
from fsw.cobot.offboard import OffboardError
from fsw.cobot.telemetry import Built, Telemetry
from fsw.cobot.topics import NavState

log = logging.getLogger("mavlink")

AUTOPILOT_COMPONENT = mav.MAV_COMP_ID_AUTOPILOT1
MISSION_CURRENT_INTERVAL_S = 1.0  # PX4's mission manager sends MISSION_CURRENT once a second
SAMPLER_STATUS_INTERVAL_S = 1.0
PARTNER_STATUS_US = 100_000  # SS_DOCK_STATUS to a docking partner at 10 Hz
PAIR_SETPOINT_US = 100_000  # SS_PAIR_SETPOINT from a docked pair's top Cobot to its base at 10 Hz
# Commands PX4 also takes when addressed to every system (target_system 0).
BROADCAST_COMMANDS = frozenset({mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mav.MAV_CMD_REQUEST_PROTOCOL_VERSION})


class MavlinkEndpoint:
    def __init__(self, sysid: int, fsw: FlightSoftware, params: ParamStore, send: Callable[[bytes], None],
                 mission_path: Path | None = None, send_to: Callable[[int, bytes], None] | None = None):
        self.sysid = sysid
        self.fsw = fsw
        self.params = params
        self.codec = Codec(sysid, AUTOPILOT_COMPONENT)
        self._send = send
        # frames for another Cobot (a docking partner); without a radio of its own, the one link
        self._send_to: Callable[[int, bytes], None] = send_to or (lambda sysid, frame: send(frame))
        self.ignored = 0
        self._text_id = 0
        self.telemetry = Telemetry(sysid, self.codec, fsw.bus, params, self.send)
        self.missions = MissionStore(mission_path)
        self.mission = MissionProtocol(self.codec.mav, self.send, self.missions, sysid, AUTOPILOT_COMPONENT)
        self.commands = CommandHandler(fsw, self.telemetry, self.mission)
        self.telemetry.add_builder(mav.MAVLINK_MSG_ID_MISSION_CURRENT, self._mission_current, MISSION_CURRENT_INTERVAL_S)
        self.missions.on_change(self._mission_changed)
        fsw.modes.load_mission(self.missions.items(MISSION), self.missions.current_seq, True)
        fsw.docking.send_command = self._command_to_cobot
        fsw.docking.final_answer = self._answer  # the answer to a command acknowledged IN_PROGRESS (the dock)
        fsw.bays.send_command = self._command_to_homebase
        fsw.sampler.changed = lambda: self.send(self._sampler_status())
        self.telemetry.add_builder(mav.MAVLINK_MSG_ID_SS_SAMPLER_STATUS, self._sampler_status, SAMPLER_STATUS_INTERVAL_S)
        self._next_partner_status = 0
        self._next_pair_setpoint = 0
        self._inputs: dict[int, Callable[[MAVLinkMessage], None]] = {
            mav.MAVLINK_MSG_ID_COMMAND_LONG: self._command,
            mav.MAVLINK_MSG_ID_COMMAND_INT: self._command,
            mav.MAVLINK_MSG_ID_COMMAND_ACK: self._command_ack,
            mav.MAVLINK_MSG_ID_SS_DOCK_STATUS: self._dock_status,
            mav.MAVLINK_MSG_ID_SS_BAY_STATUS: self._bay_status,
            mav.MAVLINK_MSG_ID_SS_PAIR_SETPOINT: self._pair_setpoint,
            mav.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self._param_list,
            mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self._param_read,
            mav.MAVLINK_MSG_ID_PARAM_SET: self._param_set,
            mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self._position_target,
            mav.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: self._attitude_target,
            mav.MAVLINK_MSG_ID_MANUAL_CONTROL: self._manual_control,
        }

    # --- output -----------------------------------------------------------------------------
    def send(self, msg: Built) -> None:
        """A message, or a frame packed already (the busiest telemetry streams)."""
        if isinstance(msg, bytes):
            self._send(msg)
        elif msg is not None:
            self._send(self.codec.encode(msg))

    def statustext(self, severity: int, text: str) -> None:
        """A STATUSTEXT; a text longer than one message goes in MAVLink 2 chunks sharing an id."""
        log.info("STATUSTEXT %d %s", severity, text)
        if len(text.encode()) > STATUSTEXT_LEN:
            self._text_id = self._text_id % 65535 + 1
        for msg in statustext_messages(self.codec.mav, severity, text, self._text_id):
            self.send(msg)

    def custom_mode(self) -> int:
        return self.telemetry.custom_mode()

    def after_step(self, now_usec: int) -> None:
        """Once per simulation step: mission progress, protocol time-outs, due streams, and the
        docking status a partner flies by."""
        runner = self.fsw.navigator.mission
        reached = runner.drain_reached()
        for seq in reached:
            self.send(self.mission.reached(seq))
        if reached and runner.current < len(runner.items) and runner.current != self.missions.current_seq:
            self.missions.set_current(runner.current)
            self.send(self._mission_current())
        self.mission.tick(now_usec)
        self.telemetry.run_streams(now_usec)
        dock = self.fsw.bus.dock_status.latest
        if dock.partner and dock.state != mav.SS_DOCK_STATE_IDLE and now_usec >= self._next_partner_status:
            self._next_partner_status = now_usec + PARTNER_STATUS_US
            status = self.telemetry.dock_status()
            if status is not None:
                self._send_to(dock.partner, self.codec.encode(status))
        sp = self.fsw.pair.outgoing
        if sp is not None and now_usec >= self._next_pair_setpoint:
            self._next_pair_setpoint = now_usec + PAIR_SETPOINT_US
            self._send_to(dock.partner, self.codec.encode(self.codec.mav.ss_pair_setpoint_encode(
                now_usec // 1000 & 0xFFFFFFFF, sp.mode, sp.q, sp.thrust, sp.roll_rate, sp.turn_rate, sp.trim)))

    # --- input ------------------------------------------------------------------------------
    def handle(self, msg: MAVLinkMessage) -> None:
        mid = msg.get_msgId()
        if mid == mav.MAVLINK_MSG_ID_HEARTBEAT:
            if msg.type == mav.MAV_TYPE_GCS and msg.get_srcSystem() != self.sysid:
                self.fsw.gcs_heartbeat()
            return
        if self.mission.handle(msg, self.fsw.now):
            return
        system, component = frame_target(msg)
        if system not in (0, self.sysid) or component not in (0, AUTOPILOT_COMPONENT):
            self.ignored += 1
            return
        handler = self._inputs.get(mid)
        if handler is not None:
            handler(msg)

    def _command(self, msg: MAVLinkMessage) -> None:
        if msg.target_system == 0 and msg.command not in BROADCAST_COMMANDS:
            self.ignored += 1  # PX4 evaluate_target_ok: a command must name this system
            return
        answer = self.commands.execute(command_of(msg))
        self._answer((msg.get_srcSystem(), msg.get_srcComponent()), msg.command, answer.result, answer.reason)

    def _answer(self, to: tuple[int, int], command: int, result: int, reason: str) -> None:
        """COMMAND_ACK, and the reason as a STATUSTEXT; a Cobot that asked hears it directly."""
        ack = self.codec.mav.command_ack_encode(command, result, 0, 0, to[0], to[1])
        if is_cobot(to[0]) and to[0] != self.sysid:
            self._send_to(to[0], self.codec.encode(ack))
        else:
            self.send(ack)
        if reason:
            ok = result in (RESULT_ACCEPTED, RESULT_IN_PROGRESS)
            self.statustext(mav.MAV_SEVERITY_INFO if ok else mav.MAV_SEVERITY_CRITICAL, reason)

    def _command_to_cobot(self, target: int, command: int, p1: float, p2: float) -> None:
        self._send_to(target, self.codec.encode(self.codec.mav.command_long_encode(
            target, AUTOPILOT_COMPONENT, command, 0, p1, p2, 0.0, 0.0, 0.0, 0.0, 0.0)))

    def _command_to_homebase(self, command: int, params: tuple[float, ...]) -> None:
        """A request of the bay module's; one with a site (a sample's) as COMMAND_INT, in degE7."""
        m = self.codec.mav
        p = (tuple(params) + (0.0,) * 7)[:7]
        if command == mav.MAV_CMD_SS_SAMPLE_HANDOVER:
            msg = m.command_int_encode(HOMEBASE_SYSID, 0, mav.MAV_FRAME_GLOBAL, command, 0, 0, p[0], p[1], p[2], p[3],
                                       round(p[4] * 1e7), round(p[5] * 1e7), p[6])
        else:
            msg = m.command_long_encode(HOMEBASE_SYSID, 0, command, 0, *p)
        self.send(msg)

    def _sampler_status(self) -> MAVLinkMessage:
        return self.fsw.sampler.status(self.codec.mav, self.fsw.now)

    def _bay_status(self, msg: MAVLinkMessage) -> None:
        if msg.get_srcSystem() == HOMEBASE_SYSID:
            self.fsw.bays.bay_status(msg)

    def _command_ack(self, msg: MAVLinkMessage) -> None:
        """A Cobot's answer to a request of this one's (the docking partner's), or the Home-base's (a bay's)."""
        source = msg.get_srcSystem()
        if source == HOMEBASE_SYSID:
            self.fsw.bays.homebase_answered(msg.command, msg.result)
        elif is_cobot(source):
            self.fsw.docking.partner_answered(source, msg.command, msg.result)

    def _dock_status(self, msg: MAVLinkMessage) -> None:
        source = msg.get_srcSystem()
        if is_cobot(source) and source != self.sysid:
            self.fsw.docking.partner_status(source, msg, self.fsw.now)

    def _pair_setpoint(self, msg: MAVLinkMessage) -> None:
        source = msg.get_srcSystem()
        if is_cobot(source) and source != self.sysid:
            self.fsw.pair.received(source, msg, self.fsw.now)

    # --- offboard and manual control ------------------------------------------------------------
    def _position_target(self, msg: MAVLinkMessage) -> None:
        try:
            self.fsw.offboard.position_target(
                self.fsw.now, msg.coordinate_frame, msg.type_mask, (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz),
                (msg.afx, msg.afy, msg.afz), msg.yaw, msg.yaw_rate, self.fsw.state.latest)
        except OffboardError as exc:  # PX4 drops such setpoints silently; the log says why
            log.debug("offboard setpoint ignored: %s", exc)

    def _attitude_target(self, msg: MAVLinkMessage) -> None:
        try:
            self.fsw.offboard.attitude_target(self.fsw.now, msg.type_mask, tuple(msg.q),
                                              (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate), msg.thrust)
        except OffboardError as exc:
            log.debug("attitude setpoint ignored: %s", exc)

    def _manual_control(self, msg: MAVLinkMessage) -> None:
        self.fsw.manual.update(sticks_from_manual_control(msg.x, msg.y, msg.z, msg.r), self.fsw.now)

    # --- mission ----------------------------------------------------------------------------
    def _mission_changed(self, mission_type: int, items_changed: bool) -> None:
        if mission_type == MISSION:
            self.fsw.modes.load_mission(self.missions.items(MISSION), self.missions.current_seq, items_changed)

    def _mission_current(self) -> MAVLinkMessage:
        fsw = self.fsw
        runner = fsw.navigator.mission
        if not runner.items:
            state = mav.MISSION_STATE_NO_MISSION
        elif runner.finished:
            state = mav.MISSION_STATE_COMPLETE
        elif fsw.commander.nav_state is NavState.AUTO_MISSION:
            state = mav.MISSION_STATE_ACTIVE
        elif fsw.commander.intended is NavState.AUTO_LOITER and runner.current > 0:
            state = mav.MISSION_STATE_PAUSED
        else:
            state = mav.MISSION_STATE_NOT_STARTED
        in_mission = 1 if fsw.commander.nav_state is NavState.AUTO_MISSION else 0
        return self.mission.current_message(state, in_mission)

    # --- parameters -------------------------------------------------------------------------
    def _param_list(self, msg: MAVLinkMessage) -> None:
        for i in range(len(self.params)):
            self._param_value(self.params.name_at(i))

    def _param_value(self, name: str) -> None:
        spec = self.params.spec(name)
        ptype = mav.MAV_PARAM_TYPE_INT32 if spec.type == INT else mav.MAV_PARAM_TYPE_REAL32
        value = param_value_to_wire(self.params[name], ptype)
        self.send(self.codec.mav.param_value_encode(name.encode(), value, ptype, len(self.params), self.params.index(name)))

    def _param_read(self, msg: MAVLinkMessage) -> None:
        name = _param_name(msg.param_id)
        try:
            name = self.params.name_at(msg.param_index) if msg.param_index >= 0 else name
        except ParamError:
            self.statustext(mav.MAV_SEVERITY_INFO, f"[pm] no param at index {msg.param_index}")
            return
        if name not in self.params:
            self.statustext(mav.MAV_SEVERITY_INFO, f"[pm] unknown param: {name}")
            return
        self._param_value(name)

    def _param_set(self, msg: MAVLinkMessage) -> None:
        name = _param_name(msg.param_id)
        if name not in self.params:
            self.statustext(mav.MAV_SEVERITY_INFO, f"[pm] unknown param: {name}")
            return
        spec = self.params.spec(name)
        wire_is_int = msg.param_type != mav.MAV_PARAM_TYPE_REAL32
        if (spec.type == INT) != wire_is_int:
            self.statustext(mav.MAV_SEVERITY_WARNING, f"[pm] {name}: wrong type")
        else:
            try:
                self.params.set(name, param_value_from_wire(msg.param_value, msg.param_type))
            except ParamError as exc:
                self.statustext(mav.MAV_SEVERITY_WARNING, f"[pm] {exc}")
        self._param_value(name)  # the value now held, changed or not


def _param_name(raw: str | bytes) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]
