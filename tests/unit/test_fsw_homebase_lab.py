"""The Home-base's lab on a real power manager over stepped simulated time: handing samples over,
queueing runs (and every refusal, nothing changed), runs waiting for their power, results when
a sample's runs have ended, and the declared instrument model (deterministic, per site)."""

import json
import math
from dataclasses import replace

import pytest

from fsw.core.mavlink import RESULT_DENIED, RESULT_TEMPORARILY_REJECTED, mav
from fsw.core.params import ParamStore
from fsw.homebase import power
from fsw.homebase.lab import (
    COMPOUNDS, ELEMENTS, GC, GROUND_NAMES, PARAMS, PIXL, SPREAD, Lab, LabStatus, SampleRecord, gc_compounds,
    pixl_elements, run_id,
)

DT = 10.0
THOLIN, ICE, MUD, CRYO, PAD = (mav.SS_GROUND_THOLIN_SAND, mav.SS_GROUND_WATER_ICE, mav.SS_GROUND_HYDROCARBON_MUD,
                               mav.SS_GROUND_CRYOLAVA, mav.SS_GROUND_PAD)
RECORD = SampleRecord(cobot=3, number=1, lat=-12.5, lon=45.25, alt=3.5, ground=THOLIN, taken_s=40.0, bay=2)
TEMP = RESULT_TEMPORARILY_REJECTED


class Rig:
    """A lab on a real HomebasePower with two bays, stepped DT at a time; its results collected."""

    def __init__(self, soc=1.0, **values):
        self.store = ParamStore(power.PARAMS + PARAMS)
        for name, value in values.items():
            self.store.set(name, value)
        self.power = power.HomebasePower(self.store, 2, soc)
        self.lab = Lab(self.store, self.power)
        self.results = []
        self.snaps = []

    @property
    def now(self) -> float:
        return self.power.t_s

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / DT)):
            snap = self.power.step(self.power.t_s, DT)
            self.snaps.append(snap)
            self.results += self.lab.step(snap.lab_done, snap.time_s)

    def hold(self, record=RECORD):
        assert self.lab.receive(record, self.now).ok

    def state(self):
        return (dict(self.lab.samples), dict(self.lab._runs), {k: dict(v) for k, v in self.lab._analyses.items()},
                list(self.power.lab), self.lab.status())


# --- receiving ------------------------------------------------------------------------------
def test_a_sample_handed_over_is_held_with_its_arrival_time():
    r = Rig()
    r.run(100.0)
    r.hold()
    assert r.lab.samples == {300001: replace(RECORD, received_s=100.0)}
    assert r.lab.status() == LabStatus(1, 0, 0)


def test_the_numbers_of_a_command_become_integers():
    r = Rig()
    floats = SampleRecord(3.0, 1.0, -12.5, 45.25, 3.5, float(THOLIN), 40.0, 2.0)
    assert r.lab.receive(floats, 0.0).ok
    held = r.lab.samples[300001]
    assert held == replace(RECORD, received_s=0.0)
    assert all(type(v) is int for v in (held.cobot, held.number, held.ground, held.bay, held.id))


def test_a_repeat_is_accepted_and_changes_nothing():
    r = Rig()
    r.hold()
    before = r.state()
    assert r.lab.receive(RECORD, 500.0).ok
    assert r.state() == before and r.lab.samples[300001].received_s == 0.0


def test_another_record_for_a_held_sample_is_refused():
    r = Rig()
    r.hold()
    before = r.state()
    answer = r.lab.receive(replace(RECORD, lat=0.0), 5.0)
    assert (answer.result, answer.reason) == (RESULT_DENIED, "Handover denied: sample 300001 is held with another record")
    assert r.state() == before


