"""The Home-base as a MAVLink system (`fsw.homebase.station`): where its bays are, a bay's whole story
driven by the simulator's SS_BAY_SENSE (through real bytes) and the commands, the grants the
chargers get at each step, every refusal with its reason and nothing changed, a sample handed over
and analysed over stepped simulated time, and the books and the auxiliary battery it reports."""

import dataclasses
import json
import math

import pytest

from fsw.core.bay_layout import PLATE_HEIGHT_M
from fsw.core.geo import SOTRA_PATERA, GeoOrigin
from fsw.core.keys import HOMEBASE_SYSID, SIM_SYSID
from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_DENIED, RESULT_TEMPORARILY_REJECTED, RESULT_UNSUPPORTED, Codec, DatagramParser, mav,
)
from fsw.core.params import ParamStore
from fsw.homebase.bays import BayState
from fsw.homebase.station import ALL_PARAMS, BUS_VOLTAGE_V, Station

S = 1_000_000  # microseconds per second
COBOT = 3
GCS = 255
TEMP = RESULT_TEMPORARILY_REJECTED
THOLIN = mav.SS_GROUND_THOLIN_SAND
SITE = (-14.4999, -39.9998, 1.5)  # where the sample was taken: degrees, m
FAST_LAB = {"SS_LAB_PIXL_T": 5.0, "SS_LAB_GC_T": 12.0}


