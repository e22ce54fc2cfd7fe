"""The Cobot's MAVLink endpoint through real bytes: a ground station (255/190) talks to cobot 1.

Every message the ground station sends is encoded with `Codec` and parsed back with
`DatagramParser` before the endpoint handles it, and everything the endpoint answers is parsed
from its outbox. The FlightSoftware behind it is fed SensorSteps recorded once per module from a
ClosedLoop (the real pybullet Cobot and its sensor models): GROUND_S on the ground, then the
takeoff commanded, flown until it holds. The flight software is deterministic, so replaying the
steps into a fresh FlightSoftware gives each test its own vehicle, on the ground or in the air,
for a fraction of a live simulation.
"""

import math
from dataclasses import dataclass

import pytest

from fsw.cobot.flight import FlightSoftware
from fsw.cobot.manual_control import Sticks
from fsw.cobot.mavlink_endpoint import MavlinkEndpoint
from fsw.cobot.mission import MISSION, MissionItem
from fsw.cobot.node import ends_signal_failure
from fsw.cobot.params import ALL as FSW_PARAMS
from fsw.cobot.topics import SELECTABLE_MODES, AttitudeSetpoint, NavState, PositionSetpoint
from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_DENIED, RESULT_TEMPORARILY_REJECTED, RESULT_UNSUPPORTED, Codec, DatagramParser, mav,
    param_value_from_wire, param_value_to_wire, px4_custom_mode, px4_mode_parts,
)
from fsw.core.params import ParamStore
from tests.closed_loop import ClosedLoop

NAN = math.nan
SYSID = 1
GCS = (255, mav.MAV_COMP_ID_MISSIONPLANNER)
GROUND_S = 3.0  # recorded on the ground before the takeoff
SETUP_STEPS = 300  # 1.2 s: estimator, position and home ready; the other 450 ground steps are left to the test
SPARE_FLYING_STEPS = 125  # 0.5 s of hover left to a flying test
OVERRIDES = {"MIS_TAKEOFF_ALT": 1.0}  # in the recording and every replay: a short takeoff is a cheap one

ACK, TEXT = mav.MAVLINK_MSG_ID_COMMAND_ACK, mav.MAVLINK_MSG_ID_STATUSTEXT
HEARTBEAT, MISSION_CURRENT = mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_MISSION_CURRENT
REL_INT = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
CHANGE_MODE = mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


@dataclass(frozen=True)
class Recording:
    steps: tuple
    takeoff_at: int  # steps on the ground before NAV_TAKEOFF and ARM


@pytest.fixture(scope="module")
def recording():
    cl = ClosedLoop(fsw_overrides=OVERRIDES)
    steps = cl.sensed = []
    try:
        cl.run(GROUND_S)
        takeoff_at = len(steps)
        cmd = cl.fsw.commander
        assert cmd.request_mode(NavState.AUTO_TAKEOFF).ok and cmd.request_arm(cl.time_usec).ok
        assert cl.run(20.0, until=lambda: cmd.nav_state is NavState.AUTO_LOITER)
        cl.run(0.6)
    finally:
        cl.close()
    return Recording(tuple(steps), takeoff_at)


class Link:
    """A ground station and cobot 1: its FlightSoftware, endpoint, and the steps it is fed."""

    def __init__(self, steps):
        self.params = ParamStore(FSW_PARAMS)
        for name, value in OVERRIDES.items():
            self.params.set(name, value)
        self.outbox: list[bytes] = []
        self.fsw = FlightSoftware(self.params, lambda severity, text: self.endpoint.statustext(severity, text))
        self.endpoint = MavlinkEndpoint(SYSID, self.fsw, self.params, self.outbox.append)
        self.gcs = Codec(*GCS)
        self.m = self.gcs.mav
        self.to_vehicle = DatagramParser()
        self.to_gcs = DatagramParser()
        self._steps = iter(steps)

    def step(self, n=1):
        for _ in range(n):
            s = next(self._steps)
            self.fsw.step(s)
            self.endpoint.after_step(s.time_usec)

    def run(self, n):
        """Step and return everything sent meanwhile."""
        self.received()
        self.step(n)
        return self.received()

    def send(self, msg, codec=None):
        """Deliver one message as bytes; returns what the vehicle sent in answer."""
        self.received()
        for parsed in self.to_vehicle.parse((codec or self.gcs).encode(msg)):
            self.endpoint.handle(parsed)
        return self.received()

    def received(self):
        msgs = self.to_gcs.parse(b"".join(self.outbox))
        self.outbox.clear()
        assert self.to_gcs.dropped == 0
        return msgs

    def long(self, command, *params, target=(SYSID, 1)):
        p = list(params) + [0.0] * (7 - len(params))
        return self.send(self.m.command_long_encode(*target, command, 0, *p))

    def int(self, command, frame=mav.MAV_FRAME_GLOBAL, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0,
            target=(SYSID, 1)):
        return self.send(self.m.command_int_encode(*target, frame, command, 0, 0, p1, p2, p3, p4, x, y, z))

    @property
    def home(self):
        return self.fsw.home.latest


@pytest.fixture
def ground(recording):
    link = Link(recording.steps[:recording.takeoff_at])
    link.step(SETUP_STEPS)
    assert link.fsw.commander.arming_check() == ""
    link.received()
    return link


