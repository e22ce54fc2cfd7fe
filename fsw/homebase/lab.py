"""The Home-base's sample lab: the samples handed over, their instrument runs under the power
budget, and the results for the run folder and for Earth.

A Cobot latched in a bay hands its sealed sample over (MAV_CMD_SS_SAMPLE_HANDOVER) with the
sample's record; ground control queues a held sample for PIXL, the chromatograph or both
(MAV_CMD_SS_LAB_RUN). Each instrument run asks the power manager (power.py) for its instrument's
power for its declared time and waits in its FIFO queue until it fits; PIXL is queued first, as
an X-ray fluorescence leaves the sample whole and a chromatograph's pyrolysis does not. A sample
is analysed once by each instrument. Its result is ready when every run queued for it has
ended, and carries every instrument that has analysed it: a later run on the same sample gives a
new, fuller result.

The instrument data are a declared model, NOT measured science: a base composition per ground
type (SS_GROUND), each value moved by up to SPREAD of itself by a SHA-256 of the site (its
ground and its lat/lon at the wire's 1e-7 degree), then normalised. So a site always gives the
same data and two sites differ. PIXL's elements are weight %, summing to 100 (a real X-ray
fluorescence cannot see H, C, N or O; the model reports them as the sample's bulk); the
chromatograph's compounds are mole fractions of the gas the sample gives off, summing to 1.

Pure: no I/O, no clock; time is passed in. `step` is called after every power step with that
step's `lab_done` and its end time: a run starts at the start of the power step that admits it
(the previous `step`'s time, or its queueing if later) and lasts exactly its duration, as
power.py carries a started run to its end.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, replace
from typing import Callable

from fsw.core.keys import MAX_BAYS, MAX_COBOT_ID
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_TEMPORARILY_REJECTED, Answer, mav
from fsw.core.params import ParamSpec, ParamStore, fparam
from fsw.homebase.command_args import whole
from fsw.homebase.power import HomebasePower

PARAMS: list[ParamSpec] = [
    fparam("SS_LAB_PIXL_T", 600.0, 1.0, 86_400.0, "s", "Home-base lab: a PIXL run's duration"),
    fparam("SS_LAB_GC_T", 1800.0, 1.0, 86_400.0, "s", "Home-base lab: a chromatograph run's duration"),
]

ID_PER_COBOT = 100_000  # as the Cobot's sampler numbers its samples: Cobot 3's first is 300001
SPREAD = 0.15  # the model's variation between sites, a share of each base value

GROUND_NAMES = {
    mav.SS_GROUND_PAD: "pad regolith",
    mav.SS_GROUND_THOLIN_SAND: "tholin sand",
    mav.SS_GROUND_WATER_ICE: "water ice",
    mav.SS_GROUND_HYDROCARBON_MUD: "hydrocarbon mud",
    mav.SS_GROUND_CRYOLAVA: "cryolava",
}

# Base compositions per ground (the declared model). PIXL, weight %: tholins are C/N polymers
# with H; the crust is water ice; the mud is wet with methane and ethane; cryolava is
# ammonia-water; the pad is compacted regolith, a mix with some silicate dust.
ELEMENTS: dict[int, dict[str, float]] = {
    mav.SS_GROUND_PAD: {"O": 40, "C": 25, "N": 10, "H": 8, "Si": 9, "Fe": 5, "S": 1.5, "Na": 1, "Cl": 0.5},
    mav.SS_GROUND_THOLIN_SAND: {"C": 55, "N": 30, "H": 7, "O": 5, "Si": 1.5, "Fe": 0.8, "S": 0.4, "Na": 0.2, "Cl": 0.1},
    mav.SS_GROUND_WATER_ICE: {"O": 83, "H": 10.5, "C": 3, "N": 1.5, "Si": 1, "Fe": 0.5, "S": 0.2, "Na": 0.2, "Cl": 0.1},
    mav.SS_GROUND_HYDROCARBON_MUD: {"C": 72, "H": 18, "O": 4, "N": 3, "Si": 1.5, "Fe": 0.8, "S": 0.4, "Na": 0.2,
                                    "Cl": 0.1},
    mav.SS_GROUND_CRYOLAVA: {"O": 60, "N": 20, "H": 12.5, "C": 4, "Si": 1.5, "Fe": 0.8, "S": 0.5, "Na": 0.5, "Cl": 0.2},
}
# The chromatograph, mole fraction of the gas given off.
COMPOUNDS: dict[int, dict[str, float]] = {
    mav.SS_GROUND_PAD: {"water": 0.25, "ammonia": 0.15, "methane": 0.15, "ethane": 0.12, "hydrogen cyanide": 0.12,
                        "acetonitrile": 0.08, "benzene": 0.07, "acetylene": 0.06},
    mav.SS_GROUND_THOLIN_SAND: {"hydrogen cyanide": 0.30, "acetonitrile": 0.20, "ethane": 0.12, "ammonia": 0.10,
                                "benzene": 0.08, "methane": 0.08, "acetylene": 0.07, "water": 0.05},
    mav.SS_GROUND_WATER_ICE: {"water": 0.90, "ammonia": 0.03, "methane": 0.03, "ethane": 0.02,
                              "hydrogen cyanide": 0.01, "acetonitrile": 0.005, "acetylene": 0.003, "benzene": 0.002},
    mav.SS_GROUND_HYDROCARBON_MUD: {"methane": 0.45, "ethane": 0.35, "benzene": 0.06, "acetylene": 0.04,
                                    "water": 0.04, "hydrogen cyanide": 0.03, "acetonitrile": 0.02, "ammonia": 0.01},
    mav.SS_GROUND_CRYOLAVA: {"water": 0.60, "ammonia": 0.30, "methane": 0.03, "ethane": 0.02,
                             "hydrogen cyanide": 0.02, "acetonitrile": 0.01, "acetylene": 0.01, "benzene": 0.01},
}


def _site_key(ground: int, lat: float, lon: float) -> str:
    return f"{ground}:{round(lat * 1e7)}:{round(lon * 1e7)}"  # the wire's degE7: -0.0 and 0.0 alike


def _variation(key: str) -> float:
    """A stable number in [-1, 1) for `key`: SHA-256, as Python's hash() is salted per process."""
    return int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "big") / 2**63 - 1.0