BAD_RECORDS = [
    ("cobot nan", dict(cobot=math.nan), "Cobot nan is no system id 1..199"),
    ("cobot 0", dict(cobot=0), "Cobot 0 is no system id 1..199"),
    ("cobot 200", dict(cobot=200), "Cobot 200 is no system id 1..199"),
    ("cobot 2.5", dict(cobot=2.5), "Cobot 2.5 is no system id 1..199"),
    ("number 0", dict(number=0), "sample number 0 is not 1..99999"),
    ("number 100000", dict(number=100_000), "sample number 100000 is not 1..99999"),
    ("number inf", dict(number=math.inf), "sample number inf is not 1..99999"),
    ("no ground", dict(ground=mav.SS_GROUND_NONE), "ground 0 is no ground a sample is taken from"),
    ("ground 6", dict(ground=6), "ground 6 is no ground a sample is taken from"),
    ("ground nan", dict(ground=math.nan), "ground nan is no ground a sample is taken from"),
    ("bay 0", dict(bay=0), "bay 0 is not 1..8"),
    ("bay 9", dict(bay=9), "bay 9 is not 1..8"),
    ("bay 1.5", dict(bay=1.5), "bay 1.5 is not 1..8"),
    ("lat nan", dict(lat=math.nan), "site (nan, 45.25, 3.5) is no place in the world"),
    ("lat 91", dict(lat=91.0), "site (91.0, 45.25, 3.5) is no place in the world"),
    ("lon -181", dict(lon=-181.0), "site (-12.5, -181.0, 3.5) is no place in the world"),
    ("alt inf", dict(alt=math.inf), "site (-12.5, 45.25, inf) is no place in the world"),
    ("taken nan", dict(taken_s=math.nan), "sealed at nan s, no simulation time"),
    ("taken before the start", dict(taken_s=-1.0), "sealed at -1.0 s, no simulation time"),
]


@pytest.mark.parametrize("fields, reason", [c[1:] for c in BAD_RECORDS], ids=[c[0] for c in BAD_RECORDS])
def test_a_record_that_is_no_samples_is_refused(fields, reason):
    r = Rig()
    answer = r.lab.receive(replace(RECORD, **fields), 0.0)
    assert (answer.result, answer.reason) == (RESULT_DENIED, f"Handover denied: {reason}")
    assert r.lab.samples == {}


# --- queueing -------------------------------------------------------------------------------
@pytest.mark.parametrize("mask, runs", [(0, [("300001-pixl", 25.0, 600.0), ("300001-gc", 170.0, 1800.0)]),
                                        (3, [("300001-pixl", 25.0, 600.0), ("300001-gc", 170.0, 1800.0)]),
                                        (1, [("300001-pixl", 25.0, 600.0)]), (2, [("300001-gc", 170.0, 1800.0)])])
def test_each_instrument_asks_for_its_power_for_its_time(mask, runs):
    r = Rig()
    r.hold()
    assert r.lab.queue(3.0, 1.0, float(mask), r.now).ok
    assert [(e.rid, e.watts, e.duration_s, e.running) for e in r.power.lab] == [(*run, False) for run in runs]
    assert r.lab.status() == LabStatus(1, len(runs), 0)


def test_the_durations_and_powers_follow_their_parameters():
    r = Rig(SS_LAB_PIXL_T=60.0, SS_LAB_GC_T=120.0, SS_HB_P_PIXL=30.0, SS_HB_P_GC=100.0)
    r.hold()
    assert r.lab.queue(3, 1, 0, 0.0).ok
    assert [(e.watts, e.duration_s) for e in r.power.lab] == [(30.0, 60.0), (100.0, 120.0)]
    assert run_id(300001, PIXL) == "300001-pixl" and run_id(300001, GC) == "300001-gc"