@pytest.fixture
def flying(recording):
    link = Link(recording.steps)
    link.step(recording.takeoff_at)
    assert answer(link.long(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN)).result == RESULT_ACCEPTED
    assert answer(link.long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == RESULT_ACCEPTED
    link.step(len(recording.steps) - recording.takeoff_at - SPARE_FLYING_STEPS)
    assert link.fsw.commander.nav_state is NavState.AUTO_LOITER and not link.fsw.land_detector.landed
    link.received()
    return link


def of(msgs, mid):
    return [m for m in msgs if m.get_msgId() == mid]


def answer(msgs):
    (ack,) = of(msgs, ACK)
    return ack


def texts(msgs, severity=None):
    """STATUSTEXTs as a ground station shows them: MAVLink 2 chunks (same id) joined."""
    out: list[str] = []
    last_id = 0
    for m in of(msgs, TEXT):
        if severity is not None and m.severity != severity:
            continue
        if m.id and m.id == last_id:
            out[-1] += m.text
        else:
            out.append(m.text)
        last_id = m.id
    return out


def refusals(msgs):
    return texts(msgs, mav.MAV_SEVERITY_CRITICAL)


def global_of(home, north, east):
    lat, lon, _ = GeoOrigin(home.lat, home.lon, home.alt).to_global(north, east, 0.0)
    return lat, lon


# --- COMMAND_ACK for every command ---------------------------------------------------------------

MOTOR, OFF = mav.FAILURE_UNIT_SYSTEM_MOTOR, mav.FAILURE_TYPE_OFF
# (command, params, MAV_RESULT, the refusal's reason) on a disarmed vehicle on the ground
GROUND_ANSWERS = {
    "arm": (mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), RESULT_ACCEPTED, None),
    "disarm": (mav.MAV_CMD_COMPONENT_ARM_DISARM, (0,), RESULT_ACCEPTED, None),
    "arm-bad-param": (mav.MAV_CMD_COMPONENT_ARM_DISARM, (2,), RESULT_DENIED, "Unsupported ARM_DISARM param"),
    "takeoff": (mav.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, NAN, NAN, NAN), RESULT_ACCEPTED, None),
    "land": (mav.MAV_CMD_NAV_LAND, (), RESULT_ACCEPTED, None),
    "rtl": (mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, (), RESULT_ACCEPTED, None),
    "loiter": (mav.MAV_CMD_NAV_LOITER_UNLIM, (), RESULT_ACCEPTED, None),
    "set-mode": (mav.MAV_CMD_DO_SET_MODE, (CUSTOM, 4, 2), RESULT_ACCEPTED, None),
    "set-mode-base-only": (mav.MAV_CMD_DO_SET_MODE, (0, 4, 3), RESULT_UNSUPPORTED,
                           "Mode change denied: only custom (PX4) modes are supported"),
    "set-mode-unknown": (mav.MAV_CMD_DO_SET_MODE, (CUSTOM, 8, 0), RESULT_UNSUPPORTED,
                         "Mode change denied: unknown mode 8.0"),
    "set-mode-follow-me": (mav.MAV_CMD_DO_SET_MODE, (CUSTOM, 4, 8), RESULT_UNSUPPORTED,
                           "Mode change denied: unknown mode 4.8"),
    "set-mode-auto-ready": (mav.MAV_CMD_DO_SET_MODE, (CUSTOM, 4, 1), RESULT_UNSUPPORTED,
                            "Mode change denied: mode AUTO_READY not supported"),
    "set-mode-no-sticks": (mav.MAV_CMD_DO_SET_MODE, (CUSTOM, 3, 0), RESULT_TEMPORARILY_REJECTED,
                           "Mode change denied: POSCTL: no manual control input"),
    "set-mode-no-offboard": (mav.MAV_CMD_DO_SET_MODE, (CUSTOM, 6, 0), RESULT_TEMPORARILY_REJECTED,
                             "Mode change denied: OFFBOARD: no offboard setpoint stream"),
    "reposition-landed": (mav.MAV_CMD_DO_REPOSITION, (-1, CHANGE_MODE, 0, NAN, NAN, NAN, NAN),
                          RESULT_TEMPORARILY_REJECTED, "Reposition denied: not flying"),
    "comm-chain-landed": (mav.MAV_CMD_SS_COMM_CHAIN, (2, 50, 1.75, 270, -14.5, -40, 10),
                          RESULT_TEMPORARILY_REJECTED, "Comm chain denied: not flying"),
    "dock-landed": (mav.MAV_CMD_SS_DOCK, (2, 0), RESULT_TEMPORARILY_REJECTED, "Dock denied: not flying"),
    "dock-with-itself": (mav.MAV_CMD_SS_DOCK, (SYSID, 0), RESULT_DENIED, f"Dock denied: no Cobot {SYSID} to dock with"),
    "dock-no-such-cobot": (mav.MAV_CMD_SS_DOCK, (200, 0), RESULT_DENIED, "Dock denied: no Cobot 200 to dock with"),
    "dock-bad-role": (mav.MAV_CMD_SS_DOCK, (2, 3), RESULT_DENIED, "Dock denied: partner must be a system id, role 0 or 1"),
    "dock-as-base": (mav.MAV_CMD_SS_DOCK, (2, 1), RESULT_ACCEPTED, None),
    "undock-not-docked": (mav.MAV_CMD_SS_UNDOCK, (), RESULT_TEMPORARILY_REJECTED, "Undock denied: not docked"),
    "go-bay-landed": (mav.MAV_CMD_SS_GO_BAY, (0,), RESULT_TEMPORARILY_REJECTED, "Go to bay denied: not flying"),
    "go-bay-nan": (mav.MAV_CMD_SS_GO_BAY, (NAN,), RESULT_DENIED, "Go to bay denied: nan is no bay number"),
    "sample-landed": (mav.MAV_CMD_SS_SAMPLE, (1,), RESULT_ACCEPTED, None),
    "sample-bad-action": (mav.MAV_CMD_SS_SAMPLE, (2,), RESULT_DENIED,
                          "Sample denied: action 2 is neither 1 (take) nor 0 (abort, clear)"),
    "sample-clear-no-fault": (mav.MAV_CMD_SS_SAMPLE, (0,), RESULT_TEMPORARILY_REJECTED, "Clear denied: no fault (stowed)"),
    "pause": (mav.MAV_CMD_DO_PAUSE_CONTINUE, (0,), RESULT_ACCEPTED, None),
    "continue-no-mission": (mav.MAV_CMD_DO_PAUSE_CONTINUE, (1,), RESULT_TEMPORARILY_REJECTED,
                            "Mode change denied: AUTO_MISSION: no valid mission"),
    "pause-bad-param": (mav.MAV_CMD_DO_PAUSE_CONTINUE, (2,), RESULT_DENIED,
                        "DO_PAUSE_CONTINUE: param1 must be 0 (pause) or 1 (continue)"),
    "mission-start-no-items": (mav.MAV_CMD_MISSION_START, (0, 0), RESULT_DENIED, "Mission start denied: no item 0"),
    "mission-start-no-mission": (mav.MAV_CMD_MISSION_START, (NAN,), RESULT_TEMPORARILY_REJECTED,
                                 "Mode change denied: AUTO_MISSION: no valid mission"),
    "set-current-no-mission": (mav.MAV_CMD_DO_SET_MISSION_CURRENT, (0,), RESULT_DENIED,
                               "Mission item 0 does not exist"),
    "change-speed": (mav.MAV_CMD_DO_CHANGE_SPEED, (1, 2.0, -1), RESULT_ACCEPTED, None),
    "change-speed-zero": (mav.MAV_CMD_DO_CHANGE_SPEED, (1, 0.0, -1), RESULT_DENIED,
                          "DO_CHANGE_SPEED: invalid speed 0"),
    "change-speed-nan": (mav.MAV_CMD_DO_CHANGE_SPEED, (1, NAN, -1), RESULT_DENIED,
                         "DO_CHANGE_SPEED: speed must be finite"),
    "inject-disabled": (mav.MAV_CMD_INJECT_FAILURE, (MOTOR, OFF, 1), RESULT_DENIED, "Failure injection disabled"),
    "interval": (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (mav.MAVLINK_MSG_ID_ATTITUDE, 100_000), RESULT_ACCEPTED, None),
    "interval-unknown": (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (4321, 100_000), RESULT_DENIED,
                         "message 4321 cannot be streamed"),
    "interval-version": (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 1e6), RESULT_DENIED,
                         f"message {mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION} cannot be streamed"),
    "interval-negative": (mav.MAV_CMD_SET_MESSAGE_INTERVAL, (mav.MAVLINK_MSG_ID_ATTITUDE, -5), RESULT_DENIED,
                          "invalid interval -5 us"),
    "request": (mav.MAV_CMD_REQUEST_MESSAGE, (HEARTBEAT,), RESULT_ACCEPTED, None),
    "request-unknown": (mav.MAV_CMD_REQUEST_MESSAGE, (4321,), RESULT_DENIED, "message 4321 not available"),
    "request-nan": (mav.MAV_CMD_REQUEST_MESSAGE, (NAN,), RESULT_DENIED, "message -1 not available"),
    "request-disarmed-target": (mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_ATTITUDE_TARGET,), RESULT_DENIED,
                                f"message {mav.MAVLINK_MSG_ID_ATTITUDE_TARGET} has no data yet"),
    "capabilities": (mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, (1,), RESULT_ACCEPTED, None),
    "unknown-servo": (mav.MAV_CMD_DO_SET_SERVO, (1, 1500), RESULT_UNSUPPORTED, None),
    "unknown-termination": (mav.MAV_CMD_DO_FLIGHTTERMINATION, (1,), RESULT_UNSUPPORTED, None),
}