def _composition(base: dict[str, float], key: str, total: float, digits: int) -> dict[str, float]:
    """`base` moved by the site, normalised to `total`; the rounding's residue goes to the largest."""
    raw = {name: v * (1.0 + SPREAD * _variation(f"{key}:{name}")) for name, v in base.items()}
    scale = total / sum(raw.values())
    out = {name: round(v * scale, digits) for name, v in raw.items()}
    top = max(out, key=lambda name: out[name])
    out[top] = round(out[top] + total - sum(out.values()), digits)
    return out


def pixl_elements(ground: int, lat: float, lon: float) -> dict[str, float]:
    """PIXL's element abundances at a site, weight % summing to 100 (the declared model)."""
    return _composition(ELEMENTS[ground], f"pixl:{_site_key(ground, lat, lon)}", 100.0, 3)


def gc_compounds(ground: int, lat: float, lon: float) -> dict[str, float]:
    """The chromatograph's compounds at a site, mole fractions summing to 1 (the declared model)."""
    return _composition(COMPOUNDS[ground], f"gc:{_site_key(ground, lat, lon)}", 1.0, 6)


@dataclass(frozen=True)
class Instrument:
    bit: int  # in SS_LAB_INSTRUMENT
    key: str  # in run ids and results
    name: str
    power_param: str  # power.py's
    time_param: str
    unit: str
    measure: Callable[[int, float, float], dict[str, float]]


PIXL = Instrument(mav.SS_LAB_PIXL, "pixl", "PIXL", "SS_HB_P_PIXL", "SS_LAB_PIXL_T", "weight %", pixl_elements)
GC = Instrument(mav.SS_LAB_GC, "gc", "the chromatograph", "SS_HB_P_GC", "SS_LAB_GC_T",
                "mole fraction of the gas given off", gc_compounds)
