"""Going to a Home-base charging bay: ask for one, fly there, land on its plate, latch, charge.

MAV_CMD_SS_GO_BAY (to a flying Cobot) starts it. The Cobot asks the Home-base for a bay
(MAV_CMD_SS_BAY_REQUEST, resent until answered); the answer's SS_BAY_STATUS says where the plate
is and along which heading a Cobot lies on it. In AUTO_LOITER (Hold), as the docking onto a
partner, it flies to SS_DOCK_APP_H above the plate's centre, aligns its shell's axis with the
plate's, descends at SS_DOCK_DESC_V as a precision landing onto a known target (the plate's
place comes over MAVLink from the Home-base; the Cobot's estimate and the Home-base share the
world's geodetic frame), presses on while its magnets pull it onto the steel and the funnels
seat it, and once latched lands and disarms on the plate. Then it asks the Home-base to charge
it (MAV_CMD_SS_CHARGE) and hands over the sample it holds (MAV_CMD_SS_SAMPLE_HANDOVER), each
resent until answered. MAV_CMD_SS_UNDOCK while in the bay powers the magnets (they release) until
the Cobot has left the plate. A Cobot found latched on a plate (after a restart, say) is in the
bay. A contact or latch that does not come within its time retries from above the plate while
SS_DOCK_RETRIES allows; a mode change or disarm in flight aborts. Every refusal, retry and abort
is a STATUSTEXT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable

from fsw.core.fsm import StateMachine
from fsw.core.geo import GeoOrigin
from fsw.core.keys import bay_of_partner
from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_DENIED, RESULT_IN_PROGRESS, RESULT_TEMPORARILY_REJECTED, Answer, mav,
)
from fsw.core.params import ParamStore
from fsw.core.schedule import Module
from fsw.cobot.approach import Approach, angle, face_heading
from fsw.cobot.commander import Commander
from fsw.cobot.topics import CobotBus, NavState
from hil.contract import DockSense

REQUEST_EVERY_S = 0.5  # a request to the Home-base is sent again until it answers
REQUEST_GIVE_UP_S = 5.0
AT_POINT_M = 0.3
ALIGN_XY_M = 0.05
ALIGN_SPEED = 0.1
ALIGN_YAW = math.radians(5.0)
ALIGNED_FOR_S = 0.5
PRESS_M = 0.05  # the descent aims this far past the plate
DESCEND_TIMEOUT_S = 30.0
LATCH_TIMEOUT_S = 5.0
LEFT_FOR_S = 1.0  # no plate in reach this long: the Cobot has left the bay
RELEASE_TIMEOUT_S = 120.0  # the magnets are not held powered longer than this for a take-off that does not come
ASK_AGAIN_S = 2.0  # a request the Home-base refused (a charge before it saw the latch) is asked again after this
RETREAT_DONE_M = 0.3


class BayState(Enum):
    IDLE = "idle"
    REQUEST = "request"  # asking the Home-base for a bay
    APPROACH = "approach"  # flying to the point above the plate
    ALIGN = "align"  # holding above it, heading matched
    DESCEND = "descend"  # down onto it
    LATCH = "latch"  # in contact, the magnets seating it
    IN_BAY = "in bay"  # latched on the plate: lands, disarms, charges
    RELEASE = "release"  # magnets powered until it has left the plate


class BayEvent(Enum):
    GO = "go"
    ASSIGNED = "assigned"
    REFUSED = "refused"
    AT_POINT = "at point"
    ALIGNED = "aligned"
    CONTACT = "contact"
    SEATED = "seated"
    RETRY = "retry"
    ABORT = "abort"
    FOUND_LATCHED = "found latched"
    LEAVE = "leave"
    LEFT = "left"
    PULLED_APART = "pulled apart"


S, E = BayState, BayEvent
FLYING = (S.APPROACH, S.ALIGN, S.DESCEND, S.LATCH)
ASKED_OR_FLYING = frozenset({S.REQUEST, *FLYING})
TABLE: dict[tuple[BayState, BayEvent], BayState] = {
    (S.IDLE, E.GO): S.REQUEST,
    (S.REQUEST, E.ASSIGNED): S.APPROACH,
    (S.REQUEST, E.REFUSED): S.IDLE,
    (S.REQUEST, E.ABORT): S.IDLE,
    (S.APPROACH, E.AT_POINT): S.ALIGN,
    (S.ALIGN, E.ALIGNED): S.DESCEND,
    (S.DESCEND, E.CONTACT): S.LATCH,
    (S.LATCH, E.SEATED): S.IN_BAY,
    (S.DESCEND, E.SEATED): S.IN_BAY,  # the magnets seated it within a step of the contact
    (S.DESCEND, E.RETRY): S.ALIGN,
    (S.LATCH, E.RETRY): S.ALIGN,
    **{(s, E.ABORT): S.IDLE for s in FLYING},
    (S.IDLE, E.FOUND_LATCHED): S.IN_BAY,
    (S.IN_BAY, E.LEAVE): S.RELEASE,
    (S.IN_BAY, E.PULLED_APART): S.IDLE,
    (S.RELEASE, E.LEFT): S.IDLE,
}


@dataclass(frozen=True)
class Plate:
    """A bay's plate as SS_BAY_STATUS gives it: WGS-84 degrees, its top's altitude, its axis."""
    bay: int
    lat: float
    lon: float
    alt: float
    heading: float  # rad from north


@dataclass
class Request:
    """A command to the Home-base, sent again until it answers (or gives up)."""
    command: int
    params: tuple[float, ...]
    first_sent: int
    next_send: int


class BayControl(Module):
    name = "bay_control"

    def __init__(self, bus: CobotBus, params: ParamStore, sysid: int, commander: Commander,
                 statustext: Callable[[int, str], None]):
        self.bus = bus
        self.p = params
        self.sysid = sysid
        self.commander = commander
        self.statustext = statustext
        self.machine: StateMachine[BayState, BayEvent] = StateMachine("bay", TABLE, S.IDLE, self._changed)
        self.bay = 0  # asked for (0: any), then assigned, then latched in
        self.plate: Plate | None = None
        self.requests: dict[int, Request] = {}  # by command: at most one of each in flight
        self.retries_left = 0
        self.charging_asked = False
        self._ask_after: dict[int, int] = {}  # a refused request's command -> when it may be asked again
        self._retreat: tuple[tuple[float, float, float], float] | None = None  # after an aborted descent: where to climb to, the heading
        self._approach = Approach(params)
        self._since: int | None = None
        self._entered_at = 0
        self._descent_z = 0.0
        self._dt = 0.02
        # set by the endpoint: send a command to the Home-base
        self.send_command: Callable[[int, tuple[float, ...]], None] = lambda command, params: None
        # set by the flight software: the sample to hand over ((number, ground, taken s, lat, lon, alt), or None)
        self.sample_to_hand: Callable[[], tuple[int, int, float, float, float, float] | None] = lambda: None
        self.handed_over: Callable[[int], None] = lambda number: None

    @property
    def state(self) -> BayState:
        return self.machine.state

    # --- commands ------------------------------------------------------------------------------
    def go(self, bay: float, now: int) -> Answer:
        """MAV_CMD_SS_GO_BAY from ground control or a mission."""
        if not math.isfinite(bay) or bay != int(bay) or bay < 0:
            return Answer(RESULT_DENIED, f"Go to bay denied: {bay:g} is no bay number")
        if self.state is not S.IDLE:
            if self.state in ASKED_OR_FLYING and int(bay) in (0, self.bay):
                return Answer(RESULT_ACCEPTED)  # a repeated command
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Go to bay denied: {self.state.value} already")
        if self.bus.dock_status.latest.state != mav.SS_DOCK_STATE_IDLE:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Go to bay denied: docking with a partner")
        status = self.bus.vehicle_status.latest
        if not status.armed or self.bus.land_detected.latest or self.bus.home.latest is None:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Go to bay denied: not flying")
        self.bay = int(bay)
        self.retries_left = int(self.p["SS_DOCK_RETRIES"])
        self.machine.handle(E.GO)
        self._ask(mav.MAV_CMD_SS_BAY_REQUEST, (0.0, float(self.bay)), now)
        self.statustext(6, "Go to bay: asking the Home-base for " + (f"bay {self.bay}" if self.bay else "a bay"))
        return Answer(RESULT_ACCEPTED)

    def leave(self, now: int) -> Answer | None:
        """MAV_CMD_SS_UNDOCK while in a bay (None: not in one, the docking module's business)."""
        if self.state is S.RELEASE:
            return Answer(RESULT_ACCEPTED)
        if self.state is not S.IN_BAY:
            return None
        status = self.bus.vehicle_status.latest
        if status.armed and not self.bus.land_detected.latest:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Undock denied: flying, land first")
        self.machine.handle(E.LEAVE)
        self.statustext(6, f"Leaving bay {self.bay}: magnets released")
        return Answer(RESULT_ACCEPTED)

    # --- the Home-base's answers -----------------------------------------------------------------
    def homebase_answered(self, command: int, result: int) -> None:
        req = self.requests.get(command)
        if req is None or result == RESULT_IN_PROGRESS:
            return
        if command == mav.MAV_CMD_SS_BAY_REQUEST:
            if result != RESULT_ACCEPTED:  # accepted: asked again until its SS_BAY_STATUS arrives
                del self.requests[command]
                self.machine.handle(E.REFUSED)
                self.statustext(4, "Go to bay: the Home-base refused (see its reason)")
            return
        del self.requests[command]
        if result != RESULT_ACCEPTED:
            self._ask_after[command] = self.bus.now + int(ASK_AGAIN_S * 1e6)
        if command == mav.MAV_CMD_SS_CHARGE:
            self.charging_asked = result == RESULT_ACCEPTED
            if result != RESULT_ACCEPTED:
                self.statustext(4, f"Bay {self.bay}: charge refused, asking again in {ASK_AGAIN_S:g} s")
        elif command == mav.MAV_CMD_SS_SAMPLE_HANDOVER and result == RESULT_ACCEPTED:
            self.handed_over(int(req.params[1]))

    def bay_status(self, msg) -> None:
        """An SS_BAY_STATUS from the Home-base: the assignment this Cobot asked for."""
        if self.state is not S.REQUEST or msg.cobot != self.sysid or msg.state != mav.SS_BAY_STATE_ASSIGNED:
            return
        if self.bay and msg.bay != self.bay:
            return
        self.bay = msg.bay
        self.plate = Plate(msg.bay, msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3, math.radians(msg.heading * 0.01))
        self.requests.pop(mav.MAV_CMD_SS_BAY_REQUEST, None)
        self.machine.handle(E.ASSIGNED)
        self.commander.request_mode(NavState.AUTO_LOITER)
        self.statustext(6, f"Go to bay: bay {self.bay} assigned, approaching")

    # --- the step ------------------------------------------------------------------------------
    def update(self, now: int, dt: float) -> None:
        self._dt = dt
        self._resend(now)
        sensed, state = self.bus.sensors.latest, self.bus.vehicle_state.latest
        sense = sensed.dock if sensed is not None else None
        latched_bay = bay_of_partner(sense.partner) if sense is not None and sense.latched > 0 else None
        st = self.state
        if st is S.IDLE and latched_bay is not None:
            self.bay = latched_bay
            self._retreat = None
            self.machine.handle(E.FOUND_LATCHED)
        elif st is S.IDLE and self._retreat is not None and state is not None:
            self._back_off(state)
        elif st is S.REQUEST and mav.MAV_CMD_SS_BAY_REQUEST not in self.requests:
            self.machine.handle(E.ABORT)  # the request gave up: the Home-base does not answer
        elif st in FLYING and state is not None:
            self._fly(st, state, sense, latched_bay, now)
        elif st is S.IN_BAY:
            self._in_bay(latched_bay, now)
        elif st is S.RELEASE:
            if self._held(sense is None, now, LEFT_FOR_S) or now - self._entered_at > RELEASE_TIMEOUT_S * 1e6:
                self.machine.handle(E.LEFT)
        powered = self.state is S.RELEASE
        if powered is not self.bus.bay_magnets.latest:
            self.bus.bay_magnets.publish(powered)

    def _fly(self, st: BayState, state, sense: DockSense | None, latched_bay: int | None, now: int) -> None:
        status = self.bus.vehicle_status.latest
        if status.nav_state is not NavState.AUTO_LOITER or not status.armed:
            self._abort("mode changed" if status.armed else "disarmed")
            return
        if latched_bay is not None and latched_bay == self.bay:
            self.machine.handle(E.SEATED)
            return
        plate, home = self.plate, self.bus.home.latest
        assert plate is not None and home is not None, "known before the approach starts"
        north, east, up = GeoOrigin(home.lat, home.lon, home.alt).to_local(plate.lat, plate.lon, plate.alt)
        xy = (home.pos[0] + north, home.pos[1] + east)
        face_z = home.pos[2] - up  # the plate's top, down
        centre_z = face_z - self.p["SS_DOCK_FACE_H"]  # where the Cobot's centre is when resting on it
        above = centre_z - self.p["SS_DOCK_APP_H"]
        yaw = face_heading(state.yaw, plate.heading)
        if st is S.APPROACH:
            self._go(state, xy, above, yaw)
            if math.dist(state.pos[:2], xy) < AT_POINT_M and abs(state.pos[2] - above) < AT_POINT_M:
                self.machine.handle(E.AT_POINT)
        elif st is S.ALIGN:
            self._go(state, xy, above, yaw)
            still = math.hypot(state.vel[0], state.vel[1]) < ALIGN_SPEED and abs(state.vel[2]) < ALIGN_SPEED
            aligned = (math.dist(state.pos[:2], xy) < ALIGN_XY_M and abs(angle(state.yaw - yaw)) < ALIGN_YAW
                       and abs(state.pos[2] - above) < AT_POINT_M and still)
            if self._held(aligned, now, ALIGNED_FOR_S):
                self._descent_z = state.pos[2]
                self.machine.handle(E.ALIGNED)
        elif st is S.DESCEND:
            target = centre_z + PRESS_M
            self._descent_z = min(self._descent_z + self.p["SS_DOCK_DESC_V"] * self._dt, target)
            self._go(state, xy, self._descent_z, yaw, self.p["SS_DOCK_DESC_V"])
            if sense is not None and sense.contact and bay_of_partner(sense.partner) == self.bay:
                self.machine.handle(E.CONTACT)
            elif now - self._entered_at > DESCEND_TIMEOUT_S * 1e6:
                self._retry("no contact with the plate", now)
        else:  # LATCH: press on while the magnets seat it
            self._go(state, xy, centre_z + PRESS_M, yaw)
            if now - self._entered_at > LATCH_TIMEOUT_S * 1e6:
                self._retry("the magnets did not latch", now)

    def _in_bay(self, latched_bay: int | None, now: int) -> None:
        if latched_bay is None and not self.bus.magnets_powered.latest:
            self.machine.handle(E.PULLED_APART)
            self.statustext(4, f"Bay {self.bay}: the dock opened")
            return
        if self.bus.vehicle_status.latest.armed:
            return  # landing on the plate: charging starts once disarmed
        if not self.charging_asked and self._may_ask(mav.MAV_CMD_SS_CHARGE, now):
            self._ask(mav.MAV_CMD_SS_CHARGE, (float(self.bay), 1.0), now)
        sample = self.sample_to_hand()
        if sample is not None and self._may_ask(mav.MAV_CMD_SS_SAMPLE_HANDOVER, now):
            number, ground, taken_s, lat, lon, alt = sample
            self._ask(mav.MAV_CMD_SS_SAMPLE_HANDOVER, (float(self.bay), float(number), float(ground), taken_s, lat, lon, alt),
                      now)

    def _may_ask(self, command: int, now: int) -> bool:
        return command not in self.requests and now >= self._ask_after.get(command, 0)

    def _back_off(self, state) -> None:
        """Climb away from the plate after an aborted descent, then hold (in AUTO_LOITER only)."""
        assert self._retreat is not None
        (x, y, z), yaw = self._retreat
        if abs(state.pos[2] - z) < RETREAT_DONE_M or self.bus.vehicle_status.latest.nav_state is not NavState.AUTO_LOITER:
            self._retreat = None
            self._approach.reset()
            self.bus.dock_setpoint.publish(None)
        else:
            self._go(state, (x, y), z, yaw)

    def _go(self, state, xy: tuple[float, float], z: float, yaw: float, descent: float = 0.0) -> None:
        self.bus.dock_setpoint.publish(self._approach.toward(state.pos, xy, z, yaw, self._dt, descent))

    def _retry(self, why: str, now: int) -> None:
        if self.retries_left <= 0:
            self._abort(f"{why}, no retries left")
            return
        self.retries_left -= 1
        self.statustext(4, f"Bay {self.bay}: {why}, retrying ({self.retries_left} left)")
        self.machine.handle(E.RETRY)

    def _abort(self, why: str) -> None:
        self.statustext(4, f"Go to bay aborted: {why}")
        self.machine.handle(E.ABORT)

    def _held(self, condition: bool, now: int, seconds: float) -> bool:
        if not condition:
            self._since = None
            return False
        if self._since is None:
            self._since = now
        return now - self._since >= seconds * 1e6

    def _changed(self, old: BayState, new: BayState, event: BayEvent) -> None:
        self._entered_at = self.bus.now
        self._since = None
        if new in (S.APPROACH, S.IDLE, S.IN_BAY) or old in FLYING and new not in FLYING:
            self._approach.reset()
            if self.bus.dock_setpoint.latest is not None:
                self.bus.dock_setpoint.publish(None)
        if new is S.IN_BAY:
            self.charging_asked = False
            self.statustext(6, f"In bay {self.bay}: latched")
            if self.bus.vehicle_status.latest.armed:
                self.commander.request_mode(NavState.AUTO_LAND)  # on the plate already: lands and disarms
        elif new is S.RELEASE:
            self.requests.clear()  # a charge or hand-over not answered yet is moot now
        elif new is S.IDLE:
            self.requests.clear()
            self._ask_after.clear()
            state = self.bus.vehicle_state.latest
            if old in (S.DESCEND, S.LATCH) and state is not None and self.bus.vehicle_status.latest.armed:
                self._retreat = ((state.pos[0], state.pos[1], state.pos[2] - self.p["SS_DOCK_APP_H"]), state.yaw)
            if old in (S.APPROACH, S.ALIGN, S.DESCEND, S.LATCH) and self.bay:
                self._ask(mav.MAV_CMD_SS_BAY_RELEASE, (float(self.bay),), self.bus.now)  # give the bay back
            if old is S.RELEASE:
                self.statustext(6, f"Left bay {self.bay}")
            self.plate = None

    # --- requests to the Home-base -----------------------------------------------------------------
    def _ask(self, command: int, params: tuple[float, ...], now: int) -> None:
        self.requests[command] = Request(command, params, now, now)
        self._resend(now)

    def _resend(self, now: int) -> None:
        for command, req in list(self.requests.items()):
            if now < req.next_send:
                continue
            if now - req.first_sent > REQUEST_GIVE_UP_S * 1e6:
                del self.requests[command]
                self.statustext(4, f"Bay: the Home-base does not answer command {command}")
                continue
            req.next_send = now + int(REQUEST_EVERY_S * 1e6)
            self.send_command(command, req.params)