def test_every_handled_command_is_in_the_answer_table(ground):
    handled = set(ground.endpoint.commands._handlers)
    assert handled <= {command for command, _, _, _ in GROUND_ANSWERS.values()}


@pytest.mark.parametrize("case", GROUND_ANSWERS)
def test_command_long_answered_with_ack_and_reason(ground, case):
    command, params, result, reason = GROUND_ANSWERS[case]
    msgs = ground.long(command, *params)
    ack = answer(msgs)
    assert (ack.command, ack.result, ack.progress) == (command, result, 0)
    assert (ack.target_system, ack.target_component) == GCS
    assert (ack.get_srcSystem(), ack.get_srcComponent()) == (SYSID, mav.MAV_COMP_ID_AUTOPILOT1)
    if reason is None:
        assert refusals(msgs) == []
    else:
        assert refusals(msgs) == [reason]  # long ones arrive in chunks


@pytest.mark.parametrize("case", ["arm", "set-mode", "change-speed", "inject-disabled", "unknown-servo"])
def test_command_int_answered_as_command_long(ground, case):
    command, params, result, reason = GROUND_ANSWERS[case]
    p = list(params) + [0.0] * (4 - len(params))
    msgs = ground.int(command, mav.MAV_FRAME_GLOBAL, *p[:4])
    assert (answer(msgs).command, answer(msgs).result) == (command, result)
    assert len(refusals(msgs)) == (0 if reason is None else 1)


def test_long_reason_goes_in_statustext_chunks(ground):
    msgs = ground.long(mav.MAV_CMD_DO_SET_MODE, 0, 4, 3)
    chunks = of(msgs, TEXT)
    assert len(chunks) == 2 and chunks[0].id == chunks[1].id != 0 and [c.chunk_seq for c in chunks] == [0, 1]
    (text,) = refusals(msgs)
    assert text == "Mode change denied: only custom (PX4) modes are supported"


def test_request_message_sends_the_message(ground):
    msgs = ground.long(mav.MAV_CMD_REQUEST_MESSAGE, HEARTBEAT)
    (hb,) = of(msgs, HEARTBEAT)
    assert hb.type == mav.MAV_TYPE_QUADROTOR and hb.autopilot == mav.MAV_AUTOPILOT_PX4
    assert hb.system_status == mav.MAV_STATE_STANDBY and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == px4_custom_mode(4, 3)  # AUTO.LOITER


def test_autopilot_capabilities_send_autopilot_version(ground):
    (version,) = of(ground.long(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1), mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    assert version.uid == 0x5353_0000 + SYSID


# --- what is not for this vehicle --------------------------------------------------------------

@pytest.mark.parametrize("target", [(2, 1), (3, 0), (SYSID, 190), (SYSID, 2), (2, 0)])
def test_commands_for_others_get_silence(ground, target):
    assert ground.long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=target) == []
    assert ground.int(mav.MAV_CMD_NAV_TAKEOFF, target=target) == []
    assert not ground.fsw.commander.armed and ground.fsw.commander.intended is NavState.AUTO_LOITER
    assert ground.endpoint.ignored == 2


def test_command_to_this_system_and_any_component_is_taken(ground):
    assert answer(ground.long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=(SYSID, 0))).result == RESULT_ACCEPTED
    assert ground.fsw.commander.armed


@pytest.mark.parametrize("target", [(0, 0), (0, 1)])
def test_command_to_every_system_is_ignored_as_px4_does(ground, target):
    """PX4 evaluate_target_ok: an ARM for system 0 would arm a whole swarm; PX4 drops it."""
    assert ground.long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=target) == []
    assert not ground.fsw.commander.armed


def test_capabilities_request_to_every_system_is_answered(ground):
    msgs = ground.long(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, target=(0, 0))
    assert answer(msgs).result == RESULT_ACCEPTED


def test_mission_protocol_for_another_system_gets_silence(ground):
    assert ground.send(ground.m.mission_count_encode(2, 1, 3, MISSION)) == []
    assert ground.endpoint.ignored == 1


def test_setpoints_for_others_are_ignored(ground):
    m = ground.m
    for target in ((2, 1), (SYSID, 190)):
        assert ground.send(m.set_position_target_local_ned_encode(
            0, *target, mav.MAV_FRAME_LOCAL_NED, 0b110111111000, 1, 2, -3, 0, 0, 0, 0, 0, 0, 0, 0)) == []
        assert ground.send(m.set_attitude_target_encode(0, *target, 0b111, (1, 0, 0, 0), 0, 0, 0, 0.5)) == []
    assert ground.fsw.offboard.setpoint is None
    assert ground.endpoint.ignored == 4


# --- DO_SET_MODE to every selectable mode ------------------------------------------------------

def mission_items(home, far=0.0):
    """Waypoint, speed change, waypoint, waypoint around home (the first `far` metres further north)."""
    def waypoint(seq, north, east, alt):
        lat, lon = global_of(home, north, east)
        return MissionItem(seq, REL_INT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
                           int(round(lat * 1e7)), int(round(lon * 1e7)), alt)

    speed = MissionItem(1, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, 2.5, -1.0, 0.0, 0, 0, 0.0)
    return [waypoint(0, 3.0 + far, 0.0, 3.0), speed, waypoint(2, 3.0, 3.0, 4.0), waypoint(3, 0.0, 0.0, 3.0)]


def upload(link, items):
    """A MISSION_COUNT / MISSION_ITEM_INT upload answering the vehicle's requests; the final MISSION_ACK."""
    m = link.m
    out = link.send(m.mission_count_encode(SYSID, 1, len(items), MISSION))
    for _ in range(len(items)):
        (request,) = [r for r in out if r.get_msgId() in (mav.MAVLINK_MSG_ID_MISSION_REQUEST,
                                                          mav.MAVLINK_MSG_ID_MISSION_REQUEST_INT)]
        i = items[request.seq]
        out = link.send(m.mission_item_int_encode(SYSID, 1, i.seq, i.frame, i.command, i.current, i.autocontinue,
                                                  i.param1, i.param2, i.param3, i.param4, i.x, i.y, i.z, MISSION))
    (ack,) = of(out, mav.MAVLINK_MSG_ID_MISSION_ACK)
    return ack


def sticks_and_setpoint(link):
    link.send(link.m.manual_control_encode(SYSID, 0, 0, 500, 0, 0))
    link.send(link.m.set_position_target_local_ned_encode(
        0, SYSID, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111000111, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0))


# ROLL needs a docked pair (test_fsw_cobot_pair_control.py)
MODES = sorted((k, v) for k, v in SELECTABLE_MODES.items() if v not in (NavState.AUTO_READY, NavState.ROLL))