class Rig:
    """A Station on its parameters; the simulator's bay sensor and ground control as real codecs."""

    def __init__(self, **values):
        self.params = ParamStore(ALL_PARAMS)
        for name, value in values.items():
            self.params.set(name, value)
        self.texts: list[tuple[int, str]] = []
        self.station = Station(self.params, lambda severity, text: self.texts.append((severity, text)))
        self.sim = Codec(SIM_SYSID, 0)
        self.own = Codec(HOMEBASE_SYSID, mav.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.parser = DatagramParser()
        self.now = 0
        self.results = []
        assert self.station.step(self.now) == []  # the first step only starts the clock

    # --- inputs ---------------------------------------------------------------------------------
    def sense(self, bay, cobot=0, wanted=0.0, full=False, power=None, current=0.0, energy=0.0):
        """One SS_BAY_SENSE as the simulator sends it (an empty bay's contacts open: NaN volts)."""
        voltage = 12.3 if cobot else math.nan
        power = min(wanted, 50.0) if power is None else power
        frame = self.sim.encode(self.sim.mav.ss_bay_sense_encode(self.now, voltage, current, power, wanted, energy,
                                                                 bay, cobot, int(full)))
        [msg] = self.parser.parse(frame)
        self.station.on_bay_sense(msg)

    def command(self, command, *params, source=COBOT):
        padded = tuple(float(p) for p in params) + (0.0,) * (7 - len(params))
        return self.station.command(command, padded, source, self.now)

    def step(self, dt_s=1.0):
        self.now += round(dt_s * S)
        results = self.station.step(self.now)
        self.results += results
        return results

    # --- outputs, through the wire ----------------------------------------------------------------
    def wire(self, msg):
        [decoded] = self.parser.parse(self.own.encode(msg))
        return decoded

    def bay_status(self, bay):
        return self.wire(self.station.bay_status(self.own.mav, bay, self.now))

    def homebase_status(self):
        return self.wire(self.station.homebase_status(self.own.mav, self.now))

    def battery_status(self):
        return self.wire(self.station.battery_status(self.own.mav))

    def grants(self):
        return dict(self.station.grants())

    def state(self):
        """Everything a command could change."""
        s = self.station
        return ([(b.state, b.cobot) for b in s.bays.bays], dict(s.power.asks), list(s.power.lab),
                dict(s.lab.samples), {k: (v.sample, v.instrument, v.start_s) for k, v in s.lab._runs.items()},
                {k: dict(v) for k, v in s.lab._analyses.items()})

    def budget_w(self):
        """What the bays can get at most: the supply less the fixed loads, and the battery at its limit."""
        p = self.station.power
        return p.supply_w(p.t_s) - p.fixed_w + p.pmax_w

    # --- routes -----------------------------------------------------------------------------------
    def latched(self, bay=1, cobot=COBOT, wanted=60.0):
        answer, got = self.command(mav.MAV_CMD_SS_BAY_REQUEST, 0, bay, source=cobot)
        assert answer.ok and got == bay
        self.sense(bay, cobot, wanted)
        assert self.station.bays.status(bay).state is BayState.OCCUPIED

    def charging(self, bay=1, cobot=COBOT, wanted=60.0):
        self.latched(bay, cobot, wanted)
        assert self.command(mav.MAV_CMD_SS_CHARGE, bay, 1)[0].ok
        assert self.station.bays.status(bay).state is BayState.CHARGING

    def handover(self, bay=1, number=1, ground=THOLIN, taken=40.0, site=SITE, source=COBOT):
        return self.command(mav.MAV_CMD_SS_SAMPLE_HANDOVER, bay, number, ground, taken, *site, source=source)


@pytest.fixture
def rig():
    return Rig()


# --- where the bays are ---------------------------------------------------------------------------
def test_the_defaults_are_the_simulators_lander_and_bays(sim_params):
    p = ParamStore(ALL_PARAMS)
    assert (p["SS_HB_LAT"], p["SS_HB_LON"], p["SS_HB_ALT"]) == (SOTRA_PATERA.lat_deg, SOTRA_PATERA.lon_deg,
                                                                   SOTRA_PATERA.alt_m)
    assert p["SS_HB_BAYS"] == sim_params["SIM_HB_BAYS"] and p["SS_HB_BAY_R"] == sim_params["SIM_HB_BAY_R"]


@pytest.mark.parametrize("lat, lon, alt", [(-14.5, -40.0, 0.0), (10.25, 120.5, -50.0), (-60.0, -179.9, 800.0)])
def test_bay_1_stands_1_6_m_north_east_of_the_lander_on_its_plate(lat, lon, alt):
    r = Rig(SS_HB_LAT=lat, SS_HB_LON=lon, SS_HB_ALT=alt)
    lander = GeoOrigin(lat, lon, alt)
    pose = r.station.bays.status(1).pose
    north, east, up = lander.to_local(pose.lat, pose.lon, pose.alt)
    assert north == pytest.approx(1.6 / math.sqrt(2), abs=1e-6)
    assert east == pytest.approx(1.6 / math.sqrt(2), abs=1e-6)
    assert up == pytest.approx(PLATE_HEIGHT_M, abs=1e-9)
    assert pose.heading == pytest.approx(45.0)
    status = r.bay_status(1)  # and on the wire, in degE7 and mm
    assert (status.lat, status.lon, status.alt) == (round(pose.lat * 1e7), round(pose.lon * 1e7),
                                                    round(pose.alt * 1000))
    assert status.heading == 4500 and status.bay == 1


def test_the_bays_stand_evenly_round_at_their_radius_their_axes_radial():
    r = Rig(SS_HB_BAYS=3, SS_HB_BAY_R=2.5, SS_HB_LAT=20.0, SS_HB_LON=30.0)
    lander = GeoOrigin(20.0, 30.0, 0.0)
    assert r.station.bays.count == 3 and len(r.station.grants()) == 3 and r.homebase_status().bays == 3
    for bay, bearing in zip((1, 2, 3), (45.0, 165.0, 285.0)):
        pose = r.station.bays.status(bay).pose
        north, east, _ = lander.to_local(pose.lat, pose.lon, pose.alt)
        assert math.hypot(north, east) == pytest.approx(2.5, abs=1e-6)
        assert math.degrees(math.atan2(east, north)) % 360.0 == pytest.approx(bearing, abs=1e-6)
        assert pose.heading == pytest.approx(bearing)
        assert r.bay_status(bay).heading == round(bearing * 100)


# --- a bay's story --------------------------------------------------------------------------------
def test_a_bay_from_its_request_to_its_cobot_leaving(rig):
    r = rig
    answer, bay = r.command(mav.MAV_CMD_SS_BAY_REQUEST, COBOT, 0)
    assert answer.result == RESULT_ACCEPTED and bay == 1
    status = r.bay_status(1)
    assert status.state == mav.SS_BAY_STATE_ASSIGNED and status.cobot == COBOT
    assert r.homebase_status().bays_free == 3
    r.step()
    assert r.grants() == {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}

    # the sensor: Cobot 3 latched. Its charger would take 60 W, but the bay is not charging
    r.sense(1, COBOT, wanted=60.0)
    assert r.bay_status(1).state == mav.SS_BAY_STATE_OCCUPIED and r.bay_status(1).cobot == COBOT
    assert r.texts[-1] == (mav.MAV_SEVERITY_INFO, "Bay 1: Cobot 3 latched")
    r.step()
    assert r.grants() == {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}

    # the charge: the charger gets what it wants, the others nothing
    assert r.command(mav.MAV_CMD_SS_CHARGE, 1, 1)[0].result == RESULT_ACCEPTED
    assert r.bay_status(1).state == mav.SS_BAY_STATE_CHARGING
    r.step()
    assert r.grants() == {1: pytest.approx(60.0), 2: 0.0, 3: 0.0, 4: 0.0}
    r.sense(1, COBOT, wanted=80.0, power=79.0, current=5.5, energy=1234.0)  # CC/CV: the ask follows the charger
    r.step()
    assert r.grants()[1] == pytest.approx(80.0)
    status = r.bay_status(1)
    assert status.granted == pytest.approx(80.0) and status.power == pytest.approx(79.0)
    assert status.current == pytest.approx(5.5) and status.energy == pytest.approx(1234.0)
    assert r.homebase_status().charging == pytest.approx(80.0)

    # a charger wanting more than there is gets the budget: the supply's spare and the battery's limit
    r.sense(1, COBOT, wanted=5000.0)
    r.step()
    assert r.grants() == {1: pytest.approx(r.budget_w(), rel=1e-6), 2: 0.0, 3: 0.0, 4: 0.0}
    assert r.grants()[1] < 5000.0
    assert r.homebase_status().battery == pytest.approx(-r.station.power.pmax_w, rel=1e-6)

    # full: the bay is FULL, its charger still fed what it wants (it carries the Cobot's loads)
    r.sense(1, COBOT, wanted=12.0, full=True)
    assert r.bay_status(1).state == mav.SS_BAY_STATE_FULL
    assert r.texts[-1] == (mav.MAV_SEVERITY_INFO, "Bay 1: Cobot 3 charged full")
    r.step()
    assert r.grants() == {1: pytest.approx(12.0), 2: 0.0, 3: 0.0, 4: 0.0}

    # the Cobot leaves: FREE, nothing granted, nothing asked
    r.sense(1, 0)
    status = r.bay_status(1)
    assert status.state == mav.SS_BAY_STATE_FREE and status.cobot == 0
    assert r.texts[-1] == (mav.MAV_SEVERITY_INFO, "Bay 1: Cobot 3 left")
    r.step()
    assert r.grants() == {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}
    assert r.station.power.asks == {}
    assert r.bay_status(1).granted == 0.0 and r.bay_status(1).power == 0.0
    assert r.homebase_status().bays_free == 4


def test_leaving_while_charging_ends_the_charge_and_its_grant(rig):
    rig.charging()
    rig.step()
    assert rig.grants()[1] == pytest.approx(60.0)
    rig.sense(1, 0)
    assert rig.texts[-1] == (mav.MAV_SEVERITY_INFO, "Bay 1: Cobot 3 left, its charge ended")
    rig.step()
    assert rig.grants()[1] == 0.0 and rig.station.power.asks == {}


def test_stopping_a_charge_ends_its_grant_and_a_top_up_brings_it_back(rig):
    rig.charging()
    rig.step()
    assert rig.command(mav.MAV_CMD_SS_CHARGE, 1, 0)[0].ok
    assert rig.bay_status(1).state == mav.SS_BAY_STATE_OCCUPIED
    rig.step()
    assert rig.grants()[1] == 0.0
    rig.sense(1, COBOT, wanted=30.0, full=True)  # full while not charging: nothing to end
    assert rig.bay_status(1).state == mav.SS_BAY_STATE_OCCUPIED
    assert rig.command(mav.MAV_CMD_SS_CHARGE, 1, 1)[0].ok
    rig.sense(1, COBOT, wanted=30.0, full=True)
    assert rig.bay_status(1).state == mav.SS_BAY_STATE_FULL
    assert rig.command(mav.MAV_CMD_SS_CHARGE, 1, 1)[0].ok  # a top-up of a FULL bay
    assert rig.bay_status(1).state == mav.SS_BAY_STATE_CHARGING
    rig.step()
    assert rig.grants()[1] == pytest.approx(30.0)


def test_two_charging_bays_are_granted_in_request_order_within_the_budget(rig):
    rig.charging(bay=2, cobot=4, wanted=1000.0)
    rig.charging(bay=1, cobot=3, wanted=1000.0)
    rig.step()
    g = rig.grants()
    assert g[2] == pytest.approx(1000.0)  # asked first
    assert g[1] == pytest.approx(rig.budget_w() - 1000.0, rel=1e-6)
    assert g[3] == g[4] == 0.0


def test_a_chargers_unreadable_ask_is_no_ask(rig):
    rig.charging()
    rig.sense(1, COBOT, wanted=math.nan)
    rig.step()
    assert rig.grants()[1] == 0.0
    rig.sense(1, COBOT, wanted=-5.0)
    rig.step()
    assert rig.grants()[1] == 0.0
    assert rig.bay_status(1).state == mav.SS_BAY_STATE_CHARGING


@pytest.mark.parametrize("bay", [0, 5, 255])
def test_a_sense_of_no_bay_is_ignored(rig, bay):
    before = rig.state()
    rig.sense(bay, COBOT, wanted=60.0)
    assert rig.state() == before and rig.texts == []


def test_a_request_for_the_sender_or_for_a_named_cobot(rig):
    answer, bay = rig.command(mav.MAV_CMD_SS_BAY_REQUEST, 0, 0, source=7)  # 0: the sender
    assert answer.ok and bay == 1 and rig.station.bays.status(1).cobot == 7
    answer, bay = rig.command(mav.MAV_CMD_SS_BAY_REQUEST, 9, 3, source=GCS)  # ground control for Cobot 9
    assert answer.ok and bay == 3 and rig.station.bays.status(3).cobot == 9
    answer, bay = rig.command(mav.MAV_CMD_SS_BAY_REQUEST, 0, 0, source=7)  # asked again: the same bay
    assert answer.ok and bay == 1
    assert rig.command(mav.MAV_CMD_SS_BAY_RELEASE, 1)[0].ok
    assert rig.bay_status(1).state == mav.SS_BAY_STATE_FREE


def test_a_step_not_later_than_the_last_does_nothing(rig):
    rig.charging()
    rig.step()
    snap = rig.station.snapshot
    assert rig.station.step(rig.now) == [] and rig.station.step(rig.now - S) == []
    assert rig.station.snapshot is snap


# --- refusals: the reason in a STATUSTEXT, nothing changed -----------------------------------------
def refused(r, command, *params, source=COBOT, result, reason):
    before, texts = r.state(), len(r.texts)
    answer, bay = r.command(command, *params, source=source)
    assert answer.result == result and bay == 0
    assert reason in answer.reason
    assert r.texts[texts:] == [(mav.MAV_SEVERITY_WARNING, answer.reason)]
    assert r.state() == before
    return answer


@pytest.mark.parametrize("latched", [False, True], ids=["assigned", "latched"])
def test_a_bay_request_with_every_bay_taken_is_refused(rig, latched):
    for cobot in (1, 2, 3, 4):
        answer, bay = rig.command(mav.MAV_CMD_SS_BAY_REQUEST, 0, 0, source=cobot)
        assert answer.ok and bay == cobot
        if latched:
            rig.sense(bay, cobot)
    assert rig.homebase_status().bays_free == 0
    refused(rig, mav.MAV_CMD_SS_BAY_REQUEST, 0, 0, source=5, result=TEMP, reason="no free bay")
    refused(rig, mav.MAV_CMD_SS_BAY_REQUEST, 5, 2, source=GCS, result=TEMP, reason="bay 2 is held by Cobot 2")


def test_a_bay_request_for_no_bay_or_no_cobot_is_refused(rig):
    refused(rig, mav.MAV_CMD_SS_BAY_REQUEST, 0, 5, result=RESULT_DENIED, reason="no bay 5")
    refused(rig, mav.MAV_CMD_SS_BAY_REQUEST, 0, 1.5, result=RESULT_DENIED, reason="no bay number")
    refused(rig, mav.MAV_CMD_SS_BAY_REQUEST, 0, 0, source=250, result=RESULT_DENIED, reason="no system id")


def test_a_charge_for_an_empty_bay_is_refused(rig):
    refused(rig, mav.MAV_CMD_SS_CHARGE, 2, 1, result=TEMP, reason="bay 2 is empty")
    assert rig.command(mav.MAV_CMD_SS_BAY_REQUEST, 0, 2)[0].ok
    refused(rig, mav.MAV_CMD_SS_CHARGE, 2, 1, result=TEMP, reason="assigned to Cobot 3, not latched")
    refused(rig, mav.MAV_CMD_SS_CHARGE, 7, 1, result=RESULT_DENIED, reason="no bay 7")
    rig.latched(bay=1, cobot=4)
    refused(rig, mav.MAV_CMD_SS_CHARGE, 1, 2, result=RESULT_DENIED, reason="neither 1")
    rig.step()
    assert rig.grants() == {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}


def test_releasing_a_bay_with_a_cobot_latched_is_refused(rig):
    rig.charging()
    refused(rig, mav.MAV_CMD_SS_BAY_RELEASE, 1, result=TEMP, reason="Cobot 3 is latched on bay 1")


def test_a_lab_run_for_a_sample_the_lab_does_not_hold_is_refused(rig):
    refused(rig, mav.MAV_CMD_SS_LAB_RUN, COBOT, 7, 0, result=RESULT_DENIED, reason="no sample 300007 in the lab")
    refused(rig, mav.MAV_CMD_SS_LAB_RUN, COBOT, 7, 4, result=RESULT_DENIED, reason="no mask")
    refused(rig, mav.MAV_CMD_SS_LAB_RUN, 0, 7, 0, result=RESULT_DENIED, reason="no system id")


def test_a_handover_from_a_cobot_not_latched_in_that_bay_is_refused(rig):
    rig.latched(bay=1, cobot=COBOT)
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, 1, 1, THOLIN, 40.0, *SITE, source=4, result=RESULT_DENIED,
            reason="Cobot 4 is not latched in bay 1")
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, 2, 1, THOLIN, 40.0, *SITE, result=RESULT_DENIED,
            reason="Cobot 3 is not latched in bay 2")
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, 9, 1, THOLIN, 40.0, *SITE, result=RESULT_DENIED, reason="no bay 9")
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, math.nan, 1, THOLIN, 40.0, *SITE, result=RESULT_DENIED,
            reason="no bay nan")
    assert rig.command(mav.MAV_CMD_SS_BAY_REQUEST, 0, 3, source=5)[0].ok  # assigned, not latched
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, 3, 1, THOLIN, 40.0, *SITE, source=5, result=RESULT_DENIED,
            reason="Cobot 5 is not latched in bay 3")


