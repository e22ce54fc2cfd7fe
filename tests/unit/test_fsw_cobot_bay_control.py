"""The bay module (fsw/cobot/bay_control.py): every row of its table and nothing without one,
MAV_CMD_SS_GO_BAY's refusals with their reasons and nothing changed, the request to the Home-base
sent at once and again until it answers (a fake clock and a fake send_command), the bay's charge,
hand-over and release, and landings on a real bay's plate flown by the flight software on a
pybullet Cobot (tests/closed_loop.py with the Home-base's bays in the world): latched, disarmed,
charging, released; a sample handed over; a mode change; a latch that never comes."""

import logging
import math
from dataclasses import replace

import pytest

from fsw.core.bay_layout import PLATE_HEIGHT_M, bay_sites
from fsw.core.bus import Topic
from fsw.core.fsm import StateMachine
from fsw.core.geo import SOTRA_PATERA, GeoOrigin
from fsw.core.keys import HOMEBASE_SYSID, bay_partner
from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_DENIED, RESULT_FAILED, RESULT_IN_PROGRESS, RESULT_TEMPORARILY_REJECTED,
    RESULT_UNSUPPORTED, Answer, Codec, DatagramParser, mav,
)
from fsw.core.params import ParamStore
from fsw.cobot import bay_control
from fsw.cobot.bay_control import REQUEST_EVERY_S, REQUEST_GIVE_UP_S, TABLE, BayControl, BayEvent, BayState
from fsw.cobot.commander import Commander, Conditions
from fsw.cobot.params import ALL as FSW_PARAMS
from fsw.cobot.sampler import Footing, SampleState, SamplerState
from fsw.cobot.topics import IDLE_DOCK, CobotBus, Home, NavState, VehicleStatus
from fsw.homebase.station import ALL_PARAMS as HB_PARAMS, Station
from hil.contract import DockSense, ImuSample, SensorStep, TruthState
from sim_bridge.airframe import Airframe
from sim_bridge.homebase import build_homebase
from sim_bridge.pem import PEM_COUNT
from tests.closed_loop import ClosedLoop

S, E = BayState, BayEvent
SECOND = 1_000_000
EVERY_US, GIVE_UP_US = round(REQUEST_EVERY_S * SECOND), round(REQUEST_GIVE_UP_S * SECOND)
UPDATE_US = 20_000  # the module's 50 Hz (POSITION_DIVIDER of the 250 Hz HIL rate)
BAY_REQUEST, CHARGE, HANDOVER = mav.MAV_CMD_SS_BAY_REQUEST, mav.MAV_CMD_SS_CHARGE, mav.MAV_CMD_SS_SAMPLE_HANDOVER
TEMP = RESULT_TEMPORARILY_REJECTED
WARNING, INFO = 4, 6
HB = Codec(HOMEBASE_SYSID, 191)


def rig_commander(params: ParamStore) -> Commander:
    """A commander of its own (its vehicle_status not the rig's bus), flying POSCTL, whose
    conditions allow the modes the bay module asks for: `intended` shows the last one granted."""
    commander = Commander(params, status=Topic("vehicle_status", VehicleStatus(True, NavState.POSCTL, False, False,
                                                                               False, True)))
    commander.cond = Conditions(attitude=True, altitude=True, position=True, home=True, imu=True, nav_fix=True)
    commander.intended = commander.nav_state = NavState.POSCTL
    return commander