@pytest.mark.parametrize("main,sub,mode", [(k[0], k[1], v) for k, v in MODES] + [(4, 0, NavState.AUTO_MISSION)],
                         ids=[v.name for _, v in MODES] + ["AUTO_0_MISSION"])
def test_set_mode_to_every_selectable_mode(ground, main, sub, mode):
    assert upload(ground, mission_items(ground.home)).type == mav.MAV_MISSION_ACCEPTED
    sticks_and_setpoint(ground)
    msgs = ground.long(mav.MAV_CMD_DO_SET_MODE, CUSTOM, main, sub)
    assert answer(msgs).result == RESULT_ACCEPTED, texts(msgs)
    assert ground.fsw.commander.nav_state is mode and ground.fsw.commander.intended is mode
    (hb,) = of(ground.long(mav.MAV_CMD_REQUEST_MESSAGE, HEARTBEAT), HEARTBEAT)
    assert hb.custom_mode == px4_custom_mode(*mode.px4_mode) and hb.base_mode & CUSTOM
    assert px4_mode_parts(hb.custom_mode) == ((4, 4) if (main, sub) == (4, 0) else (main, sub))


# --- DO_REPOSITION -----------------------------------------------------------------------------

def test_reposition_command_int_relative_moves_the_loiter_goal(flying):
    home, nav = flying.home, flying.fsw.navigator
    lat, lon = global_of(home, 6.0, -4.0)
    msgs = flying.int(mav.MAV_CMD_DO_REPOSITION, REL_INT, 1.2, 0, 0, 0.5,
                      int(round(lat * 1e7)), int(round(lon * 1e7)), 4.0)
    assert answer(msgs).result == RESULT_ACCEPTED and refusals(msgs) == []
    assert math.dist(nav.goal_xy, (home.pos[0] + 6.0, home.pos[1] - 4.0)) < 0.02
    assert nav.goal_z == pytest.approx(home.pos[2] - 4.0, abs=0.01)
    assert nav.yaw == pytest.approx(0.5) and nav.cruise_override == pytest.approx(1.2)
    start = flying.fsw.bus.setpoint.latest.pos
    flying.step(100)  # the setpoint ramps toward the new goal
    moved = [flying.fsw.bus.setpoint.latest.pos[k] - start[k] for k in range(2)]
    toward = [nav.goal_xy[k] - start[k] for k in range(2)]
    assert math.hypot(*moved) > 0.02
    assert (moved[0] * toward[0] + moved[1] * toward[1]) / (math.hypot(*moved) * math.hypot(*toward)) > 0.95


def test_reposition_command_int_amsl_and_command_long_agree(flying):
    home, nav = flying.home, flying.fsw.navigator
    lat, lon = global_of(home, -5.0, 2.0)
    assert answer(flying.int(mav.MAV_CMD_DO_REPOSITION, mav.MAV_FRAME_GLOBAL_INT, -1, 0, 0, NAN,
                             int(round(lat * 1e7)), int(round(lon * 1e7)), home.alt + 3.0)).result == RESULT_ACCEPTED
    by_int = (nav.goal_xy, nav.goal_z)
    assert math.dist(nav.goal_xy, (home.pos[0] - 5.0, home.pos[1] + 2.0)) < 0.02
    assert nav.goal_z == pytest.approx(home.pos[2] - 3.0, abs=0.01)
    assert nav.cruise_override is None  # -1: no speed change
    assert answer(flying.long(mav.MAV_CMD_DO_REPOSITION, -1, 0, 0, NAN, lat, lon, home.alt + 3.0)).result == RESULT_ACCEPTED
    # COMMAND_LONG carries degrees as float32: a few centimetres of latitude, 17 cm of longitude on Titan
    assert math.dist(nav.goal_xy, by_int[0]) < 0.15 and nav.goal_z == pytest.approx(by_int[1], abs=1e-3)


def test_reposition_nan_or_zero_keeps_the_current_position(flying):
    s, nav = flying.fsw.state.latest, flying.fsw.navigator
    assert answer(flying.int(mav.MAV_CMD_DO_REPOSITION, REL_INT, -1, 0, 0, NAN, 0, 0, NAN)).result == RESULT_ACCEPTED
    assert math.dist(nav.goal_xy, s.pos[:2]) < 0.05 and nav.goal_z == pytest.approx(s.pos[2], abs=0.05)


def test_reposition_outside_hold_needs_the_change_mode_flag(flying):
    cmd, home = flying.fsw.commander, flying.home
    assert answer(flying.long(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH)).result == RESULT_ACCEPTED
    assert cmd.nav_state is NavState.AUTO_RTL
    lat, lon = global_of(home, 2.0, 2.0)
    x, y = int(round(lat * 1e7)), int(round(lon * 1e7))
    msgs = flying.int(mav.MAV_CMD_DO_REPOSITION, REL_INT, -1, 0, 0, NAN, x, y, NAN)
    assert answer(msgs).result == RESULT_TEMPORARILY_REJECTED and refusals(msgs) == ["Reposition denied: not in HOLD"]
    assert cmd.nav_state is NavState.AUTO_RTL
    assert answer(flying.int(mav.MAV_CMD_DO_REPOSITION, REL_INT, -1, CHANGE_MODE, 0, NAN, x, y, NAN)).result == RESULT_ACCEPTED
    assert cmd.nav_state is NavState.AUTO_LOITER
    assert math.dist(flying.fsw.navigator.goal_xy, (home.pos[0] + 2.0, home.pos[1] + 2.0)) < 0.02


def test_reposition_bad_coordinates_denied(flying):
    goal = flying.fsw.navigator.goal_xy
    for params, reason in (((-1, 0, 0, NAN, 95.0, 10.0, NAN), "latitude or longitude out of range"),
                           ((-1, 0, 0, NAN, -14.5, 190.0, NAN), "latitude or longitude out of range"),
                           ((-1, 0, 0, NAN, NAN, NAN, math.inf), "infinite coordinate")):
        msgs = flying.long(mav.MAV_CMD_DO_REPOSITION, *params)
        assert answer(msgs).result == RESULT_DENIED and refusals(msgs) == [f"Reposition denied: {reason}"]
        assert flying.fsw.navigator.goal_xy == goal


# --- MAV_CMD_SS_COMM_CHAIN ----------------------------------------------------------------------

def test_comm_chain_command_int_routes_to_the_station_through_the_entrance(flying):
    home, nav = flying.home, flying.fsw.navigator
    lat, lon = global_of(home, -20.0, 30.0)  # an entrance 20 m south, 30 m east, the cave running west
    msgs = flying.int(mav.MAV_CMD_SS_COMM_CHAIN, REL_INT, 3, 55, 1.75, 270,
                      int(round(lat * 1e7)), int(round(lon * 1e7)), 15)
    assert answer(msgs).result == RESULT_ACCEPTED
    assert texts(msgs, mav.MAV_SEVERITY_INFO) == ["Comm chain: station 3 at 95 m"]  # 2 x 55 - 15 m in
    x, y = home.pos[0] - 20.0, home.pos[1] + 30.0
    assert math.dist(nav.goal_xy, (x, y + 15.0)) < 0.02  # first the start of the path, outside
    (entrance, held) = nav.route  # then the entrance, then down the axis to the station
    assert math.dist(entrance, (x, y)) < 0.02 and math.dist(held, (x, y - 95.0)) < 0.02
    assert nav.goal_z == pytest.approx(home.pos[2] - 1.75, abs=0.01)
    assert flying.fsw.commander.nav_state is NavState.AUTO_LOITER