QUEUE_REFUSALS = [
    ("cobot nan", [], (math.nan, 1.0, 0.0), RESULT_DENIED, "Cobot nan is no system id 1..199"),
    ("cobot 0", [], (0.0, 1.0, 0.0), RESULT_DENIED, "Cobot 0.0 is no system id 1..199"),
    ("number 1.5", [], (3.0, 1.5, 0.0), RESULT_DENIED, "sample number 1.5 is not 1..99999"),
    ("number -inf", [], (3.0, -math.inf, 0.0), RESULT_DENIED, "sample number -inf is not 1..99999"),
    ("mask nan", [], (3.0, 1.0, math.nan), RESULT_DENIED, "instruments nan is no mask of PIXL 1, GC 2"),
    ("mask 4", [], (3.0, 1.0, 4.0), RESULT_DENIED, "instruments 4.0 is no mask of PIXL 1, GC 2"),
    ("mask -1", [], (3.0, 1.0, -1.0), RESULT_DENIED, "instruments -1.0 is no mask of PIXL 1, GC 2"),
    ("unknown sample", [], (3.0, 2.0, 0.0), RESULT_DENIED, "no sample 300002 in the lab"),
    ("another cobot's", [], (4.0, 1.0, 0.0), RESULT_DENIED, "no sample 400001 in the lab"),
    ("queued again", [0], (3.0, 1.0, 0.0), TEMP, "sample 300001 is queued for PIXL"),
    ("GC queued again", [0], (3.0, 1.0, 2.0), TEMP, "sample 300001 is queued for the chromatograph"),
    ("both with PIXL queued", [1], (3.0, 1.0, 0.0), TEMP, "sample 300001 is queued for PIXL"),
    ("PIXL analysed", [1, "run"], (3.0, 1.0, 1.0), RESULT_DENIED, "PIXL has analysed sample 300001"),
    ("both with PIXL analysed", [1, "run"], (3.0, 1.0, 0.0), RESULT_DENIED, "PIXL has analysed sample 300001"),
    ("both analysed", [0, "run"], (3.0, 1.0, 2.0), RESULT_DENIED, "the chromatograph has analysed sample 300001"),
]


@pytest.mark.parametrize("before, args, result, reason", [c[1:] for c in QUEUE_REFUSALS], ids=[c[0] for c in QUEUE_REFUSALS])
def test_a_refused_run_says_why_and_changes_nothing(before, args, result, reason):
    r = Rig()
    r.hold()
    for act in before:
        if act == "run":
            r.run(2000.0)
        else:
            assert r.lab.queue(3.0, 1.0, float(act), r.now).ok
    state = r.state()
    answer = r.lab.queue(*args, r.now)
    assert (answer.result, answer.reason) == (result, f"Lab run denied: {reason}")
    assert r.state() == state


def test_a_run_the_power_manager_refuses_withdraws_the_others():
    r = Rig(SS_HB_P_GC=1000.0, SS_LAB_GC_T=86_400.0)  # 1 kW for a day: more than the supply and a full battery
    r.hold()
    state = r.state()
    answer = r.lab.queue(3.0, 1.0, 0.0, r.now)
    assert answer.result == RESULT_DENIED
    assert answer.reason.startswith("Lab run denied: lab request '300001-gc': 1000 W for 86400 s is more than")
    assert r.state() == state and r.power.lab == []
    assert r.lab.queue(3.0, 1.0, 1.0, r.now).ok  # PIXL alone still can


def test_an_instrument_without_power_is_refused():
    r = Rig(SS_HB_P_PIXL=0.0)
    r.hold()
    state = r.state()
    answer = r.lab.queue(3.0, 1.0, 0.0, r.now)
    assert (answer.result, answer.reason) == (RESULT_DENIED, "Lab run denied: lab request '300001-pixl' asks for no power")
    assert r.state() == state


def test_the_lab_needs_the_instruments_parameters():
    store = ParamStore(power.PARAMS)
    with pytest.raises(ValueError, match="SS_LAB_PIXL_T, SS_LAB_GC_T"):
        Lab(store, power.HomebasePower(store, 1))