def test_a_handover_of_no_sample_is_refused_by_the_lab(rig):
    rig.latched()
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, 1, 1, mav.SS_GROUND_NONE, 40.0, *SITE, result=RESULT_DENIED,
            reason="no ground a sample is taken from")
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, 1, 0, THOLIN, 40.0, *SITE, result=RESULT_DENIED,
            reason="sample number")
    refused(rig, mav.MAV_CMD_SS_SAMPLE_HANDOVER, 1, 1, THOLIN, 40.0, 95.0, 0.0, 0.0, result=RESULT_DENIED,
            reason="no place in the world")


def test_an_unknown_command_is_unsupported_without_a_statustext(rig):
    rig.charging()
    before = rig.state()
    answer, bay = rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert answer.result == RESULT_UNSUPPORTED and bay == 0
    assert str(mav.MAV_CMD_COMPONENT_ARM_DISARM) in answer.reason
    assert rig.texts == [(mav.MAV_SEVERITY_INFO, "Bay 1: Cobot 3 latched")]  # the latch's only
    assert rig.state() == before


# --- the lab --------------------------------------------------------------------------------------
def test_a_sample_handed_over_is_analysed_by_both_instruments_and_its_results_come_back():
    r = Rig(**FAST_LAB)
    r.charging()
    r.step(10.0)
    answer, bay = r.handover(number=1, taken=40.0)
    assert answer.result == RESULT_ACCEPTED and bay == 0
    assert r.texts[-1] == (mav.MAV_SEVERITY_INFO, "Lab: sample 300001 received from bay 1")
    assert r.homebase_status().samples_held == 1
    assert r.handover(number=1, taken=40.0)[0].ok  # resent until answered: accepted again, held once
    assert r.homebase_status().samples_held == 1

    queued_at = r.now
    assert r.command(mav.MAV_CMD_SS_LAB_RUN, COBOT, 1, 0, source=GCS)[0].result == RESULT_ACCEPTED
    status = r.homebase_status()
    assert (status.lab_queued, status.lab_running) == (2, 0)
    refused(r, mav.MAV_CMD_SS_LAB_RUN, COBOT, 1, mav.SS_LAB_PIXL, source=GCS, result=TEMP, reason="is queued for PIXL")
    r.step()
    status = r.homebase_status()
    assert (status.lab_queued, status.lab_running) == (0, 2)
    assert status.lab == pytest.approx(25.0 + 170.0)  # PIXL and the chromatograph together
    assert r.grants()[1] == pytest.approx(60.0)  # the bay still charging beside them

    while not r.results:
        assert r.now < queued_at + 60 * S, "no lab result within a minute"
        r.step()
    assert r.now == queued_at + 12 * S  # when the longer run (the chromatograph's) ended
    [result] = r.results
    doc = json.loads(result.to_json())
    assert doc["sample"]["id"] == 300001
    assert (doc["sample"]["cobot"], doc["sample"]["number"], doc["sample"]["bay"]) == (COBOT, 1, 1)
    assert doc["sample"]["ground"] == THOLIN and doc["sample"]["ground_name"] == "tholin sand"
    assert (doc["sample"]["lat"], doc["sample"]["lon"], doc["sample"]["alt"]) == pytest.approx(SITE)
    assert doc["sample"]["taken_s"] == 40.0 and doc["sample"]["received_s"] == pytest.approx(10.0)
    assert set(doc["instruments"]) == {"pixl", "gc"}
    pixl, gc = doc["instruments"]["pixl"], doc["instruments"]["gc"]
    assert pixl["start_s"] == pytest.approx(queued_at / S) and pixl["end_s"] == pytest.approx(queued_at / S + 5.0)
    assert gc["start_s"] == pytest.approx(queued_at / S) and gc["end_s"] == pytest.approx(queued_at / S + 12.0)
    assert sum(pixl["values"].values()) == pytest.approx(100.0) and sum(gc["values"].values()) == pytest.approx(1.0)
    status = r.homebase_status()
    assert (status.lab_queued, status.lab_running, status.samples_held) == (0, 0, 1)
    assert status.lab == pytest.approx(170.0)  # the last step's: the chromatograph ran through it
    r.step(30.0)
    assert len(r.results) == 1  # once
    assert r.homebase_status().lab == 0.0
    refused(r, mav.MAV_CMD_SS_LAB_RUN, COBOT, 1, mav.SS_LAB_GC, source=GCS, result=RESULT_DENIED,
            reason="the chromatograph has analysed sample 300001")