def test_comm_chain_command_long_agrees_and_leaves_rtl_for_hold(flying):
    home, nav, cmd = flying.home, flying.fsw.navigator, flying.fsw.commander
    lat, lon = global_of(home, 10.0, 0.0)
    assert answer(flying.long(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH)).result == RESULT_ACCEPTED
    msgs = flying.long(mav.MAV_CMD_SS_COMM_CHAIN, 1, 40.0, 2.0, 0.0, lat, lon, 5.0)
    assert answer(msgs).result == RESULT_ACCEPTED and cmd.nav_state is NavState.AUTO_LOITER
    assert texts(msgs, mav.MAV_SEVERITY_INFO) == ["Comm chain: station 1 at -5 m"]
    assert math.dist(nav.goal_xy, (home.pos[0] + 5.0, home.pos[1])) < 0.15 and nav.route == []


@pytest.mark.parametrize("params,reason", [
    ((0, 50, 1.75, 270, -14.5, -40, 10), "station 0 is not 1, 2, ..."),
    ((2, -5, 1.75, 270, -14.5, -40, 10), "spacing -5 m is not positive"),
    ((2, 50, 1.75, 270, 95.0, -40, 10), "entrance latitude or longitude out of range"),
    ((2, 50, 1.75, 270, NAN, NAN, 10), "entrance latitude or longitude out of range"),
])
def test_comm_chain_bad_parameters_denied(flying, params, reason):
    goal = flying.fsw.navigator.goal_xy
    msgs = flying.long(mav.MAV_CMD_SS_COMM_CHAIN, *params)
    assert answer(msgs).result == RESULT_DENIED and refusals(msgs) == [f"Comm chain denied: {reason}"]
    assert flying.fsw.navigator.goal_xy == goal and flying.fsw.navigator.route == []


# --- DO_CHANGE_SPEED ---------------------------------------------------------------------------

def test_change_speed_sets_caps_keeps_and_resets_the_cruise_speed(ground):
    nav, p = ground.fsw.navigator, ground.params
    assert nav.cruise() == p["MPC_XY_CRUISE"]
    for speed, expected in ((2.0, 2.0), (-1, 2.0), (50.0, p["MPC_XY_VEL_MAX"]), (-2, p["MPC_XY_CRUISE"])):
        assert answer(ground.long(mav.MAV_CMD_DO_CHANGE_SPEED, 1, speed, -1)).result == RESULT_ACCEPTED
        assert nav.cruise() == pytest.approx(expected), speed


@pytest.mark.parametrize("speed", [0.0, -3.0, -1.5])
def test_change_speed_invalid_denied_and_nothing_changes(ground, speed):
    ground.long(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 2.0)
    assert answer(ground.long(mav.MAV_CMD_DO_CHANGE_SPEED, 1, speed)).result == RESULT_DENIED
    assert ground.fsw.navigator.cruise_override == 2.0


# --- mission: upload, MISSION_CURRENT, start, set current, pause/continue ------------------------

def mission_current(msgs):
    (mc,) = of(msgs, MISSION_CURRENT)
    return mc


def test_mission_upload_reaches_the_navigator_and_the_streams(ground):
    items = mission_items(ground.home)
    assert upload(ground, items).type == mav.MAV_MISSION_ACCEPTED
    fsw = ground.fsw
    assert fsw.navigator.mission.items == items
    assert fsw.bus.mission_problem.latest == "" and fsw.commander.cond.mission
    streamed = of(ground.run(300), MISSION_CURRENT)  # 1.2 s: MISSION_CURRENT comes once a second
    assert streamed
    mc = streamed[-1]
    assert (mc.seq, mc.total, mc.mission_state, mc.mission_mode) == (0, 4, mav.MISSION_STATE_NOT_STARTED, 0)


def test_mission_current_without_a_mission(ground):
    mc = mission_current(ground.long(mav.MAV_CMD_REQUEST_MESSAGE, MISSION_CURRENT))
    assert mc.total == 0xFFFF and mc.mission_state == mav.MISSION_STATE_NO_MISSION


def test_mission_too_far_is_stored_but_not_flyable(ground):
    ground.params.set("MIS_DIST_1WP", 50.0)
    assert upload(ground, mission_items(ground.home, far=100.0)).type == mav.MAV_MISSION_ACCEPTED
    assert ground.fsw.bus.mission_problem.latest == "first waypoint too far from home (103 m)"
    msgs = ground.long(mav.MAV_CMD_DO_SET_MODE, CUSTOM, 4, 4)
    assert answer(msgs).result == RESULT_TEMPORARILY_REJECTED
    assert refusals(msgs) == ["Mode change denied: AUTO_MISSION: no valid mission"]


def test_mission_start_with_a_first_item(ground):
    upload(ground, mission_items(ground.home))
    msgs = ground.long(mav.MAV_CMD_MISSION_START, 2, 3)
    assert answer(msgs).result == RESULT_ACCEPTED
    assert mission_current(msgs).seq == 2
    fsw = ground.fsw
    assert fsw.commander.nav_state is NavState.AUTO_MISSION and fsw.navigator.mission.current == 2
    mc = mission_current(ground.long(mav.MAV_CMD_REQUEST_MESSAGE, MISSION_CURRENT))
    assert (mc.seq, mc.mission_state, mc.mission_mode) == (2, mav.MISSION_STATE_ACTIVE, 1)


def test_mission_start_beyond_the_items_denied(ground):
    upload(ground, mission_items(ground.home))
    msgs = ground.long(mav.MAV_CMD_MISSION_START, 4, 4)
    assert answer(msgs).result == RESULT_DENIED and refusals(msgs) == ["Mission start denied: no item 4"]
    assert ground.fsw.commander.nav_state is NavState.AUTO_LOITER


@pytest.mark.parametrize("seq,result,current", [
    (3, RESULT_ACCEPTED, 3), (0, RESULT_ACCEPTED, 0), (4, RESULT_DENIED, 1), (-1, RESULT_DENIED, 1), (NAN, RESULT_DENIED, 1),
])
def test_set_mission_current_in_and_out_of_range(ground, seq, result, current):
    upload(ground, mission_items(ground.home))
    ground.long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 1)
    msgs = ground.long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, seq)
    assert answer(msgs).result == result
    assert ground.fsw.navigator.mission.current == current == ground.endpoint.missions.current_seq
    if result == RESULT_ACCEPTED:
        assert mission_current(msgs).seq == current and refusals(msgs) == []
    else:
        assert of(msgs, MISSION_CURRENT) == [] and refusals(msgs) == [f"Mission item {seq:g} does not exist"]