INSTRUMENTS = (PIXL, GC)  # queue order
ALL = PIXL.bit | GC.bit


def run_id(sample: int, instrument: Instrument) -> str:
    """A run's id in the power manager's queue: stable, one per sample and instrument."""
    return f"{sample}-{instrument.key}"


@dataclass(frozen=True)
class SampleRecord:
    """A sample as the Cobot hands it over: who took it (its number on that Cobot), where (WGS-84
    degrees, m above the datum), on what ground (SS_GROUND), when it was sealed, through which bay
    it came. The lab sets received_s (sim time, s)."""
    cobot: int
    number: int
    lat: float
    lon: float
    alt: float
    ground: int
    taken_s: float
    bay: int
    received_s: float | None = None

    @property
    def id(self) -> int:
        return self.cobot * ID_PER_COBOT + self.number


@dataclass(frozen=True)
class Analysis:
    """One instrument's run on a sample and what it found."""
    instrument: Instrument
    start_s: float
    end_s: float
    values: dict[str, float]


@dataclass(frozen=True)
class LabResult:
    record: SampleRecord
    analyses: tuple[Analysis, ...]  # in INSTRUMENTS order

    def to_json(self) -> bytes:
        """The result as a stable document: keys sorted, the same bytes for the same result."""
        doc = {
            "sample": {**asdict(self.record), "id": self.record.id, "ground_name": GROUND_NAMES[self.record.ground]},
            "model": "declared model (fsw/homebase/lab.py), not measured science",
            "instruments": {a.instrument.key: {"start_s": a.start_s, "end_s": a.end_s, "unit": a.instrument.unit,
                                               "values": a.values} for a in self.analyses},
        }
        return (json.dumps(doc, sort_keys=True, indent=2) + "\n").encode()


@dataclass(frozen=True)
class LabStatus:
    """For SS_HOMEBASE_STATUS."""
    samples_held: int
    runs_queued: int  # waiting for their power
    runs_running: int


@dataclass
class _Run:
    sample: int
    instrument: Instrument
    duration_s: float
    queued_s: float
    start_s: float | None = None