# --- runs over time -------------------------------------------------------------------------
def test_a_chromatograph_run_waits_for_its_power_and_the_result_comes_when_both_have_run():
    r = Rig(soc=0.0, SS_HB_MSRG_BOL=123.0)  # 123 W < 15 + 25 + 170 W, and the battery empty
    r.run(100.0)
    r.hold()
    assert r.lab.queue(3.0, 1.0, 0.0, r.now).ok
    queued_at = r.now
    r.run(DT)
    assert r.lab.status() == LabStatus(1, 1, 1)  # PIXL runs on the supply; GC waits for the battery
    assert [e.running for e in r.power.lab] == [True, False]
    r.run(600.0)
    assert r.snaps[-1].time_s == 710.0 and r.lab.status() == LabStatus(1, 1, 0) and r.results == []
    gc_on = None
    while r.lab.status().runs_queued:
        r.run(DT)
        assert r.results == []
        if gc_on is None and any(e.running for e in r.power.lab):
            gc_on = r.snaps[-1].time_s - DT  # the power step that admitted it started then
    assert gc_on > 1000.0 and r.lab.status() == LabStatus(1, 0, 1)
    r.run(1800.0 - 2 * DT)  # the step that admitted it was its first
    assert r.results == [] and r.lab.status() == LabStatus(1, 0, 1)
    r.run(DT)
    assert r.lab.status() == LabStatus(1, 0, 0) and r.power.lab == []
    [result] = r.results
    assert r.snaps[-1].lab_done == ("300001-gc",) and r.snaps[-1].time_s == gc_on + 1800.0
    pixl, gc = result.analyses
    assert (pixl.instrument, pixl.start_s, pixl.end_s) == (PIXL, queued_at, queued_at + 600.0)
    assert (gc.instrument, gc.start_s, gc.end_s) == (GC, gc_on, gc_on + 1800.0)
    assert result.record == replace(RECORD, received_s=100.0)
    assert pixl.values == pixl_elements(THOLIN, -12.5, 45.25) and gc.values == gc_compounds(THOLIN, -12.5, 45.25)


def test_a_later_run_gives_a_fuller_result():
    r = Rig()
    r.hold()
    r.lab.queue(3.0, 1.0, 1.0, r.now)
    r.run(600.0)
    [first] = r.results
    assert [a.instrument for a in first.analyses] == [PIXL] and first.analyses[0].end_s == 600.0
    assert r.lab.queue(3.0, 1.0, 2.0, r.now).ok
    r.run(1800.0)
    assert [[a.instrument for a in res.analyses] for res in r.results] == [[PIXL], [PIXL, GC]]
    assert r.results[1].analyses[0] == first.analyses[0]
    assert (r.results[1].analyses[1].start_s, r.results[1].analyses[1].end_s) == (600.0, 2400.0)


def test_a_run_queued_between_steps_starts_when_queued():
    r = Rig()
    r.hold()
    r.run(50.0)
    r.lab.queue(3.0, 1.0, 1.0, 53.5)
    r.run(600.0)
    [result] = r.results
    assert (result.analyses[0].start_s, result.analyses[0].end_s) == (53.5, 653.5)


def test_results_of_samples_ending_together_come_in_id_order():
    r = Rig()
    for cobot in (7, 3, 5):
        r.hold(replace(RECORD, cobot=cobot))
        assert r.lab.queue(cobot, 1, 1, r.now).ok
    assert r.lab.status() == LabStatus(3, 3, 0)
    r.run(600.0)
    assert [res.record.id for res in r.results] == [300001, 500001, 700001]


def test_runs_of_others_in_the_power_queue_are_not_the_labs():
    r = Rig()
    r.hold()
    r.power.request_lab("calibration", 10.0, 20.0)
    r.lab.queue(3.0, 1.0, 1.0, r.now)
    r.run(30.0)
    assert r.lab.status() == LabStatus(1, 0, 1) and r.results == []


# --- the result document --------------------------------------------------------------------
def finished(record=RECORD, mask=0) -> bytes:
    r = Rig()
    r.hold(record)
    r.lab.queue(record.cobot, record.number, mask, r.now)
    r.run(2400.0)
    [result] = r.results
    return result.to_json()


def test_the_document_is_sorted_and_complete():
    doc = finished()
    parsed = json.loads(doc)
    assert (json.dumps(parsed, sort_keys=True, indent=2) + "\n").encode() == doc
    assert parsed["sample"] == {"cobot": 3, "number": 1, "id": 300001, "lat": -12.5, "lon": 45.25, "alt": 3.5,
                                "ground": THOLIN, "ground_name": "tholin sand", "taken_s": 40.0, "bay": 2,
                                "received_s": 0.0}
    assert set(parsed["instruments"]) == {"pixl", "gc"}
    assert parsed["instruments"]["pixl"]["start_s"] == 0.0 and parsed["instruments"]["pixl"]["end_s"] == 600.0
    assert parsed["instruments"]["gc"]["unit"] == "mole fraction of the gas given off"
    assert "not measured" in parsed["model"]