def test_pause_and_continue_a_mission(ground):
    upload(ground, mission_items(ground.home))
    cmd = ground.fsw.commander
    assert answer(ground.long(mav.MAV_CMD_MISSION_START, 1)).result == RESULT_ACCEPTED
    assert answer(ground.long(mav.MAV_CMD_DO_PAUSE_CONTINUE, 0)).result == RESULT_ACCEPTED
    assert cmd.nav_state is NavState.AUTO_LOITER
    mc = mission_current(ground.long(mav.MAV_CMD_REQUEST_MESSAGE, MISSION_CURRENT))
    assert (mc.seq, mc.mission_state, mc.mission_mode) == (1, mav.MISSION_STATE_PAUSED, 0)
    assert answer(ground.long(mav.MAV_CMD_DO_PAUSE_CONTINUE, 1)).result == RESULT_ACCEPTED
    assert cmd.nav_state is NavState.AUTO_MISSION and ground.fsw.navigator.mission.current == 1


# --- INJECT_FAILURE and SYS_FAILURE_EN ---------------------------------------------------------

def param_set(link, name, value, ptype):
    return link.send(link.m.param_set_encode(SYSID, 1, name.encode(), param_value_to_wire(value, ptype), ptype))


def test_inject_failure_gated_by_sys_failure_en(ground):
    injector = ground.fsw.injector
    msgs = ground.long(mav.MAV_CMD_INJECT_FAILURE, MOTOR, OFF, 1)
    assert answer(msgs).result == RESULT_DENIED and injector.active() == []
    (value,) = of(param_set(ground, "SYS_FAILURE_EN", 1, mav.MAV_PARAM_TYPE_INT32), mav.MAVLINK_MSG_ID_PARAM_VALUE)
    assert param_value_from_wire(value.param_value, value.param_type) == 1
    msgs = ground.long(mav.MAV_CMD_INJECT_FAILURE, MOTOR, OFF, 1)
    assert answer(msgs).result == RESULT_ACCEPTED
    assert texts(msgs, mav.MAV_SEVERITY_INFO) == ["Injected: motor off, instance 1"] and refusals(msgs) == []
    assert injector.active() == ["motor 1 off"]
    msgs = ground.int(mav.MAV_CMD_INJECT_FAILURE, mav.MAV_FRAME_GLOBAL, MOTOR, mav.FAILURE_TYPE_GARBAGE, 2)
    assert answer(msgs).result == RESULT_UNSUPPORTED and refusals(msgs) == ["Failure injection: motor garbage not supported"]


def test_mavlink_signal_failure_ends_with_its_clearing_command(ground):
    ground.params.set("SYS_FAILURE_EN", 1)
    signal = mav.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL
    assert answer(ground.long(mav.MAV_CMD_INJECT_FAILURE, signal, OFF, 0)).result == RESULT_ACCEPTED
    assert ground.fsw.injector.mavlink_signal_off
    clearing = ground.m.command_long_encode(SYSID, 1, mav.MAV_CMD_INJECT_FAILURE, 0, signal, mav.FAILURE_TYPE_OK, 0,
                                            0, 0, 0, 0)
    (parsed,) = DatagramParser().parse(ground.gcs.encode(clearing))
    assert ends_signal_failure(parsed)
    assert answer(ground.send(clearing)).result == RESULT_ACCEPTED
    assert not ground.fsw.injector.mavlink_signal_off


# --- ends_signal_failure -----------------------------------------------------------------------

def _parsed(msg):
    (parsed,) = DatagramParser().parse(Codec(*GCS).encode(msg))
    return parsed


_M = mav.MAVLink(None, *GCS)
SIGNAL, OK = mav.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, mav.FAILURE_TYPE_OK


@pytest.mark.parametrize("msg,ends", [
    (_M.command_long_encode(SYSID, 1, mav.MAV_CMD_INJECT_FAILURE, 0, SIGNAL, OK, 0, 0, 0, 0, 0), True),
    (_M.command_int_encode(SYSID, 1, 0, mav.MAV_CMD_INJECT_FAILURE, 0, 0, SIGNAL, OK, 0, 0, 0, 0, 0), True),
    (_M.command_long_encode(SYSID, 1, mav.MAV_CMD_INJECT_FAILURE, 0, SIGNAL, OFF, 0, 0, 0, 0, 0), False),
    (_M.command_long_encode(SYSID, 1, mav.MAV_CMD_INJECT_FAILURE, 0, mav.FAILURE_UNIT_SENSOR_GPS, OK, 0, 0, 0, 0, 0),
     False),
    (_M.command_long_encode(SYSID, 1, mav.MAV_CMD_DO_SET_MODE, 0, SIGNAL, OK, 0, 0, 0, 0, 0), False),
    (_M.command_int_encode(SYSID, 1, 0, mav.MAV_CMD_REQUEST_MESSAGE, 0, 0, SIGNAL, OK, 0, 0, 0, 0, 0), False),
    (_M.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0), False),
    (_M.manual_control_encode(SYSID, 0, 0, 500, 0, 0), False),
], ids=["long", "int", "long-off", "long-gps", "other-command", "other-command-int", "heartbeat", "manual"])
def test_ends_signal_failure(msg, ends):
    assert ends_signal_failure(_parsed(msg)) is ends


# --- SET_MESSAGE_INTERVAL, REQUEST_MESSAGE and the streams --------------------------------------

LOCAL_POSITION = mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED


def test_default_streams(ground):
    msgs = ground.run(250)  # one second
    count = {mid: len(of(msgs, mid)) for mid in (HEARTBEAT, mav.MAVLINK_MSG_ID_ATTITUDE, LOCAL_POSITION,
                                                 mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, MISSION_CURRENT)}
    assert count == {HEARTBEAT: 1, mav.MAVLINK_MSG_ID_ATTITUDE: 15, LOCAL_POSITION: 1,
                     mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5, MISSION_CURRENT: 1}
    assert of(msgs, mav.MAVLINK_MSG_ID_ATTITUDE_TARGET) == [] and of(msgs, mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED) == []


def test_set_message_interval_rate_off_and_default(ground):
    assert answer(ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, LOCAL_POSITION, 50_000)).result == RESULT_ACCEPTED
    assert len(of(ground.run(100), LOCAL_POSITION)) == 8  # 20 Hz for 0.4 s
    assert answer(ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, LOCAL_POSITION, -1)).result == RESULT_ACCEPTED
    assert of(ground.run(100), LOCAL_POSITION) == []
    assert answer(ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, LOCAL_POSITION, 0)).result == RESULT_ACCEPTED
    assert len(of(ground.run(250), LOCAL_POSITION)) == 1  # back to 1 Hz


def test_set_message_interval_starts_a_stream_not_streamed_by_default(ground):
    vfr = mav.MAVLINK_MSG_ID_VFR_HUD
    assert answer(ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, vfr, 100_000)).result == RESULT_ACCEPTED
    assert len(of(ground.run(250), vfr)) in (10, 11)


def test_default_interval_restores_mission_current(ground):
    ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, MISSION_CURRENT, -1)
    assert of(ground.run(250), MISSION_CURRENT) == []
    assert answer(ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, MISSION_CURRENT, 0)).result == RESULT_ACCEPTED
    assert of(ground.run(10), MISSION_CURRENT)  # a restored stream is due at once, as the 20 Hz one above


def test_targets_only_while_armed(ground):
    for mid in (mav.MAVLINK_MSG_ID_ATTITUDE_TARGET, mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED):
        msgs = ground.long(mav.MAV_CMD_REQUEST_MESSAGE, mid)
        assert answer(msgs).result == RESULT_DENIED and refusals(msgs) == [f"message {mid} has no data yet"]


