"""The docking module: flies this Cobot's side of a dock through the docking table.

The flying Cobot (ACTIVE) is told MAV_CMD_SS_DOCK by ground control: it checks itself (flying,
not docked), asks its partner over the radio to be its base (the same command with role 1,
resent until the partner answers) and answers ground control MAV_RESULT_IN_PROGRESS at once, then
the partner's verdict: accepted, or its refusal and reason ("landed" and "not docked" are the
partner's to check), or that it never answered. Then it flies, in AUTO_LOITER, to the point
SS_DOCK_APP_H above the partner's face (the partner's position from the SS_DOCK_STATUS it sends
at 10 Hz), aligns its shell's axis with the partner's, waits for the partner to lie face up,
descends onto it, lets the magnets seat the faces, lifts SS_DOCK_LIFT_H for the lift test (the
joint's load must show the partner hanging on it), and lands the pair. The partner (BASE) turns
onto its back with its rotors, waits, latches, feels itself lifted, and is docked. Undocking
powers the magnets on both sides; the flying Cobot climbs away and the base rights itself.
Each side watches the other's status: a partner that gives up or falls silent ends its side too.

What the docking face's sensors read arrives in the HIL step (SS_DOCK_SENSE); the magnets'
power leaves in the actuator frame (bus `dock_magnets`), the turtle's motor outputs through the
allocation (bus `turtle_outputs`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from fsw.core.geo import GeoOrigin
from fsw.core.keys import is_cobot
from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_DENIED, RESULT_FAILED, RESULT_IN_PROGRESS, RESULT_TEMPORARILY_REJECTED, Answer, mav,
)
from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.core.schedule import Module
from fsw.cobot.approach import Approach, angle, face_heading
from fsw.cobot.commander import PAIR_MODES, Commander
from fsw.cobot.control.allocation import rotors
from fsw.cobot.control.turtle import ON_ITS_BACK, UPRIGHT, Turtle
from fsw.cobot.docking import DockEvent, Docking, DockRole, DockState
from fsw.cobot.topics import CobotBus, DockStatus, NavState, PositionSetpoint, VehicleState
from hil.contract import DockSense

S, E = DockState, DockEvent
PARTNER_TIMEOUT_S = 3.0  # a partner not heard for this long is gone
REQUEST_EVERY_S = 0.5  # a request to the partner is sent again until it answers
REQUEST_GIVE_UP_S = 4.0
ALIGNED_FOR_S = 0.5
ALIGN_XY_M = 0.05
ALIGN_SPEED = 0.1
ALIGN_YAW = math.radians(5.0)
AT_POINT_M = 0.3
SEPARATED_FOR_S = 1.0
VERIFY_LIFTED_M = 0.1  # this far above where it was at the latch, the pair has been lifted
IN_CONTACT = frozenset({S.LATCH, S.VERIFY})
PRESS_M = 0.05  # the descent aims this far past the contact
DIALECT_STATE: dict[DockState, int] = {
    S.IDLE: mav.SS_DOCK_STATE_IDLE, S.APPROACH: mav.SS_DOCK_STATE_APPROACH, S.ALIGN: mav.SS_DOCK_STATE_ALIGN,
    S.DESCEND: mav.SS_DOCK_STATE_DESCEND, S.TURN_OVER: mav.SS_DOCK_STATE_TURN_OVER,
    S.WAIT_PARTNER: mav.SS_DOCK_STATE_WAIT_PARTNER, S.LATCH: mav.SS_DOCK_STATE_LATCH,
    S.VERIFY: mav.SS_DOCK_STATE_VERIFY, S.DOCKED: mav.SS_DOCK_STATE_DOCKED, S.RELEASE: mav.SS_DOCK_STATE_RELEASE,
    S.SEPARATE: mav.SS_DOCK_STATE_SEPARATE, S.RIGHT: mav.SS_DOCK_STATE_RIGHT,
}
STATE_OF_DIALECT = {v: k for k, v in DIALECT_STATE.items()}

PARAMS: list[ParamSpec] = [
    fparam("SS_DOCK_APP_H", 1.0, 0.3, 5.0, "m", "Docking: height above the partner's face where the approach aligns"),
    fparam("SS_DOCK_DESC_V", 0.15, 0.02, 1.0, "m/s", "Docking: descent speed onto the partner"),
    fparam("SS_DOCK_XY_V", 0.5, 0.05, 3.0, "m/s", "Docking: speed of the approach to the point above the partner"),
    fparam("SS_DOCK_LIFT_H", 0.3, 0.1, 2.0, "m", "Docking: how high the lift test lifts the pair"),
    # half a Cobot's weight on Titan (1.1 kg x 1.352 m/s^2): a partner hanging on the dock pulls more
    fparam("SS_DOCK_LIFT_N", 0.7, 0.0, 50.0, "N", "Docking: the load that shows the partner came along"),
    fparam("SS_DOCK_FACE_H", 0.1, 0.0, 1.0, "m", "Docking face below the centre of mass (half the shell's height)"),
    fparam("SS_DOCK_PEM_N", 15.0, 0.0, 100.0, "N", "Hold of one docking magnet on its plate, unpowered (report: 15 N)"),
]


@dataclass
class Partner:
    """The partner as its last SS_DOCK_STATUS says."""
    heard_at: int
    lat: float
    lon: float
    alt: float
    heading: float  # rad
    state: DockState
    partner: int
    landed: bool


@dataclass
class Request:
    """A dock or undock request to the partner, sent again until it answers."""
    command: int
    role: float
    first_sent: int
    next_send: int
    requester: tuple[int, int] | None  # ground control's (system, component), for the final answer


class DockControl(Module):
    name = "docking"

    def __init__(self, bus: CobotBus, params: ParamStore, sysid: int, commander: Commander,
                 statustext: Callable[[int, str], None]):
        self.bus = bus
        self.p = params
        self.sysid = sysid
        self.commander = commander
        self.statustext = statustext
        self.machine = Docking(int(params["SS_DOCK_RETRIES"]), statustext)
        self.partner: Partner | None = None
        self.request: Request | None = None
        self.turtle: Turtle | None = None
        self._since: int | None = None  # when the condition the current state waits for began holding
        self._rest_alt = 0.0  # its altitude when the lift test began
        self._descent_z = 0.0  # the active: the descending setpoint (down)
        self._lift_z = 0.0  # the active: the lift test's setpoint (down)
        self._turtle_out: list[float] | None = None
        self._approach = Approach(params)  # the moving setpoint of the approach
        self._dt = 0.02
        self._was_docked = False
        self._leftover = False  # a dock a failed attempt left latched: released before anything moves
        self._retreat: PositionSetpoint | None = None  # the active, after an attempt ended: back up above the partner
        self._state_seen = S.IDLE
        # set by the endpoint: send a command to another Cobot; give ground control the final answer
        self.send_command: Callable[[int, int, float, float], None] = lambda target, command, p1, p2: None
        self.final_answer: Callable[[tuple[int, int], int, int, str], None] = lambda requester, command, result, text: None

    # --- commands ------------------------------------------------------------------------------
    def dock(self, partner: float, role: float, source: int, requester: tuple[int, int], now: int) -> Answer:
        """MAV_CMD_SS_DOCK from ground control (role 0) or from the partner that flies (role 1)."""
        if not (math.isfinite(partner) and math.isfinite(role)) or round(role) not in (0, 1):
            return Answer(RESULT_DENIED, "Dock denied: partner must be a system id, role 0 or 1")
        pid, m = int(round(partner)), self.machine
        if not is_cobot(pid) or pid == self.sysid:
            return Answer(RESULT_DENIED, f"Dock denied: no Cobot {pid} to dock with")
        if round(role) == 1:
            return self._be_base(pid, now)
        if m.state is not S.IDLE:
            if m.partner == pid and m.role is DockRole.ACTIVE:
                return Answer(RESULT_ACCEPTED)  # a repeated command
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Dock denied: {m.state.value} with {m.partner}")
        if self.request is not None and self.request.command == mav.MAV_CMD_SS_DOCK:
            if m.partner == pid:
                self.request.requester = requester
                return Answer(RESULT_IN_PROGRESS)
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Dock denied: asking {m.partner} already")
        status, landed = self.bus.vehicle_status.latest, self.bus.land_detected.latest
        if not status.armed or landed or self.bus.vehicle_state.latest is None or self.bus.home.latest is None:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Dock denied: not flying")
        m.partner = pid
        self.request = Request(mav.MAV_CMD_SS_DOCK, 1.0, now, now, requester)
        return Answer(RESULT_IN_PROGRESS)

    def _be_base(self, pid: int, now: int) -> Answer:
        m = self.machine
        if m.state is not S.IDLE:
            if m.partner == pid and m.role is DockRole.BASE:
                return Answer(RESULT_ACCEPTED)
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Dock denied: {m.state.value} with {m.partner}")
        if not self.bus.land_detected.latest:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Dock denied: flying")
        if self.bus.vehicle_status.latest.armed:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Dock denied: armed (a base must be landed and disarmed)")
        armed = self.commander.request_arm(now)  # to turn over with its rotors
        if not armed.ok:
            return Answer(armed.result, armed.reason.replace("Arming denied", "Dock denied"))
        m.start(DockRole.BASE, pid, now)
        self.statustext(6, f"Docking: base for {pid}, turning over")
        return Answer(RESULT_ACCEPTED)

    def undock(self, source: int, now: int) -> Answer:
        m = self.machine
        if m.state is S.IDLE:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Undock denied: not docked")
        if m.state is not S.DOCKED:
            if m.state in (S.RELEASE, S.SEPARATE, S.RIGHT):
                return Answer(RESULT_ACCEPTED)
            m.abort(f"partner {m.partner} gave up" if source == m.partner else "undock commanded", now)
            return Answer(RESULT_ACCEPTED)
        status = self.bus.vehicle_status.latest
        if status.armed and not self.bus.land_detected.latest:
            return Answer(RESULT_TEMPORARILY_REJECTED, "Undock denied: flying, land first")
        if status.armed and status.nav_state in PAIR_MODES:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Undock denied: in {status.nav_state.name}, disarm first")
        m.undock(now)
        self._tell_partner(mav.MAV_CMD_SS_UNDOCK, source, now)
        return Answer(RESULT_ACCEPTED)

    def _tell_partner(self, command: int, source: int, now: int) -> None:
        """Pass an undock on to the partner, unless the partner is who asked."""
        if source != self.machine.partner:
            self.request = Request(command, 0.0, now, now, None)

    def partner_answered(self, source: int, command: int, result: int) -> None:
        """The partner's COMMAND_ACK to a request of ours."""
        req, m = self.request, self.machine
        if req is None or command != req.command or source != m.partner or result == RESULT_IN_PROGRESS:
            return
        self.request = None
        if command != mav.MAV_CMD_SS_DOCK:
            return
        if result == RESULT_ACCEPTED:
            m.start(DockRole.ACTIVE, source, self.bus.now)
            self.commander.request_mode(NavState.AUTO_LOITER)
            text = f"Docking with {source}: approaching"
        else:
            text = f"Dock denied: partner {source} refused"
            m.partner = 0
        if req.requester is not None:
            self.final_answer(req.requester, command, result, text)

    def partner_status(self, source: int, msg, now: int) -> None:
        """An SS_DOCK_STATUS from another Cobot: kept when it is the partner (or asked to be)."""
        if source != self.machine.partner:
            return
        self.partner = Partner(now, msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3, math.radians(msg.heading * 0.01),
                               STATE_OF_DIALECT.get(msg.state, S.IDLE), msg.partner,
                               msg.landed_state == mav.MAV_LANDED_STATE_ON_GROUND)

    # --- the step ------------------------------------------------------------------------------
    def update(self, now: int, dt: float) -> None:
        self._dt = dt
        self._resend(now)
        m = self.machine
        m.tick(now)
        if m.state is not self._state_seen:
            self._entered(m.state, now)
        sensed = self.bus.sensors.latest
        sense = sensed.dock if sensed is not None else None
        state = self.bus.vehicle_state.latest
        if m.state is S.IDLE and self._retreat is not None and state is not None:
            self._back_off(state)
        if m.state is not S.IDLE and state is not None:
            self._watch_partner(now)
            if m.state is S.DOCKED:
                self._hold_dock(sense, now)
            elif m.state in (S.RELEASE, S.SEPARATE):
                self._part(m.state, sense, now)
            elif m.role is DockRole.ACTIVE:
                self._fly(m.state, state, sense, now)
            else:
                self._lie(m.state, state, sense, now)
        if m.state is not self._state_seen:
            self._entered(m.state, now)
        self._publish(sense)

    def _entered(self, new: DockState, now: int) -> None:
        old, self._state_seen = self._state_seen, new
        self._since = None
        if old in IN_CONTACT and new not in IN_CONTACT and new is not S.DOCKED:
            self._leftover = True  # retried or gave up in contact
        state = self.bus.vehicle_state.latest
        if new is S.DOCKED:
            self.statustext(6, f"Docked with {self.machine.partner}")
            self._was_docked = True
        elif new is S.IDLE and self._was_docked and old in (S.SEPARATE, S.RIGHT):
            self.statustext(6, f"Undocked from {self.machine.partner}")
        if new is S.IDLE:
            self._was_docked = False
            if old in (S.APPROACH, S.ALIGN, S.DESCEND, S.LATCH, S.VERIFY, S.TURN_OVER, S.WAIT_PARTNER):
                self.request = Request(mav.MAV_CMD_SS_UNDOCK, 0.0, now, now, None)  # tell the partner it is over
                sp = self.bus.dock_setpoint.latest
                if sp is not None and state is not None and old in (S.DESCEND, S.LATCH, S.VERIFY):
                    up = state.pos[2] - self.p["SS_DOCK_APP_H"]
                    self._retreat = PositionSetpoint((state.pos[0], state.pos[1], up), (0.0, 0.0, 0.0), sp.yaw)
            self.turtle = None
            self._turtle_out = None
            if old is not S.IDLE and self.machine.role is DockRole.ACTIVE and self._retreat is None:
                self._stop_flying()
            self.partner = None
        elif new in (S.TURN_OVER, S.RIGHT):
            if not self.bus.vehicle_status.latest.armed:
                answer = self.commander.request_arm(now)
                if not answer.ok:
                    self.machine.fail(answer.reason.replace("Arming denied: ", ""), now)
                    return
            hover = self.p["MPC_THR_HOVER"]
            self.turtle = Turtle(ON_ITS_BACK if new is S.TURN_OVER else UPRIGHT, hover, [y for _, y, _ in rotors(self.p)])
        elif new is S.VERIFY and state is not None:
            self._rest_alt = state.alt
            self._lift_z = state.pos[2] - self.p["SS_DOCK_LIFT_H"]
        elif new is S.DESCEND and state is not None:
            self._descent_z = state.pos[2]
        if new is S.DOCKED and self.machine.role is DockRole.ACTIVE:
            self._stop_flying()
            self.commander.request_mode(NavState.AUTO_LAND)  # the pair lands as one
        elif new is S.SEPARATE and self.machine.role is DockRole.ACTIVE and self.bus.land_detected.latest:
            self.commander.request_mode(NavState.AUTO_TAKEOFF)  # climbs away from the base
            if not self.bus.vehicle_status.latest.armed:
                self.commander.request_arm(now)

    def _back_off(self, state: VehicleState) -> None:
        """Climb away from the partner after a failed attempt, then hold (in AUTO_LOITER only)."""
        sp = self._retreat
        assert sp is not None
        if (abs(state.pos[2] - sp.pos[2]) < AT_POINT_M
                or self.bus.vehicle_status.latest.nav_state is not NavState.AUTO_LOITER):
            self._retreat = None
            self._stop_flying()
        elif self.bus.dock_setpoint.latest is not sp:
            self.bus.dock_setpoint.publish(sp)

    def _stop_flying(self) -> None:
        """The manoeuvre ended: the flying Cobot holds where it is."""
        self._approach.reset()
        if self.bus.dock_setpoint.latest is not None:
            self.bus.dock_setpoint.publish(None)

    def _watch_partner(self, now: int) -> None:
        m, p = self.machine, self.partner
        if m.state in (S.DOCKED, S.RELEASE, S.SEPARATE, S.RIGHT):
            return  # a docked pair sits still; undocking ends on each side's own sensing
        if p is None or now - p.heard_at > PARTNER_TIMEOUT_S * 1e6:
            if now - m.entered_at > PARTNER_TIMEOUT_S * 1e6:
                m.abort(f"partner {m.partner} silent", now)
            return
        if p.partner != self.sysid or (p.state is S.IDLE and now - m.entered_at > PARTNER_TIMEOUT_S * 1e6):
            m.abort(f"partner {m.partner} gave up", now)

    def _held(self, condition: bool, now: int, seconds: float) -> bool:
        """Whether `condition` has held for `seconds` (restarted when it does not hold)."""
        if not condition:
            self._since = None
            return False
        if self._since is None:
            self._since = now
        return now - self._since >= seconds * 1e6

    # --- the flying side ---------------------------------------------------------------------------
    def _fly(self, st: DockState, state: VehicleState, sense: DockSense | None, now: int) -> None:
        m, p = self.machine, self.partner
        if st in (S.APPROACH, S.ALIGN, S.DESCEND, S.LATCH) and self.bus.vehicle_status.latest.nav_state is not NavState.AUTO_LOITER:
            m.abort("mode changed", now)
            return
        if self._leftover:
            return  # a dock left from a failed attempt: hold still while the magnets release it
        if st in (S.APPROACH, S.ALIGN, S.DESCEND, S.LATCH) and p is not None:
            xy, face_z, yaw = self._partner_face(p, state)
            above = face_z - self.p["SS_DOCK_FACE_H"] - self.p["SS_DOCK_APP_H"]
            if st is S.APPROACH:
                self._go(xy, above, yaw)
                if math.dist(state.pos[:2], xy) < AT_POINT_M and abs(state.pos[2] - above) < AT_POINT_M:
                    m.handle(E.AT_POINT, now)
            elif st is S.ALIGN:
                self._go(xy, above, yaw)
                still = math.hypot(state.vel[0], state.vel[1]) < ALIGN_SPEED and abs(state.vel[2]) < ALIGN_SPEED
                aligned = (math.dist(state.pos[:2], xy) < ALIGN_XY_M and abs(angle(state.yaw - yaw)) < ALIGN_YAW
                           and abs(state.pos[2] - above) < AT_POINT_M and still and p.state is S.WAIT_PARTNER
                           and p.landed)
                if self._held(aligned, now, ALIGNED_FOR_S):
                    m.handle(E.ALIGNED, now)
            elif st is S.DESCEND:
                target = face_z - self.p["SS_DOCK_FACE_H"] + PRESS_M
                self._descent_z = min(self._descent_z + self.p["SS_DOCK_DESC_V"] * self._dt, target)
                self._go(xy, self._descent_z, yaw, self.p["SS_DOCK_DESC_V"])
                if sense is not None and sense.contact:
                    m.handle(E.CONTACT, now)
            else:  # LATCH: press on while the magnets seat the faces
                self._go(xy, face_z - self.p["SS_DOCK_FACE_H"] + PRESS_M, yaw)
                if sense is not None and sense.latched > 0:
                    m.handle(E.SEATED, now)
        elif st is S.VERIFY:
            self._lift_test(state, sense, now)

    def _part(self, st: DockState, sense: DockSense | None, now: int) -> None:
        """Undocking, on either side: released once no magnet holds, apart once no face is in reach."""
        if st is S.RELEASE:
            if sense is None or sense.latched == 0:
                self.machine.handle(E.RELEASED, now)
        elif self._held(sense is None, now, SEPARATED_FOR_S):
            self.machine.handle(E.SEPARATED, now)

    def _hold_dock(self, sense: DockSense | None, now: int) -> None:
        """Docked: the magnets let go only when powered; a dock that opened otherwise was pulled apart."""
        if (sense is None or sense.latched == 0) and not self.bus.magnets_powered.latest:
            self.machine.pulled_apart(now)

    def _lift_test(self, state: VehicleState, sense: DockSense | None, now: int) -> None:
        m = self.machine
        if sense is None or sense.latched == 0:
            m.fail("the dock opened in the lift test", now)
            return
        sp = self.bus.dock_setpoint.latest
        if sp is not None:
            self._go((sp.pos[0], sp.pos[1]), self._lift_z, sp.yaw)
        if state.alt - self._rest_alt >= VERIFY_LIFTED_M:
            if sense.joint_force >= self.p["SS_DOCK_LIFT_N"]:
                m.handle(E.LIFTED, now)
            else:
                m.fail(f"partner did not come along ({sense.joint_force:.1f} N on the dock)", now)

    def _partner_face(self, p: Partner, state: VehicleState) -> tuple[tuple[float, float], float, float]:
        """The partner's face in this Cobot's local frame (north, east; down) and the heading to
        match (the partner's, or the reverse of it, whichever is nearer: the faces are symmetric)."""
        home = self.bus.home.latest
        assert home is not None, "checked before docking starts"
        north, east, up = GeoOrigin(home.lat, home.lon, home.alt).to_local(p.lat, p.lon, p.alt)
        xy = (home.pos[0] + north, home.pos[1] + east)
        face_z = home.pos[2] - up - self.p["SS_DOCK_FACE_H"]  # the base lies face up
        yaw = face_heading(state.yaw, p.heading)
        return xy, face_z, yaw

    def _go(self, xy: tuple[float, float], z: float, yaw: float, descent: float = 0.0) -> None:
        """Fly toward a point (`fsw.cobot.approach`)."""
        state = self.bus.vehicle_state.latest
        assert state is not None, "checked by update"
        self.bus.dock_setpoint.publish(self._approach.toward(state.pos, xy, z, yaw, self._dt, descent))

    # --- the base -----------------------------------------------------------------------------------
    def _lie(self, st: DockState, state: VehicleState, sense: DockSense | None, now: int) -> None:
        m = self.machine
        if st in (S.TURN_OVER, S.RIGHT):
            if self.turtle is None:
                return
            self._turtle_out = self.turtle.update(now, state.q, state.rates[0])
            if self.turtle.done:
                self._turtle_out = None
                self.commander.request_disarm()
                m.handle(E.TURNED if st is S.TURN_OVER else E.RIGHTED, now)
        elif st is S.WAIT_PARTNER:
            if sense is not None and sense.contact:
                m.handle(E.CONTACT, now)
        elif st in (S.LATCH, S.VERIFY) and self.partner is not None and self.partner.state in (S.APPROACH, S.ALIGN):
            m.handle(E.RETRY, now)  # the partner is trying again: wait for it again
        elif st is S.LATCH:
            if sense is not None and sense.latched > 0:
                m.handle(E.SEATED, now)
        elif st is S.VERIFY:
            if state.alt - self._rest_alt >= VERIFY_LIFTED_M and sense is not None and sense.latched > 0:
                m.handle(E.LIFTED, now)

    # --- outputs and the partner link ------------------------------------------------------------------
    def _publish(self, sense: DockSense | None) -> None:
        m, bus = self.machine, self.bus
        st = m.state
        if self._leftover and (sense is None or sense.latched == 0):
            self._leftover = False
        powered = st in (S.RELEASE, S.SEPARATE) or self._leftover
        if powered is not bus.magnets_powered.latest:
            bus.magnets_powered.publish(powered)
        turtle = self._turtle_out if st in (S.TURN_OVER, S.RIGHT) else None
        if turtle != bus.turtle.latest:
            bus.turtle.publish(turtle)
        engaged = sense.latched if sense is not None else 0
        status = DockStatus(
            DIALECT_STATE[st], mav.SS_DOCK_ROLE_BASE if m.role is DockRole.BASE else mav.SS_DOCK_ROLE_ACTIVE,
            m.partner, engaged, sense.joint_force if sense is not None else math.nan, self.p["SS_DOCK_PEM_N"] * engaged,
            sense.gap if sense is not None else math.nan, m.retries_left)
        bus.dock_status.publish(status)

    def _resend(self, now: int) -> None:
        req = self.request
        if req is None or now < req.next_send:
            return
        if now - req.first_sent > REQUEST_GIVE_UP_S * 1e6:
            self.request = None
            partner = self.machine.partner
            if req.command == mav.MAV_CMD_SS_DOCK:
                self.machine.partner = 0
                if req.requester is not None:
                    self.final_answer(req.requester, req.command, RESULT_FAILED,
                                      f"Dock denied: partner {partner} does not answer (unknown or out of range)")
            else:
                self.statustext(4, f"Undock: partner {partner} does not answer")
            return
        req.next_send = now + int(REQUEST_EVERY_S * 1e6)
        self.send_command(self.machine.partner, req.command, float(self.sysid), req.role)