def test_one_instrument_at_its_default_time():
    r = Rig(SS_LAB_GC_T=3.0)  # PIXL keeps its default 600 s
    r.latched()
    assert r.handover(number=2)[0].ok
    queued_at = r.now
    assert r.command(mav.MAV_CMD_SS_LAB_RUN, COBOT, 2, mav.SS_LAB_PIXL, source=GCS)[0].ok
    while not r.results:
        assert r.now < queued_at + 700 * S
        r.step(10.0)
    assert r.now == queued_at + 600 * S
    doc = json.loads(r.results[0].to_json())
    assert doc["sample"]["id"] == 300002 and set(doc["instruments"]) == {"pixl"}


# --- the books and the auxiliary battery ----------------------------------------------------------
def test_the_books_balance_over_thousands_of_steps_of_charging_and_lab_runs():
    r = Rig(SS_LAB_PIXL_T=60.0, SS_LAB_GC_T=120.0)
    r.charging(bay=1, cobot=3, wanted=5000.0)  # takes all it can: the battery gives its most
    r.charging(bay=3, cobot=4, wanted=40.0)
    for number in (1, 2, 3):
        assert r.handover(number=number, site=(SITE[0] + number * 1e-5, SITE[1], SITE[2]))[0].ok
    power = r.station.power
    energy0 = power.energy_j
    for k in range(3000):
        if k in (100, 700, 1500):
            assert r.command(mav.MAV_CMD_SS_LAB_RUN, COBOT, 1 + (k > 100) + (k > 700), 0, source=GCS)[0].ok
        if k == 2000:
            r.sense(1, 3, wanted=15.0, full=True)
        r.step(0.1)
        s = r.station.snapshot
        flows = s.fixed_w + s.lab_w + sum(s.charging_w) + s.battery_w + s.shunted_w
        assert flows == pytest.approx(s.supply_w, rel=1e-9, abs=1e-9), k  # every step, W
        assert 0.0 <= s.battery_soc <= 1.0
    status = r.homebase_status()
    supply_j = power.total.supply_j
    assert supply_j == pytest.approx(369.0 * 300.0, rel=1e-4)
    assert abs(power.total.imbalance_j()) < 1e-9 * supply_j
    assert abs(status.imbalance) < 1e-6 * supply_j
    t = power.total  # the battery's energy is what its flows put in and took out, less its losses
    assert power.energy_j - energy0 == pytest.approx(t.battery_in_j - t.battery_out_j - t.battery_loss_j,
                                                     rel=1e-9, abs=1e-6)
    assert status.battery_energy == pytest.approx(power.energy_j / 3600.0, rel=1e-6)
    assert len(r.results) == 3
    assert status.charging == pytest.approx(15.0 + 40.0)