def test_request_position_and_attitude_target_while_armed(flying):
    fsw = flying.fsw
    sp = fsw.bus.setpoint.latest
    assert isinstance(sp, PositionSetpoint)
    msgs = flying.long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED)
    assert answer(msgs).result == RESULT_ACCEPTED
    (pt,) = of(msgs, mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED)
    assert pt.coordinate_frame == mav.MAV_FRAME_LOCAL_NED
    assert pt.type_mask == 0b111 << 6 | 1 << 11  # LOITER: position, velocity and yaw; no acceleration, no yaw rate
    assert (pt.x, pt.y, pt.z) == pytest.approx(sp.pos, abs=1e-4)
    assert (pt.vx, pt.vy, pt.vz) == pytest.approx(sp.vel, abs=1e-4) and pt.yaw == pytest.approx(sp.yaw, abs=1e-5)
    msgs = flying.long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_ATTITUDE_TARGET)
    assert answer(msgs).result == RESULT_ACCEPTED
    (at,) = of(msgs, mav.MAVLINK_MSG_ID_ATTITUDE_TARGET)
    assert at.type_mask == 0b011  # attitude and a yaw-rate feed-forward
    assert at.thrust == pytest.approx(fsw.bus.attitude_target.latest.thrust, abs=1e-6) and 0.0 < at.thrust < 1.0
    assert tuple(at.q) == pytest.approx(fsw.bus.attitude_target.latest.q, abs=1e-6)


def test_armed_streams_carry_the_targets(flying):
    msgs = flying.run(SPARE_FLYING_STEPS)  # 0.5 s: ATTITUDE_TARGET at 2 Hz, POSITION_TARGET_LOCAL_NED at 1.5 Hz
    assert of(msgs, mav.MAVLINK_MSG_ID_ATTITUDE_TARGET)
    (hb,) = of(msgs, HEARTBEAT) or of(flying.long(mav.MAV_CMD_REQUEST_MESSAGE, HEARTBEAT), HEARTBEAT)
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED and hb.system_status == mav.MAV_STATE_ACTIVE


# --- ground station heartbeat ------------------------------------------------------------------

def test_gcs_heartbeat_updates_the_data_link(ground):
    fsw = ground.fsw
    assert fsw.bus.gcs_heartbeat.latest == -1
    hb = ground.m.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
    assert ground.send(hb) == []
    assert fsw.bus.gcs_heartbeat.latest == fsw.now > 0
    ground.step(10)
    ground.send(hb)
    assert fsw.bus.gcs_heartbeat.latest == fsw.now