def test_the_same_site_gives_the_same_document_and_another_site_other_data():
    assert finished() == finished()
    other = json.loads(finished(replace(RECORD, lat=-12.4999999)))["instruments"]
    same = json.loads(finished())["instruments"]
    assert other["pixl"]["values"] != same["pixl"]["values"] and other["gc"]["values"] != same["gc"]["values"]


# --- the declared model ---------------------------------------------------------------------
SITES = [(g, lat, lon) for g in GROUND_NAMES for lat, lon in ((-12.5, 45.25), (0.0, 0.0), (89.9, -179.9))]


@pytest.mark.parametrize("ground, lat, lon", SITES)
def test_pixl_sums_to_100_and_the_chromatograph_to_1(ground, lat, lon):
    elements, compounds = pixl_elements(ground, lat, lon), gc_compounds(ground, lat, lon)
    assert math.fsum(elements.values()) == pytest.approx(100.0, abs=1e-9)
    assert math.fsum(compounds.values()) == pytest.approx(1.0, abs=1e-12)
    assert set(elements) == set(ELEMENTS[ground]) and set(compounds) == set(COMPOUNDS[ground])
    assert all(v > 0.0 for v in (*elements.values(), *compounds.values()))


@pytest.mark.parametrize("ground, lat, lon", SITES)
def test_the_variation_is_small(ground, lat, lon):
    for got, base, total in ((pixl_elements(ground, lat, lon), ELEMENTS[ground], 100.0),
                             (gc_compounds(ground, lat, lon), COMPOUNDS[ground], 1.0)):
        share = total / sum(base.values())
        for name, value in got.items():
            expected = base[name] * share
            assert abs(value - expected) <= 2.5 * SPREAD * expected + 0.002 * total, (name, value, expected)


@pytest.mark.parametrize("ground, leaders, gas", [
    (THOLIN, {"C", "N"}, "hydrogen cyanide"), (ICE, {"O", "H"}, "water"), (MUD, {"C", "H"}, "methane"),
    (CRYO, {"O", "N"}, "water"), (PAD, {"O", "C"}, "water"),
])
def test_each_ground_reads_as_what_it_is(ground, leaders, gas):
    elements, compounds = pixl_elements(ground, 1.0, 2.0), gc_compounds(ground, 1.0, 2.0)
    assert set(sorted(elements, key=elements.get)[-2:]) == leaders
    assert max(compounds, key=compounds.get) == gas
    if ground == CRYO:
        assert compounds["ammonia"] > 0.2


def test_the_data_are_a_function_of_the_site_alone():
    assert pixl_elements(THOLIN, 0.0, 0.0) == pixl_elements(THOLIN, -0.0, 0.0)
    assert pixl_elements(THOLIN, 1.0, 2.0) == pixl_elements(THOLIN, 1.00000000001, 2.0)  # below the wire's 1e-7
    assert pixl_elements(THOLIN, 1.0, 2.0) != pixl_elements(THOLIN, 1.0, 2.0000001)
    assert gc_compounds(ICE, 1.0, 2.0) != gc_compounds(ICE, 2.0, 1.0)
    assert pixl_elements(PAD, 1.0, 2.0).keys() == pixl_elements(THOLIN, 1.0, 2.0).keys()


def test_the_grounds_are_the_dialects_sampled_ones():
    dialect = {k for k, v in mav.enums["SS_GROUND"].items() if not v.name.endswith(("NONE", "ENUM_END"))}
    assert set(GROUND_NAMES) == set(ELEMENTS) == set(COMPOUNDS) == dialect


def test_the_parameters_are_declared():
    store = ParamStore(PARAMS)
    assert (store["SS_LAB_PIXL_T"], store["SS_LAB_GC_T"]) == (600.0, 1800.0)