def test_the_auxiliary_batterys_status_as_a_pack_discharging_then_charging():
    r = Rig()
    b = r.battery_status()
    assert b.battery_remaining == 100 and b.charge_state == mav.MAV_BATTERY_CHARGE_STATE_OK
    assert b.current_battery == 0 and b.voltages[0] == round(BUS_VOLTAGE_V * 1000)
    assert list(b.voltages[1:]) == [65535] * 9
    assert b.battery_function == mav.MAV_BATTERY_FUNCTION_ALL and b.type == mav.MAV_BATTERY_TYPE_LION
    assert b.temperature == 32767 and b.current_consumed == -1 and b.energy_consumed == -1

    r.charging(wanted=5000.0)  # the battery gives its most to the bay
    for _ in range(60):
        r.step(60.0)
    s = r.station.snapshot
    b = r.battery_status()
    assert s.battery_w < 0.0
    assert b.current_battery == round(-s.battery_w / BUS_VOLTAGE_V * 100) > 0  # discharging: positive, cA
    assert b.charge_state == mav.MAV_BATTERY_CHARGE_STATE_OK
    assert 0 <= b.battery_remaining < 100 and b.battery_remaining == round(s.battery_soc * 100)
    soc_low = s.battery_soc
    assert soc_low >= r.params["SS_HB_BAT_RSV"] - 1e-9  # the bays never draw it below its reserve

    r.sense(1, 0)  # the Cobot leaves: the surplus goes back into the battery
    r.step(60.0)
    s = r.station.snapshot
    b = r.battery_status()
    assert s.battery_w > 0.0 and s.battery_soc > soc_low
    assert b.charge_state == mav.MAV_BATTERY_CHARGE_STATE_CHARGING
    assert b.current_battery == round(-s.battery_w / BUS_VOLTAGE_V * 100) < 0
    assert b.battery_remaining == round(s.battery_soc * 100)


@pytest.mark.parametrize("battery_w, cA", [(0.28, -2), (-0.28, 1), (28.0, -100), (-28.0, 100), (1e6, -32768),
                                           (-1e6, 32767), (0.0, 0)])
def test_the_auxiliary_batterys_current_at_the_bus_voltage(battery_w, cA):
    """Positive discharging, in cA; -1 (BATTERY_STATUS's "not measured") is never sent; held in its field."""
    r = Rig()
    r.station.snapshot = dataclasses.replace(r.station.snapshot, battery_w=battery_w)
    b = r.battery_status()
    assert b.current_battery == cA
    assert b.charge_state == (mav.MAV_BATTERY_CHARGE_STATE_CHARGING if battery_w > 0 else mav.MAV_BATTERY_CHARGE_STATE_OK)