class Lab:
    """The samples held, the runs in the power manager's queue and the analyses done."""

    def __init__(self, params: ParamStore, power: HomebasePower):
        missing = [n for i in INSTRUMENTS for n in (i.power_param, i.time_param) if n not in params]
        if missing:
            raise ValueError(f"the lab needs the parameters {', '.join(missing)}")
        self.params = params
        self.power = power
        self.samples: dict[int, SampleRecord] = {}
        self._runs: dict[str, _Run] = {}  # queued or running, by run id
        self._analyses: dict[int, dict[Instrument, Analysis]] = {}
        self._last_s = -math.inf  # the previous step's time: the start of the power step now ending

    def receive(self, record: SampleRecord, now_s: float) -> Answer:
        """MAV_CMD_SS_SAMPLE_HANDOVER: hold a sample. A repeat is accepted and changes nothing."""
        rec, bad = _checked(record)
        if rec is None:
            return Answer(RESULT_DENIED, f"Handover denied: {bad}")
        held = self.samples.get(rec.id)
        if held is None:
            self.samples[rec.id] = replace(rec, received_s=float(now_s))
        elif replace(held, received_s=None) != rec:
            return Answer(RESULT_DENIED, f"Handover denied: sample {rec.id} is held with another record")
        return Answer(RESULT_ACCEPTED)

    def queue(self, cobot: float, number: float, instruments: float, now_s: float) -> Answer:
        """MAV_CMD_SS_LAB_RUN: queue a held sample for the instruments of the mask (0: both)."""
        sid, bad = _sample_id(cobot, number)
        mask = whole(instruments)
        if not bad and (mask is None or not 0 <= mask <= ALL):
            bad = f"instruments {instruments!r} is no mask of PIXL {PIXL.bit}, GC {GC.bit}"
        if bad:
            return Answer(RESULT_DENIED, f"Lab run denied: {bad}")
        if sid not in self.samples:
            return Answer(RESULT_DENIED, f"Lab run denied: no sample {sid} in the lab")
        wanted = [i for i in INSTRUMENTS if (mask or ALL) & i.bit]
        for i in wanted:
            if run_id(sid, i) in self._runs:
                return Answer(RESULT_TEMPORARILY_REJECTED, f"Lab run denied: sample {sid} is queued for {i.name}")
            if i in self._analyses.get(sid, {}):
                return Answer(RESULT_DENIED, f"Lab run denied: {i.name} has analysed sample {sid}")
        runs = {run_id(sid, i): _Run(sid, i, float(self.params[i.time_param]), float(now_s)) for i in wanted}
        asked: list[str] = []
        try:
            for rid, run in runs.items():
                self.power.request_lab(rid, float(self.params[run.instrument.power_param]), run.duration_s)
                asked.append(rid)
        except ValueError as e:  # it would never fit, or asks for no power: withdraw the others
            for rid in asked:
                self.power.release_lab(rid)
            return Answer(RESULT_DENIED, f"Lab run denied: {e}")
        self._runs.update(runs)
        return Answer(RESULT_ACCEPTED)

    def step(self, lab_done: tuple[str, ...], now_s: float) -> list[LabResult]:
        """After a power step ending at `now_s`: note the runs it started, turn the ones that
        ended (its `lab_done`) into analyses; the results of the samples with no run left."""
        running = {e.rid for e in self.power.lab if e.running}
        ended: set[int] = set()
        for rid, run in list(self._runs.items()):
            if run.start_s is None and (rid in running or rid in lab_done):
                run.start_s = max(run.queued_s, self._last_s)
            if run.start_s is not None and rid in lab_done:
                del self._runs[rid]
                rec = self.samples[run.sample]
                self._analyses.setdefault(run.sample, {})[run.instrument] = Analysis(
                    run.instrument, run.start_s, run.start_s + run.duration_s,
                    run.instrument.measure(rec.ground, rec.lat, rec.lon))
                ended.add(run.sample)
        self._last_s = float(now_s)
        pending = {run.sample for run in self._runs.values()}
        return [self._result(sid) for sid in sorted(ended - pending)]

    def _result(self, sid: int) -> LabResult:
        done = self._analyses[sid]
        return LabResult(self.samples[sid], tuple(done[i] for i in INSTRUMENTS if i in done))

    def status(self) -> LabStatus:
        started = sum(run.start_s is not None for run in self._runs.values())
        return LabStatus(len(self.samples), len(self._runs) - started, started)


def _sample_id(cobot: float, number: float) -> tuple[int, str]:
    """The id of a sample named by its Cobot and its number there, or why there is none."""
    who, n = whole(cobot), whole(number)
    if who is None or not 1 <= who <= MAX_COBOT_ID:
        return 0, f"Cobot {cobot!r} is no system id 1..{MAX_COBOT_ID}"
    if n is None or not 1 <= n < ID_PER_COBOT:
        return 0, f"sample number {number!r} is not 1..{ID_PER_COBOT - 1}"
    return who * ID_PER_COBOT + n, ""


def _checked(r: SampleRecord) -> tuple[SampleRecord | None, str]:
    """The record with its numbers as integers, or why it is no sample's."""
    _, bad = _sample_id(r.cobot, r.number)
    ground, bay = whole(r.ground), whole(r.bay)
    if bad:
        return None, bad
    if ground not in GROUND_NAMES:
        return None, f"ground {r.ground!r} is no ground a sample is taken from"
    if bay is None or not 1 <= bay <= MAX_BAYS:
        return None, f"bay {r.bay!r} is not 1..{MAX_BAYS}"
    site = (float(r.lat), float(r.lon), float(r.alt))
    if not all(math.isfinite(v) for v in site) or not (-90.0 <= site[0] <= 90.0 and -180.0 <= site[1] <= 180.0):
        return None, f"site {site} is no place in the world"
    if not (math.isfinite(r.taken_s) and r.taken_s >= 0.0):
        return None, f"sealed at {r.taken_s!r} s, no simulation time"
    return SampleRecord(int(r.cobot), int(r.number), *site, ground, float(r.taken_s), bay), ""