class Rig:
    """A bay module on its own bus and a fake clock: flying (armed, in the air, home set) unless
    told otherwise; what it sends the Home-base and its STATUSTEXTs are recorded."""

    def __init__(self, armed: bool = True, landed: bool = False, home: bool = True, sysid: int = 1):
        self.bus = CobotBus()
        self.params = ParamStore(FSW_PARAMS)
        self.commander = rig_commander(self.params)
        self.texts: list[tuple[int, str]] = []
        self.bc = BayControl(self.bus, self.params, sysid, self.commander, lambda sev, t: self.texts.append((sev, t)))
        self.sent: list[tuple[int, int, tuple[float, ...]]] = []  # (now, command, params)
        self.bc.send_command = lambda command, params: self.sent.append((self.now, command, tuple(params)))
        self.now = SECOND
        self.dock: DockSense | None = None
        self.bus.vehicle_status.publish(VehicleStatus(armed, NavState.AUTO_LOITER, False, False, False, True))
        self.bus.land_detected.publish(landed)
        if home:
            self.bus.home.publish(Home((0.0, 0.0, 0.0), SOTRA_PATERA.lat_deg, SOTRA_PATERA.lon_deg, 0.0, 0.0))

    def go(self, bay: float) -> Answer:
        return self.bc.go(bay, self.now)

    def sense(self) -> None:
        """This step's HIL input: nothing but what the docking face reads (`self.dock`)."""
        truth = TruthState((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), SOTRA_PATERA.lat_deg, SOTRA_PATERA.lon_deg, 0.0,
                           (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        imu = ImuSample(None, None, None, None, None, 20.0)
        self.bus.sensors.publish(SensorStep(self.now, imu, truth, None, None, self.dock, None))

    def advance(self, us: int, each=None) -> None:
        """Run the module's update every UPDATE_US for `us`; `each()` after every update."""
        end = self.now + us
        while self.now < end:
            self.now += UPDATE_US
            self.sense()
            self.bc.update(self.now, UPDATE_US * 1e-6)
            if each is not None:
                each()

    def sent_of(self, command: int) -> list[int]:
        """When `command` was sent."""
        return [t for t, c, _ in self.sent if c == command]


def snapshot(r: Rig):
    bc = r.bc
    return (bc.state, bc.bay, bc.plate, {k: replace(v) for k, v in bc.requests.items()}, bc.retries_left,
            bc.charging_asked, list(r.texts), list(r.sent), r.commander.intended, r.bus.dock_setpoint.latest,
            r.bus.bay_magnets.latest)


def bay_status_msg(bay: int = 1, cobot: int = 1, state: int = mav.SS_BAY_STATE_ASSIGNED, lat: float = -14.49999,
                   lon: float = -39.99998, alt: float = 0.03, heading_deg: float = 45.0):
    """An SS_BAY_STATUS as the Home-base sends it, through the wire."""
    msg = HB.mav.ss_bay_status_encode(0, round(lat * 1e7), round(lon * 1e7), round(alt * 1000), 0.0, 0.0, 0.0, 0.0,
                                      round(heading_deg * 100) % 36000, bay, state, cobot)
    (decoded,) = DatagramParser().parse(HB.encode(msg))
    assert decoded.get_srcSystem() == HOMEBASE_SYSID
    return decoded


# --- the table ------------------------------------------------------------------------------
ROWS = StateMachine("bay", TABLE, S.IDLE).rows()


def test_the_module_runs_exactly_the_table():
    machine = Rig().bc.machine
    assert {(s, e): n for s, e, n in machine.rows()} == TABLE
    assert machine.state is S.IDLE


@pytest.mark.parametrize("state, event, target", ROWS, ids=[f"{s.name}-{e.name}" for s, e, _ in ROWS])
def test_every_row_of_the_table(state, event, target, caplog):
    caplog.set_level(logging.INFO, logger="bay")
    r = Rig()
    r.bc.bay = 1
    r.bc.machine.state = state  # the row under test
    assert r.bc.machine.handle(event)
    assert r.bc.state is target
    assert [rec.getMessage() for rec in caplog.records if rec.name == "bay"] == \
        [f"{state.name} -> {target.name} on {event.name}"]
    if target is S.IN_BAY:  # latched while armed: it lands on the plate
        assert r.commander.intended is NavState.AUTO_LAND and (INFO, "In bay 1: latched") in r.texts
    if target is S.IDLE:  # an attempt that ended gives its bay back
        gave_back = {mav.MAV_CMD_SS_BAY_RELEASE} if state in (S.APPROACH, S.ALIGN, S.DESCEND, S.LATCH) else set()
        assert set(r.bc.requests) == gave_back and r.bc.plate is None
        assert ((INFO, "Left bay 1") in r.texts) == (state is S.RELEASE)


def reachable(start: BayState) -> set[BayState]:
    """Every state the table leads to from `start`."""
    seen, frontier = {start}, [start]
    while frontier:
        state = frontier.pop()
        for (a, _), b in TABLE.items():
            if a is state and b not in seen:
                seen.add(b)
                frontier.append(b)
    return seen


def test_every_state_is_reached_from_idle_and_leads_back_to_it():
    assert reachable(S.IDLE) == set(BayState)
    for s in BayState:
        assert S.IDLE in reachable(s), s


def test_an_event_without_a_row_is_refused_and_changes_nothing(caplog):
    caplog.set_level(logging.INFO, logger="bay")
    absent = [(s, e) for s in BayState for e in BayEvent if (s, e) not in TABLE]
    assert len(absent) == len(BayState) * len(BayEvent) - len(TABLE)
    for state, event in absent:
        r = Rig()
        r.bc.machine.state = state
        before = snapshot(r)
        assert not r.bc.machine.handle(event), (state, event)
        assert snapshot(r) == before, (state, event)
    assert not [rec for rec in caplog.records if rec.name == "bay"]


# --- go's refusals --------------------------------------------------------------------------
def to_state(r: Rig, state: BayState, bay: int = 1) -> None:
    r.bc.bay = bay
    r.bc.machine.state = state


REFUSALS = [
    ("disarmed", dict(armed=False), None, 1, TEMP, "Go to bay denied: not flying"),
    ("armed on the ground", dict(landed=True), None, 1, TEMP, "Go to bay denied: not flying"),
    ("no home", dict(home=False), None, 1, TEMP, "Go to bay denied: not flying"),
    ("NaN", {}, None, math.nan, RESULT_DENIED, "Go to bay denied: nan is no bay number"),
    ("infinite", {}, None, math.inf, RESULT_DENIED, "Go to bay denied: inf is no bay number"),
    ("negative", {}, None, -1.0, RESULT_DENIED, "Go to bay denied: -1 is no bay number"),
    ("fractional", {}, None, 1.5, RESULT_DENIED, "Go to bay denied: 1.5 is no bay number"),
    ("NaN while going", {}, S.APPROACH, math.nan, RESULT_DENIED, "Go to bay denied: nan is no bay number"),
    ("another bay while asking", {}, S.REQUEST, 2, TEMP, "Go to bay denied: request already"),
    ("another bay approaching", {}, S.APPROACH, 2, TEMP, "Go to bay denied: approach already"),
    ("another bay aligning", {}, S.ALIGN, 3, TEMP, "Go to bay denied: align already"),
    ("another bay descending", {}, S.DESCEND, 2, TEMP, "Go to bay denied: descend already"),
    ("another bay latching", {}, S.LATCH, 2, TEMP, "Go to bay denied: latch already"),
    ("in a bay", {}, S.IN_BAY, 1, TEMP, "Go to bay denied: in bay already"),
    ("in a bay, any bay", {}, S.IN_BAY, 0, TEMP, "Go to bay denied: in bay already"),
    ("leaving a bay", {}, S.RELEASE, 1, TEMP, "Go to bay denied: release already"),
]


@pytest.mark.parametrize("rig, state, bay, result, reason", [c[1:] for c in REFUSALS], ids=[c[0] for c in REFUSALS])
def test_a_refused_go_says_why_and_changes_nothing(rig, state, bay, result, reason):
    r = Rig(**rig)
    if state is not None:
        to_state(r, state)
    before = snapshot(r)
    answer = r.go(bay)
    assert (answer.result, answer.reason) == (result, reason)
    assert snapshot(r) == before


@pytest.mark.parametrize("dock_state", [mav.SS_DOCK_STATE_APPROACH, mav.SS_DOCK_STATE_DOCKED, mav.SS_DOCK_STATE_WAIT_PARTNER])
def test_go_while_docking_with_a_partner_is_refused(dock_state):
    r = Rig()
    r.bus.dock_status.publish(replace(IDLE_DOCK, state=dock_state, partner=2))
    before = snapshot(r)
    answer = r.go(1)
    assert (answer.result, answer.reason) == (TEMP, "Go to bay denied: docking with a partner")
    assert snapshot(r) == before


def test_a_repeated_go_while_going_is_accepted_and_changes_nothing():
    r = Rig()
    assert r.go(2).ok
    assert r.bc.state is S.REQUEST and r.sent == [(r.now, BAY_REQUEST, (0.0, 2.0))]
    for bay in (2, 0, 2.0):  # the ground station resending, or asking for any bay
        before = snapshot(r)
        assert r.go(bay) == Answer(RESULT_ACCEPTED)
        assert snapshot(r) == before
    assert r.go(1).result == TEMP
    r.bc.bay_status(bay_status_msg(bay=2))
    assert r.bc.state is S.APPROACH
    for bay in (2, 0):
        before = snapshot(r)
        assert r.go(bay).ok and snapshot(r) == before


def test_a_go_for_any_bay_asked_again_while_asking_is_accepted():
    r = Rig()
    assert r.go(0).ok
    before = snapshot(r)
    assert r.go(0).ok and snapshot(r) == before
    assert r.go(3).result == TEMP  # the request is for any bay; a particular one is another request


# --- the request to the Home-base -------------------------------------------------------------
def test_the_request_is_sent_at_once_then_every_interval_until_it_gives_up():
    r = Rig()
    t0 = r.now
    assert r.go(0).ok
    assert r.sent == [(t0, BAY_REQUEST, (0.0, 0.0))]  # at once, before any step
    assert r.texts == [(INFO, "Go to bay: asking the Home-base for a bay")]
    states = []
    r.advance(GIVE_UP_US + 2 * EVERY_US, each=lambda: states.append((r.now, r.bc.state)))
    sent = r.sent_of(BAY_REQUEST)
    assert sent == [t0 + k * EVERY_US for k in range(len(sent))]
    assert len(sent) >= REQUEST_GIVE_UP_S / REQUEST_EVERY_S and sent[-1] - t0 <= GIVE_UP_US
    assert all(s is S.REQUEST for t, s in states if t - t0 <= GIVE_UP_US)
    assert r.bc.state is S.IDLE and r.bc.requests == {}
    gave_up = next(t for t, s in states if s is S.IDLE)
    assert GIVE_UP_US < gave_up - t0 <= GIVE_UP_US + EVERY_US
    assert r.texts[-1] == (WARNING, f"Bay: the Home-base does not answer command {BAY_REQUEST}")
    r.advance(2 * SECOND)
    assert r.sent_of(BAY_REQUEST) == sent  # nothing more


def test_a_request_for_a_given_bay_carries_it():
    r = Rig()
    assert r.go(3).ok
    assert r.sent == [(r.now, BAY_REQUEST, (0.0, 3.0))]
    assert r.texts == [(INFO, "Go to bay: asking the Home-base for bay 3")]


@pytest.mark.parametrize("result", [RESULT_DENIED, TEMP, RESULT_FAILED, RESULT_UNSUPPORTED])
def test_a_refused_request_goes_back_to_idle(result):
    r = Rig()
    assert r.go(0).ok
    r.advance(EVERY_US + UPDATE_US)
    r.bc.homebase_answered(BAY_REQUEST, RESULT_IN_PROGRESS)  # not an answer yet
    assert r.bc.state is S.REQUEST
    r.bc.homebase_answered(CHARGE, RESULT_ACCEPTED)  # an answer to nothing it asked
    assert r.bc.state is S.REQUEST and not r.bc.charging_asked
    r.bc.homebase_answered(BAY_REQUEST, result)
    assert r.bc.state is S.IDLE and r.bc.requests == {}
    assert r.texts[-1] == (WARNING, "Go to bay: the Home-base refused (see its reason)")
    count = len(r.sent)
    r.advance(2 * SECOND)
    assert len(r.sent) == count  # not asked again
    r.bc.bay_status(bay_status_msg())  # a late assignment changes nothing
    assert r.bc.state is S.IDLE and r.commander.intended is NavState.POSCTL


def test_an_accepted_request_is_asked_again_until_the_bay_status_assigns_the_bay():
    r = Rig()
    t0 = r.now
    assert r.go(0).ok
    r.advance(100_000)
    r.bc.homebase_answered(BAY_REQUEST, RESULT_ACCEPTED)
    assert r.bc.state is S.REQUEST
    r.advance(2 * SECOND)
    assert r.sent_of(BAY_REQUEST) == [t0 + k * EVERY_US for k in range(5)]  # still asking
    # SS_BAY_STATUS that are not this Cobot's assignment change nothing
    for msg in (bay_status_msg(cobot=2), bay_status_msg(state=mav.SS_BAY_STATE_FREE, cobot=0),
                bay_status_msg(state=mav.SS_BAY_STATE_OCCUPIED), bay_status_msg(state=mav.SS_BAY_STATE_CHARGING)):
        before = snapshot(r)
        r.bc.bay_status(msg)
        assert snapshot(r) == before
    lat, lon, alt = -14.499991, -39.999987, 0.03
    r.bc.bay_status(bay_status_msg(bay=1, lat=lat, lon=lon, alt=alt, heading_deg=45.0))
    assert r.bc.state is S.APPROACH and r.bc.bay == 1
    p = r.bc.plate
    assert (p.bay, p.lat, p.lon, p.alt) == (1, pytest.approx(lat, abs=1e-7), pytest.approx(lon, abs=1e-7),
                                            pytest.approx(alt, abs=1e-3))
    assert p.heading == pytest.approx(math.radians(45.0))
    assert r.commander.intended is NavState.AUTO_LOITER
    assert r.texts[-1] == (INFO, "Go to bay: bay 1 assigned, approaching")
    assert r.bc.requests == {}
    count = len(r.sent)
    r.advance(REQUEST_GIVE_UP_S * 2 * SECOND)
    assert len(r.sent) == count and r.bc.state is S.APPROACH  # no more requests, and it does not give up
    r.bc.bay_status(bay_status_msg(bay=2))  # a second assignment after the first changes nothing
    assert r.bc.bay == 1 and r.commander.intended is NavState.AUTO_LOITER


def test_an_accepted_request_without_its_bay_status_still_gives_up():
    r = Rig()
    assert r.go(0).ok
    r.bc.homebase_answered(BAY_REQUEST, RESULT_ACCEPTED)
    r.advance(GIVE_UP_US + 2 * EVERY_US)
    assert r.bc.state is S.IDLE
    assert r.texts[-1] == (WARNING, f"Bay: the Home-base does not answer command {BAY_REQUEST}")


def test_a_bay_status_for_another_bay_than_the_one_asked_for_is_ignored():
    r = Rig()
    assert r.go(2).ok
    before = snapshot(r)
    r.bc.bay_status(bay_status_msg(bay=1))
    assert snapshot(r) == before
    r.bc.bay_status(bay_status_msg(bay=2))
    assert r.bc.state is S.APPROACH and r.bc.plate.bay == 2


def test_leave_outside_a_bay_is_not_the_bay_modules_and_flying_in_one_is_refused():
    r = Rig()
    for state in (S.IDLE, S.REQUEST, S.APPROACH, S.DESCEND, S.LATCH):
        to_state(r, state)
        assert r.bc.leave(r.now) is None  # the docking module's undock
    to_state(r, S.IN_BAY)
    before = snapshot(r)
    answer = r.bc.leave(r.now)
    assert (answer.result, answer.reason) == (TEMP, "Undock denied: flying, land first")
    assert snapshot(r) == before
    r.bus.land_detected.publish(True)  # armed, landed on the plate
    assert r.bc.leave(r.now).ok and r.bc.state is S.RELEASE
    before = snapshot(r)
    assert r.bc.leave(r.now).ok and snapshot(r) == before  # repeated


# --- in a bay -------------------------------------------------------------------------------
def latched_on(bay: int) -> DockSense:
    return DockSense(0.0005, 0.004, 0.01, 0.0, bay_partner(bay), True, PEM_COUNT)


def found_in_bay(armed: bool = False) -> Rig:
    """A Cobot whose flight software (re)starts latched on bay 1's plate."""
    r = Rig(armed=armed, landed=True)
    r.dock = latched_on(1)
    r.advance(UPDATE_US)
    assert r.bc.state is S.IN_BAY and r.bc.bay == 1
    return r


def test_a_cobot_found_latched_on_a_plate_is_in_that_bay_and_asks_to_charge_until_answered():
    r = found_in_bay()
    assert r.texts == [(INFO, "In bay 1: latched")] and r.sent == []
    r.advance(UPDATE_US)
    t0 = r.now
    assert r.sent == [(t0, CHARGE, (1.0, 1.0))]  # disarmed already: at its first update in the bay
    r.advance(EVERY_US * 2)
    assert r.sent_of(CHARGE) == [t0, t0 + EVERY_US, t0 + 2 * EVERY_US]
    r.bc.homebase_answered(CHARGE, RESULT_ACCEPTED)
    assert r.bc.charging_asked
    r.advance(10 * SECOND)
    assert len(r.sent_of(CHARGE)) == 3 and r.bc.state is S.IN_BAY and not r.bus.bay_magnets.latest
    assert not r.sent_of(HANDOVER)  # nothing to hand over


def test_in_a_bay_the_charge_waits_for_the_disarm():
    r = found_in_bay(armed=True)
    assert r.commander.intended is NavState.AUTO_LAND  # latched while armed: it lands on the plate
    r.advance(2 * SECOND)
    assert r.sent == []
    r.bus.vehicle_status.publish(VehicleStatus(False, NavState.AUTO_LAND, False, False, False, True))
    r.advance(UPDATE_US)
    assert r.sent == [(r.now, CHARGE, (1.0, 1.0))]


def test_a_held_sample_is_handed_over_in_the_bay_and_the_sampler_told_when_taken():
    r = found_in_bay()
    taken = []
    sample = (7, mav.SS_GROUND_WATER_ICE, 28.996, -14.4999, -39.9986, -0.41)
    r.bc.sample_to_hand = lambda: sample if not taken else None
    r.bc.handed_over = taken.append
    r.advance(UPDATE_US)
    assert r.sent[-1] == (r.now, HANDOVER, (1.0, 7.0, float(mav.SS_GROUND_WATER_ICE), 28.996, -14.4999, -39.9986, -0.41))
    r.bc.homebase_answered(HANDOVER, TEMP)  # refused: not taken, asked again ASK_AGAIN_S later
    assert taken == []
    r.advance(int(bay_control.ASK_AGAIN_S * SECOND))
    r.bc.homebase_answered(HANDOVER, RESULT_ACCEPTED)
    assert taken == [7]
    count = len(r.sent_of(HANDOVER))
    r.advance(2 * SECOND)
    assert len(r.sent_of(HANDOVER)) == count


def test_a_refused_charge_is_not_asked_again_sooner_than_the_request_interval():
    """Found by this test: a refusal ends the request, and the next update (20 ms later) asks
    again, each refusal a STATUSTEXT: 50 commands and 50 STATUSTEXTs a second while the Home-base
    refuses (bay_control.py, `_in_bay` re-asks whenever no request is in flight)."""
    r = found_in_bay()
    refusals = 0

    def refuse():
        nonlocal refusals
        if CHARGE in r.bc.requests:
            r.bc.homebase_answered(CHARGE, TEMP)
            refusals += 1
    r.advance(SECOND, each=refuse)
    sent = r.sent_of(CHARGE)
    assert all(b - a >= EVERY_US for a, b in zip(sent, sent[1:])), f"{len(sent)} CHARGE in 1 s: {sent[:5]}..."
    assert len([t for _, t in r.texts if t == "Bay 1: charge refused"]) <= 1 + SECOND // EVERY_US


def test_leaving_powers_the_magnets_until_the_plate_is_out_of_reach():
    r = found_in_bay()
    r.bc.homebase_answered(CHARGE, RESULT_ACCEPTED)
    assert r.bc.leave(r.now).ok and r.bc.state is S.RELEASE
    assert r.texts[-1] == (INFO, "Leaving bay 1: magnets released")
    r.dock = replace(r.dock, latched=0, joint_force=math.nan)  # the dock opened; still on the plate
    r.advance(10 * SECOND)
    assert r.bc.state is S.RELEASE and r.bus.bay_magnets.latest  # powered as long as the plate is in reach
    r.dock = None  # took off: no face in reach
    r.advance(SECOND - UPDATE_US)
    assert r.bc.state is S.RELEASE
    r.advance(2 * UPDATE_US)
    assert r.bc.state is S.IDLE and not r.bus.bay_magnets.latest
    assert r.texts[-1] == (INFO, "Left bay 1")


def test_the_magnets_are_not_held_powered_past_the_release_timeout():
    r = found_in_bay()
    assert r.bc.leave(r.now).ok
    r.dock = replace(r.dock, latched=0, joint_force=math.nan)
    r.advance(round(bay_control.RELEASE_TIMEOUT_S * SECOND) - SECOND)
    assert r.bc.state is S.RELEASE and r.bus.bay_magnets.latest
    r.advance(2 * SECOND)
    assert r.bc.state is S.IDLE and not r.bus.bay_magnets.latest


def test_a_dock_that_opens_in_the_bay_goes_idle_and_says_so():
    r = found_in_bay()
    r.dock = replace(r.dock, latched=0)
    r.advance(UPDATE_US)
    assert r.bc.state is S.IDLE and r.texts[-1] == (WARNING, "Bay 1: the dock opened")
    assert r.bc.requests == {}
    count = len(r.sent)
    r.advance(2 * SECOND)
    assert len(r.sent) == count  # the charge request went with it


# --- a landing on a real plate, closed loop ---------------------------------------------------
class BayLoop(ClosedLoop):
    """ClosedLoop with the Home-base in the world (its lander and 4 bays at 1.6 m, as the
    simulator's defaults) and the docking model stepped with the Cobot and the bays' plates, as
    sim_bridge/bridge.py steps it. The Home-base is faked: what the bay module sends it is kept,
    a bay request is answered ACCEPTED with the SS_BAY_STATUS the Home-base would send (bay 1,
    its place computed as fsw/homebase/station.py computes it), the rest as `answers` says (a
    command absent from it is never answered)."""

    BAYS, RADIUS = 4, 1.6

    def __init__(self, **kw):
        super().__init__(**kw)
        half_height = Airframe.from_params(self.sim_params).size[2] / 2
        self.bays = build_homebase(self.world, self.scene.terrain, self.BAYS, self.RADIUS, half_height)
        self.plates = {bay.partner_id: bay.plate for bay in self.bays}
        self.docking = self.scene.docking
        self.sent: list[tuple[int, int, tuple[float, ...]]] = []  # (time, command, params)
        self._inbox: list[int] = []
        self.answers: dict[int, int] = {}
        self.assigned = False
        self.fsw.bays.send_command = self._to_homebase

    def _to_homebase(self, command: int, params: tuple[float, ...]) -> None:
        self.sent.append((self.time_usec, command, tuple(params)))
        self._inbox.append(command)  # answered after the step, as over a radio

    def sent_of(self, command: int) -> list[tuple[int, tuple[float, ...]]]:
        return [(t, p) for t, c, p in self.sent if c == command]

    def bay_place(self, bay: int) -> tuple[float, float, float, float]:
        """lat, lon, alt of the plate's top and its axis (deg), as the Home-base's Station has them."""
        site = bay_sites(self.BAYS, self.RADIUS)[bay - 1]
        lat, lon, alt = SOTRA_PATERA.to_global(site.north, site.east, PLATE_HEIGHT_M)
        return lat, lon, alt, math.degrees(site.bearing) % 360.0

    def _homebase(self) -> None:
        inbox, self._inbox = self._inbox, []
        for command in inbox:
            if command == BAY_REQUEST and not self.assigned:  # the first request: bay 1
                self.assigned = True
                lat, lon, alt, heading = self.bay_place(1)
                self.fsw.bays.homebase_answered(BAY_REQUEST, RESULT_ACCEPTED)
                self.fsw.bays.bay_status(bay_status_msg(1, 1, mav.SS_BAY_STATE_ASSIGNED, lat, lon, alt, heading))
            elif command in self.answers:
                self.fsw.bays.homebase_answered(command, self.answers[command])

    def advance_world(self) -> None:
        """The docking model with the bays' plates among the faces, as the simulator steps it, then
        the fake Home-base's answers."""
        self.docking.step({1: self.vehicle, **self.plates})
        self.world.step()
        self._homebase()


@pytest.fixture
def bay_loop(caplog):
    caplog.set_level(logging.INFO, logger="bay")
    loop = BayLoop()
    loop.run(2.0)
    yield loop
    loop.close()


def bay_states(caplog) -> list[BayState]:
    return [BayState[rec.getMessage().split(" -> ")[1].split(" on ")[0]] for rec in caplog.records if rec.name == "bay"]


def take_off(loop) -> None:
    cmd = loop.fsw.commander
    assert cmd.request_mode(NavState.AUTO_TAKEOFF).ok and cmd.request_arm(loop.time_usec).ok
    assert loop.run(20.0, until=lambda: cmd.nav_state is NavState.AUTO_LOITER)


def where(loop) -> str:
    """For a failure's message: the module's state, the body's place and what its face reads."""
    d = loop.vehicle.dock
    face = None if d is None else (d.partner, d.latched, d.contact, round(d.gap, 4), round(d.lateral, 4))
    pos = tuple(round(x, 3) for x in loop.vehicle.state[0])
    return f"t={loop.time_usec * 1e-6:.2f} s {loop.fsw.bays.state} at {pos} face {face} texts {loop.messages[-4:]}"


def fly_into_bay_1(loop, caplog) -> None:
    fsw = loop.fsw
    take_off(loop)
    assert fsw.bays.go(0, fsw.now).ok
    in_bay = loop.run(60.0, until=lambda: fsw.bays.state is S.IN_BAY and not fsw.commander.armed)
    assert in_bay, where(loop)
    states = bay_states(caplog)
    assert states[:4] == [S.REQUEST, S.APPROACH, S.ALIGN, S.DESCEND], states
    assert states[-1] is S.IN_BAY and set(states[4:-1]) <= {S.LATCH}, states  # no retry, no abort
    assert not [t for _, t in loop.messages if "retrying" in t or "aborted" in t]


def test_the_world_and_the_homebase_share_the_origin_and_the_plates_place(bay_loop):
    loop = bay_loop
    p = loop.sim_params
    assert loop.vehicle.origin == SOTRA_PATERA
    assert GeoOrigin(p["SIM_ORIGIN_LAT"], p["SIM_ORIGIN_LON"], p["SIM_ORIGIN_ALT"]) == SOTRA_PATERA  # the bridge's
    assert (int(p["SIM_HB_BAYS"]), p["SIM_HB_BAY_R"]) == (loop.BAYS, loop.RADIUS)
    station = Station(ParamStore(HB_PARAMS), lambda sev, text: None)  # the Home-base's own declaration
    for bay in loop.bays:
        pose = station.bays.status(bay.pose.bay).pose
        lat, lon, alt, heading = loop.bay_place(bay.pose.bay)
        assert (pose.lat, pose.lon, pose.alt, pose.heading) == pytest.approx((lat, lon, alt, heading))
        north, east, up = SOTRA_PATERA.to_local(lat, lon, alt)  # where the world has the plate's top
        assert (east, north, up) == pytest.approx((bay.pose.east, bay.pose.north, bay.pose.top), abs=1e-6)
        assert bay.partner_id == bay_partner(bay.pose.bay)
    e, n, _ = loop.vehicle.state[0]
    assert 2.0 < math.dist((e, n), (loop.bays[0].pose.east, loop.bays[0].pose.north)) < 6.0  # a few metres off


def test_a_flying_cobot_lands_latches_and_disarms_on_a_bays_plate_then_asks_to_charge(bay_loop, caplog):
    loop, fsw = bay_loop, bay_loop.fsw
    fly_into_bay_1(loop, caplog)
    plate, pose = bay_partner(1), loop.bays[0].pose
    assert list(loop.docking.joints) == [(1, plate)]  # the sim's dock: the Cobot joined to bay 1's plate
    face = loop.vehicle.dock
    assert (face.partner, face.latched) == (plate, PEM_COUNT)
    assert fsw.bus.sensors.latest.dock.partner == plate and fsw.bus.sensors.latest.dock.latched == 12  # what the FSW read
    e, n, up = loop.vehicle.state[0]
    assert math.dist((e, n), (pose.east, pose.north)) < 0.03 and up == pytest.approx(pose.top + 0.1, abs=0.01)
    assert face.angle < math.radians(5.0)  # shell's axis along the plate's, either way
    assert fsw.bays.bay == 1 and not fsw.magnets_powered()
    assert (INFO, "In bay 1: latched") in loop.messages and (INFO, "Go to bay: bay 1 assigned, approaching") in loop.messages
    assert [p for _, p in loop.sent_of(BAY_REQUEST)] == [(0.0, 0.0)]  # answered at once: asked once
    # disarmed on the plate: it asks the Home-base to charge it, again until answered
    loop.run(1.2)
    charge = loop.sent_of(CHARGE)
    assert len(charge) == 3 and all(p == (1.0, 1.0) for _, p in charge), charge
    assert [b - a for (a, _), (b, _) in zip(charge, charge[1:])] == [EVERY_US, EVERY_US]
    assert not loop.sent_of(HANDOVER)  # no sample aboard
    loop.answers[CHARGE] = RESULT_ACCEPTED
    loop.run(0.6)
    assert fsw.bays.charging_asked
    count = len(loop.sent_of(CHARGE))
    loop.run(2.0)
    assert len(loop.sent_of(CHARGE)) == count and fsw.bays.state is S.IN_BAY  # answered: no more
    assert list(loop.docking.joints) == [(1, plate)]
    # UNDOCK: the magnets powered release the dock
    assert fsw.bays.leave(fsw.now).ok and fsw.bays.state is S.RELEASE
    assert (INFO, "Leaving bay 1: magnets released") in loop.messages
    loop.run(0.1)
    assert fsw.magnets_powered() and loop.vehicle.pem_powered
    assert loop.docking.joints == {}
    assert loop.vehicle.dock is None or loop.vehicle.dock.latched == 0
    loop.run(1.0)
    assert loop.docking.joints == {} and fsw.bays.state is S.RELEASE  # still on the plate, not latching again
    # and it takes off and leaves the bay
    take_off(loop)
    assert loop.run(10.0, until=lambda: fsw.bays.state is S.IDLE), where(loop)
    assert (INFO, "Left bay 1") in loop.messages and not fsw.magnets_powered()
    assert loop.vehicle.state[0][2] > pose.top + 1.0 and loop.docking.joints == {}


def test_a_sample_taken_on_the_pad_is_handed_over_in_the_bay(bay_loop, caplog):
    loop, fsw = bay_loop, bay_loop.fsw
    e, n, _ = loop.vehicle.state[0]
    kind = loop.scene.ground.kind_at(e, n)
    assert fsw.sampler.command(1, fsw.now).ok
    site = fsw.state.latest
    assert loop.run(40.0, until=lambda: fsw.sampler.sampler.state is SamplerState.HOLDING)
    number, ground, sealed_s, lat, lon, alt = fsw.sampler.held()
    assert (number, ground, lat, lon, alt) == (1, kind, site.lat, site.lon, site.alt)
    fly_into_bay_1(loop, caplog)
    assert fsw.sampler.footing() is Footing.BAY
    loop.run(1.2)
    handover = loop.sent_of(HANDOVER)
    assert len(handover) == 3, handover  # resent until answered
    assert handover[0][1] == (1.0, 1.0, float(kind), sealed_s, lat, lon, alt)
    loop.answers[HANDOVER] = RESULT_ACCEPTED
    loop.run(0.6)
    assert fsw.sampler.sampler.state is SamplerState.STOWED
    assert fsw.sampler.sampler.sample.state is SampleState.HANDED_OVER
    assert (INFO, "Sample 100001 handed over") in loop.messages
    count = len(loop.sent_of(HANDOVER))
    loop.run(2.0)
    assert len(loop.sent_of(HANDOVER)) == count and fsw.sampler.held() is None


def test_a_mode_change_on_the_way_aborts_and_clears_the_setpoint(bay_loop, caplog):
    loop, fsw = bay_loop, bay_loop.fsw
    take_off(loop)
    assert fsw.bays.go(1, fsw.now).ok
    assert loop.run(5.0, until=lambda: fsw.bays.state is S.APPROACH)
    loop.run(1.0)
    assert fsw.bus.dock_setpoint.latest is not None
    assert fsw.commander.request_mode(NavState.AUTO_LAND).ok
    assert loop.run(0.5, until=lambda: fsw.bays.state is S.IDLE)
    assert (WARNING, "Go to bay aborted: mode changed") in loop.messages
    assert fsw.bus.dock_setpoint.latest is None and fsw.bays.plate is None
    assert bay_states(caplog) == [S.REQUEST, S.APPROACH, S.IDLE]



class Transitions(logging.Handler):
    """The bay module's transitions, each with where the body was (the simulator's truth)."""

    def __init__(self, loop):
        super().__init__(logging.INFO)
        self.loop = loop
        self.seen: list[tuple[BayState, tuple[float, float, float]]] = []

    def emit(self, record):
        target = record.getMessage().split(" -> ")[1].split(" on ")[0]
        self.seen.append((BayState[target], self.loop.vehicle.state[0]))


@pytest.fixture(scope="module")
def failed_latch():
    """A landing on bay 1 whose magnets never hold (FAILURE_UNIT_SS_DOCK_LATCH off: powered), flown
    until the bay module gives up, then 10 s more."""
    loop = BayLoop(fsw_overrides={"SYS_FAILURE_EN": 1})
    logger = logging.getLogger("bay")
    handler, level = Transitions(loop), logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        fsw = loop.fsw
        loop.run(2.0)
        take_off(loop)
        assert fsw.injector.command(mav.FAILURE_UNIT_SS_DOCK_LATCH, mav.FAILURE_TYPE_OFF, 0).ok
        assert fsw.bays.go(0, fsw.now).ok
        joints = []
        gave_up = loop.run(150.0, until=lambda: joints.append(bool(loop.docking.joints)) or fsw.bays.state is S.IDLE)
        assert gave_up, where(loop)
        aborted_at = loop.vehicle.state[0]
        loop.run(10.0)
        yield loop, handler.seen, any(joints), aborted_at
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
        loop.close()


def test_a_latch_that_never_comes_is_retried_from_above_the_plate_then_aborted(failed_latch):
    loop, seen, ever_latched, _ = failed_latch
    retries = int(loop.fsw_params["SS_DOCK_RETRIES"])
    attempt = [S.ALIGN, S.DESCEND, S.LATCH]
    assert [s for s, _ in seen] == [S.REQUEST, S.APPROACH] + attempt * (retries + 1) + [S.IDLE]
    texts = [t for _, t in loop.messages]
    assert [t for t in texts if t.startswith("Bay 1:") or "aborted" in t] == \
        [f"Bay 1: the magnets did not latch, retrying ({n} left)" for n in range(retries - 1, -1, -1)] + \
        ["Go to bay aborted: the magnets did not latch, no retries left"]
    top = loop.bays[0].pose.top
    above = top + loop.fsw_params["SS_DOCK_FACE_H"] + loop.fsw_params["SS_DOCK_APP_H"]
    descents = [pos for s, pos in seen if s is S.DESCEND]
    assert len(descents) == retries + 1
    assert all(abs(pos[2] - above) < 0.3 for pos in descents), descents  # each attempt from above the plate
    assert all(pos[2] < top + 0.15 for s, pos in seen if s is S.LATCH)  # in contact
    assert not ever_latched and loop.docking.joints == {}
    fsw = loop.fsw
    assert fsw.bus.dock_setpoint.latest is None and fsw.bays.plate is None
    assert fsw.commander.nav_state is NavState.AUTO_LOITER and fsw.commander.armed
    assert not loop.sent_of(CHARGE)


def test_after_an_aborted_landing_the_cobot_backs_off_the_plate_and_holds(failed_latch):
    """Found by this test: the bay module's abort from LATCH clears the setpoint at once, and
    AUTO_LOITER holds where that left the Cobot, pressed on the plate, armed, the land detector
    reading it in the air; the docking module backs off SS_DOCK_APP_H after a failed attempt
    (dock_control.py, `_retreat`), the bay module does not (bay_control.py, `_abort`)."""
    loop, _, _, aborted_at = failed_latch
    top = loop.bays[0].pose.top
    up = loop.vehicle.state[0][2] - top
    assert up > loop.fsw_params["SS_DOCK_APP_H"] / 2, (
        f"10 s after the abort (at {tuple(round(x, 3) for x in aborted_at)}) the body is {up:.3f} m above the plate's"
        f" top, armed {loop.fsw.commander.armed}, landed {loop.fsw.bus.land_detected.latest}")