@pytest.mark.parametrize("source,vehicle_type", [
    ((2, 1), mav.MAV_TYPE_QUADROTOR),  # another Cobot
    ((200, mav.MAV_COMP_ID_ONBOARD_COMPUTER), mav.MAV_TYPE_GENERIC),  # the homebase
    ((SYSID, 190), mav.MAV_TYPE_GCS),  # a GCS claiming this vehicle's system id
])
def test_other_heartbeats_do_not_count(ground, source, vehicle_type):
    hb = ground.m.heartbeat_encode(vehicle_type, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
    assert ground.send(hb, codec=Codec(*source)) == []
    assert ground.fsw.bus.gcs_heartbeat.latest == -1


# --- MANUAL_CONTROL and offboard setpoints -----------------------------------------------------

@pytest.mark.parametrize("target", [SYSID, 0])
def test_manual_control_updates_the_sticks(ground, target):
    fsw = ground.fsw
    assert ground.send(ground.m.manual_control_encode(target, 500, -250, 750, 100, 0)) == []
    assert fsw.manual.sticks == Sticks(roll=-0.25, pitch=0.5, yaw=0.1, throttle=0.75)
    assert fsw.manual.time_usec == fsw.now
    assert answer(ground.long(mav.MAV_CMD_DO_SET_MODE, CUSTOM, 3, 0)).result == RESULT_ACCEPTED  # POSCTL now possible


def test_manual_control_for_another_system_is_ignored(ground):
    ground.send(ground.m.manual_control_encode(SYSID + 1, 500, -250, 750, 100, 0))
    assert ground.fsw.manual.sticks is None


def test_position_target_updates_the_offboard_setpoint(ground):
    fsw = ground.fsw
    mask = 0b100111000111  # velocity and yaw, no yaw rate
    assert ground.send(ground.m.set_position_target_local_ned_encode(
        0, SYSID, 1, mav.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, 0.5, -0.25, 0.0, 0, 0, 0, 0.75, 0)) == []
    sp = fsw.offboard.setpoint
    assert isinstance(sp, PositionSetpoint) and fsw.offboard.received_at == fsw.now
    assert sp.vel == (0.5, -0.25, 0.0) and all(math.isnan(v) for v in sp.pos + sp.acc)
    assert sp.yaw == 0.75 and math.isnan(sp.yaw_rate)
    assert fsw.offboard.fresh(fsw.now)


def test_position_target_in_a_relative_frame_uses_the_estimate(ground):
    fsw = ground.fsw
    s = fsw.state.latest
    ground.send(ground.m.set_position_target_local_ned_encode(
        0, SYSID, 1, mav.MAV_FRAME_BODY_OFFSET_NED, 0b110111111000, 2.0, 0, -1.0, 0, 0, 0, 0, 0, 0, 0, 0))
    sp = fsw.offboard.setpoint
    expected = (s.pos[0] + 2 * math.cos(s.yaw), s.pos[1] + 2 * math.sin(s.yaw), s.pos[2] - 1.0)
    assert sp.pos == pytest.approx(expected, abs=1e-4)


def test_refused_position_target_is_dropped_silently(ground):
    fsw = ground.fsw
    assert ground.send(ground.m.set_position_target_local_ned_encode(
        0, SYSID, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111111, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)) == []
    assert ground.send(ground.m.set_position_target_local_ned_encode(
        0, SYSID, 1, mav.MAV_FRAME_GLOBAL_INT, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)) == []
    assert fsw.offboard.setpoint is None and fsw.offboard.rejected == 2


def test_attitude_target_updates_the_offboard_setpoint(ground):
    fsw = ground.fsw
    assert ground.send(ground.m.set_attitude_target_encode(0, SYSID, 1, 0b011, (2.0, 0, 0, 0), 0, 0, 0.2, 0.6)) == []
    sp = fsw.offboard.setpoint
    assert isinstance(sp, AttitudeSetpoint) and sp.q == (1.0, 0.0, 0.0, 0.0)
    assert sp.thrust == pytest.approx(0.6) and sp.yaw_rate == pytest.approx(0.2)
    assert ground.send(ground.m.set_attitude_target_encode(0, SYSID, 1, 0, (1, 0, 0, 0), 0, 0, 0, 1.5)) == []
    assert fsw.offboard.setpoint is sp and fsw.offboard.rejected == 1


# --- parameters --------------------------------------------------------------------------------

PARAM_VALUE = mav.MAVLINK_MSG_ID_PARAM_VALUE


def test_param_read_by_name_and_index(ground):
    p = ground.params
    (v,) = of(ground.send(ground.m.param_request_read_encode(SYSID, 1, b"MPC_XY_CRUISE", -1)), PARAM_VALUE)
    assert (v.param_id, v.param_type) == ("MPC_XY_CRUISE", mav.MAV_PARAM_TYPE_REAL32)
    assert v.param_value == pytest.approx(p["MPC_XY_CRUISE"])
    assert (v.param_count, v.param_index) == (len(p), p.index("MPC_XY_CRUISE"))
    (v,) = of(ground.send(ground.m.param_request_read_encode(SYSID, 1, b"", 3)), PARAM_VALUE)
    assert v.param_id == p.name_at(3) and v.param_index == 3


def test_param_read_unknown(ground):
    msgs = ground.send(ground.m.param_request_read_encode(SYSID, 1, b"NO_SUCH", -1))
    assert of(msgs, PARAM_VALUE) == [] and texts(msgs) == ["[pm] unknown param: NO_SUCH"]
    msgs = ground.send(ground.m.param_request_read_encode(SYSID, 1, b"", 10_000))
    assert of(msgs, PARAM_VALUE) == [] and texts(msgs) == ["[pm] no param at index 10000"]


def test_param_list_sends_every_parameter(ground):
    values = of(ground.send(ground.m.param_request_list_encode(SYSID, 1)), PARAM_VALUE)
    assert [v.param_index for v in values] == list(range(len(ground.params)))
    assert {v.param_id for v in values} == set(ground.params.names())


def test_param_set_float_and_int(ground):
    p = ground.params
    (v,) = of(param_set(ground, "MPC_XY_CRUISE", 1.25, mav.MAV_PARAM_TYPE_REAL32), PARAM_VALUE)
    assert p["MPC_XY_CRUISE"] == 1.25 and v.param_value == 1.25
    (v,) = of(param_set(ground, "NAV_DLL_ACT", 3, mav.MAV_PARAM_TYPE_INT32), PARAM_VALUE)
    assert p["NAV_DLL_ACT"] == 3 and param_value_from_wire(v.param_value, v.param_type) == 3


def test_param_set_refusals_echo_the_value_held(ground):
    p = ground.params
    before = p["NAV_DLL_ACT"]
    msgs = param_set(ground, "NAV_DLL_ACT", 3.0, mav.MAV_PARAM_TYPE_REAL32)
    assert texts(msgs) == ["[pm] NAV_DLL_ACT: wrong type"] and p["NAV_DLL_ACT"] == before
    (v,) = of(msgs, PARAM_VALUE)
    assert param_value_from_wire(v.param_value, v.param_type) == before
    msgs = param_set(ground, "MPC_XY_CRUISE", 1e6, mav.MAV_PARAM_TYPE_REAL32)
    assert len(texts(msgs)) == 1 and p["MPC_XY_CRUISE"] == pytest.approx(1.7)
    assert texts(param_set(ground, "NO_SUCH", 1.0, mav.MAV_PARAM_TYPE_REAL32)) == ["[pm] unknown param: NO_SUCH"]


def test_param_set_for_another_system_ignored(ground):
    msg = ground.m.param_set_encode(2, 1, b"MPC_XY_CRUISE", 1.0, mav.MAV_PARAM_TYPE_REAL32)
    assert ground.send(msg) == [] and ground.params["MPC_XY_CRUISE"] == pytest.approx(1.7)


# --- commands that read the frame --------------------------------------------------------------

def test_takeoff_command_int_relative_altitude(params):
    from fsw.cobot.topics import Home
    fsw = FlightSoftware(params, lambda severity, text: None)
    endpoint = MavlinkEndpoint(SYSID, fsw, params, lambda frame: None)
    fsw.home.publish(Home((0.0, 0.0, 0.0), -14.5, -40.0, 100.0, 0.0))
    gcs = Codec(*GCS)
    (msg,) = DatagramParser().parse(gcs.encode(gcs.mav.command_int_encode(
        SYSID, 1, REL_INT, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, NAN, 0, 0, 10.0)))
    endpoint.handle(msg)
    assert fsw.navigator.takeoff_alt == pytest.approx(110.0)


# --- the endpoint in the closed loop -----------------------------------------------------------

def test_mission_landing_item_stays_down_with_the_endpoint():
    cl = ClosedLoop()
    try:
        cl.run(1.5)
        fsw = cl.fsw
        endpoint = MavlinkEndpoint(SYSID, fsw, cl.fsw_params, lambda frame: None)
        lat, lon = global_of(fsw.home.latest, 0.0, 2.0)
        endpoint.missions.replace(MISSION, [
            MissionItem(0, REL_INT, mav.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, 0, 0, 0, 1.0),
            MissionItem(1, REL_INT, mav.MAV_CMD_NAV_LAND, 0, 1, 0, 0, 0, 0, 0, 0, 0.0),
            MissionItem(2, REL_INT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 1.0),
        ])
        assert fsw.commander.request_mode(NavState.AUTO_MISSION).ok and fsw.commander.request_arm(cl.time_usec).ok

        def step_until(done, seconds):
            end = cl.time_usec + int(seconds * 1e6)
            while cl.time_usec < end:
                cl.step()
                endpoint.after_step(cl.time_usec)
                if done():
                    return True
            return False

        assert step_until(lambda: fsw.navigator.mission.current == 2, 12.0), "the landing item never completed"
        assert not step_until(lambda: cl.altitude > 0.3, 2.0), "took off again after the mission's landing"
    finally:
        cl.close()


PACKED_STREAMS = (mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
                  mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_VFR_HUD)


def test_the_streams_packed_from_wire_order_are_the_dialects_frames(flying):
    """Each frame of the four busiest streams is what the dialect packs from its fields, and says
    what the estimate says."""
    msgs = flying.run(SPARE_FLYING_STEPS)
    repack = Codec(SYSID, 1).mav
    for mid in PACKED_STREAMS:
        frames = of(msgs, mid)
        assert frames, f"no message {mid} in half a second"
        for msg in frames:
            repack.seq = msg.get_seq()
            assert msg.pack(repack) == msg.get_msgbuf()
    s = flying.fsw.state.latest
    att, attq, gpi, hud = (of(msgs, mid)[-1] for mid in PACKED_STREAMS)
    assert att.yaw == pytest.approx(s.yaw, abs=0.05)
    assert (attq.q1, attq.q2, attq.q3, attq.q4) == pytest.approx(s.q, abs=0.05)
    assert gpi.relative_alt == pytest.approx((s.alt - flying.home.alt) * 1000, abs=100)
    assert gpi.lat == pytest.approx(s.lat * 1e7, abs=100) and gpi.lon == pytest.approx(s.lon * 1e7, abs=100)
    assert hud.alt == pytest.approx(s.alt, abs=0.1)
    assert hud.throttle <= 1  # hovering on Titan takes under 1 % of full thrust (MPC_THR_HOVER)


def test_streams_start_again_after_a_new_interval(ground):
    """SET_MESSAGE_INTERVAL takes effect at once, even between two due times of the other streams."""
    ground.run(5)
    gpi = mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    assert answer(ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 20_000)).result == RESULT_ACCEPTED
    assert len(of(ground.run(1), gpi)) == 1  # at the next step, not when the other streams are due
    assert len(of(ground.run(25), gpi)) >= 4  # 50 Hz over 0.1 s
    assert answer(ground.long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, -1)).result == RESULT_ACCEPTED
    assert of(ground.run(250), gpi) == []
