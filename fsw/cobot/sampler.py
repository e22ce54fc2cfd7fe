"""The sampler: one transition table for the tube, the vacuum and the tip seal, on simulated time.

The report's tool: a tapered tube on a motor under the Cobot, a vacuum at its base drawing
particles in, a seal at the tip that stays closed except while the vacuum runs. A sample is
taken in four timed phases, each a state: DEPLOYING (the motor runs the tube out), SAMPLING
(vacuum on, tip seal open), SEALING (vacuum off, the seal closes and is checked), STOWING (the
motor brings the tube in). A sealed sample stowed is HOLDING until a bay takes it; the sampler is
then STOWED again, empty, as before its first sample (no HANDED_OVER state: the record says
where the sample went). The two faults are states the operator clears: JAMMED (the tube stopped
where it was, its motor cut) and SEAL_FAILED (the seal did not close: the sample is lost, the
tube still out). Clearing a fault stows the tube from where it is; a tube still jammed jams
again at the next step, as a real motor would stall again.

A sample needs the ground under the tube from deployment to seal: the start is refused unless
the Cobot is landed on the ground (not flying, not docked on a partner, where a base lies on its
back with the tube facing the sky, not in a bay), and leaving the ground in those phases aborts
the sample and stows the tube. Stowing goes on whatever the Cobot does.

Pure logic: time (simulation microseconds) and the Cobot's footing are passed in; every answer
is a MAV_RESULT with its reason, and a refusal changes nothing. Injected failures (a jammed
tube, a seal that does not close) take effect at the next step, as PX4's do at their apply-site.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable

from fsw.core.fsm import StateMachine
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_FAILED, RESULT_TEMPORARILY_REJECTED, mav, Answer
from fsw.core.params import ParamSpec, ParamStore, fparam


class SamplerState(Enum):
    STOWED = "stowed"  # tube in, empty: ready
    DEPLOYING = "deploying"  # motor: the tube running out to the ground
    SAMPLING = "sampling"  # vacuum on, tip seal open
    SEALING = "sealing"  # vacuum off, the tip seal closing and checked
    STOWING = "stowing"  # motor: the tube coming in (with a sealed sample, or empty)
    HOLDING = "holding"  # tube in, a sealed sample aboard
    JAMMED = "jammed"  # fault: the tube stopped where it was
    SEAL_FAILED = "seal failed"  # fault: the seal did not close, the sample lost, the tube out


class SamplerEvent(Enum):
    START = "start"
    DEPLOYED = "deployed"
    FILLED = "filled"  # the vacuum has run its time
    SEALED = "sealed"
    SEAL_LEAK = "seal leak"  # the seal check failed
    STOWED_FULL = "stowed full"
    STOWED_EMPTY = "stowed empty"
    HAND_OVER = "hand over"
    ABORT = "abort"
    JAM = "jam"
    CLEAR = "clear"


class Footing(Enum):
    """What the Cobot stands on, as the land detector, the docking and the bay tell it."""
    AIRBORNE = "airborne"
    GROUND = "ground"
    PARTNER = "docked on a partner"
    BAY = "in a bay"


class SamplerFailure(Enum):
    """The failures MAV_CMD_INJECT_FAILURE can inject into the sampler."""
    JAM = "jam"  # the tube stops where it is
    SEAL = "seal"  # the tip seal does not close


class SampleState(Enum):
    TAKING = "taking"
    SEALED = "sealed"
    HANDED_OVER = "handed over"
    ABORTED = "aborted"  # never sealed: commanded, left the ground, or jammed before the seal
    LOST = "lost"  # drawn in, but the seal did not close


S, E = SamplerState, SamplerEvent
RUNNING = (S.DEPLOYING, S.SAMPLING, S.SEALING)  # the phases that need the ground and can be aborted

TABLE: dict[tuple[SamplerState, SamplerEvent], SamplerState] = {
    (S.STOWED, E.START): S.DEPLOYING,
    (S.DEPLOYING, E.DEPLOYED): S.SAMPLING,
    (S.SAMPLING, E.FILLED): S.SEALING,
    (S.SEALING, E.SEALED): S.STOWING,
    (S.SEALING, E.SEAL_LEAK): S.SEAL_FAILED,
    (S.STOWING, E.STOWED_FULL): S.HOLDING,
    (S.STOWING, E.STOWED_EMPTY): S.STOWED,
    (S.HOLDING, E.HAND_OVER): S.STOWED,
    **{(s, E.ABORT): S.STOWING for s in RUNNING},
    (S.DEPLOYING, E.JAM): S.JAMMED,  # only a moving tube jams
    (S.STOWING, E.JAM): S.JAMMED,
    (S.JAMMED, E.CLEAR): S.STOWING,
    (S.SEAL_FAILED, E.CLEAR): S.STOWING,
}

MOVING = frozenset({S.DEPLOYING, S.STOWING})  # the tube's motor runs
POWERED = frozenset({*MOVING, S.SAMPLING, S.SEALING})  # motor, vacuum or seal drawing power
FAULTS = frozenset({S.JAMMED, S.SEAL_FAILED})
# The parameter timing each phase; the stow's is for the whole tube (a shorter way takes less).
PHASE_PARAM: dict[SamplerState, str] = {
    S.DEPLOYING: "SS_SMP_DEPLOY_T", S.SAMPLING: "SS_SMP_VAC_T", S.SEALING: "SS_SMP_SEAL_T", S.STOWING: "SS_SMP_STOW_T",
}

# The report gives the sampler's power (1 W) but no timings: these are assumptions.
PARAMS: list[ParamSpec] = [
    fparam("SS_SMP_DEPLOY_T", 4.0, 0.1, 60.0, "s", "Sampler: time for the motor to run the tube out to the ground"),
    fparam("SS_SMP_VAC_T", 20.0, 0.1, 600.0, "s", "Sampler: vacuum time with the tip seal open, drawing the sample in"),
    fparam("SS_SMP_SEAL_T", 2.0, 0.1, 60.0, "s", "Sampler: time for the tip seal to close and be checked"),
    fparam("SS_SMP_STOW_T", 4.0, 0.1, 60.0, "s", "Sampler: time for the motor to bring the whole tube in"),
    fparam("SS_SMP_POWER", 1.0, 0.0, 20.0, "W", "Sampler: draw while its motor, vacuum or seal runs (report: 1 W)"),
]

ID_PER_COBOT = 100_000  # a sample's id: its Cobot's system id times this, plus the Cobot's count


def sample_id(sysid: int, count: int) -> int:
    """Deterministic and unique across the swarm: Cobot 3's first sample is 300001."""
    return sysid * ID_PER_COBOT + count


@dataclass(frozen=True)
class Site:
    """Where a sample was taken: WGS-84 degrees and metres above the datum."""
    lat: float
    lon: float
    alt: float


@dataclass
class Sample:
    """The record that travels with a sample to the lab and to Earth."""
    id: int
    site: Site
    ground: str  # what the ground was
    started_us: int
    sealed_us: int | None = None
    state: SampleState = SampleState.TAKING
    reason: str = ""  # why it was aborted or lost


@dataclass(frozen=True)
class SamplerStatus:
    """A snapshot for the status message: progress is of the timed phase (0 in the other states),
    extension how far the tube is out (0 in, 1 fully out)."""
    state: SamplerState
    progress: float
    extension: float
    sample_id: int  # 0: none yet
    reason: str  # the last failure or abort ('' since the start, while none)


class Sampler:
    """One Cobot's sampler: its table, the tube's position, the last sample and injected failures."""

    def __init__(self, params: ParamStore, sysid: int, statustext: Callable[[int, str], None]):
        self.p = params
        self.sysid = sysid
        self.statustext = statustext
        self.machine: StateMachine[SamplerState, SamplerEvent] = StateMachine("sampler", TABLE, S.STOWED)
        self.entered_at = 0
        self.duration_us = 0  # of the current timed phase
        self.entry_extension = 0.0  # the tube's extension when the state was entered
        self.sample: Sample | None = None  # the one aboard, or the last attempt
        self.count = 0  # samples started
        self.reason = ""
        self.injected: set[SamplerFailure] = set()

    @property
    def state(self) -> SamplerState:
        return self.machine.state

    @property
    def power_w(self) -> float:
        return float(self.p["SS_SMP_POWER"]) if self.state in POWERED else 0.0

    def progress(self, now: int) -> float:
        """How much of the timed phase has run by `now` (0 in a state that is no timed phase)."""
        if self.state not in PHASE_PARAM:
            return 0.0
        if self.duration_us <= 0:
            return 1.0
        return min(1.0, (now - self.entered_at) / self.duration_us)

    def extension(self, now: int) -> float:
        """How far the tube is out at `now`: 0 in, 1 fully out (the motor runs at a constant speed)."""
        if self.state is S.DEPLOYING:
            return self.progress(now)  # a deployment always starts stowed
        if self.state is S.STOWING:
            return self.entry_extension * (1.0 - self.progress(now))
        return self.entry_extension

    def status(self, now: int) -> SamplerStatus:
        return SamplerStatus(self.state, self.progress(now), self.extension(now),
                             self.sample.id if self.sample else 0, self.reason)

    def handle(self, event: SamplerEvent, at: int) -> bool:
        """Apply an event at time `at`; False (nothing changes) when the table has no row for it."""
        extension = self.extension(at)
        before = self.state
        if not self.machine.handle(event):
            return False
        if self.state is not before:
            self.entered_at = at
            self.entry_extension = extension
            self.duration_us = self._duration_us(extension)
        return True

    def _duration_us(self, extension: float) -> int:
        name = PHASE_PARAM.get(self.state)
        if name is None:
            return 0
        share = extension if self.state is S.STOWING else 1.0
        return round(float(self.p[name]) * share * 1e6)

    # --- commands --------------------------------------------------------------------------
    def start(self, site: Site, ground: str, footing: Footing, now: int) -> Answer:
        """Take a sample here: `site` where, `ground` what the ground is."""
        bad = _bad_site(site) or ("" if ground.strip() else "ground type missing")
        if bad:
            return Answer(RESULT_DENIED, f"Sample denied: {bad}")
        if self.state is S.HOLDING:
            held = self.sample.id if self.sample else 0
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Sample denied: holding sample {held}, hand it over at a bay")
        if self.state in FAULTS:
            return Answer(RESULT_FAILED, f"Sample denied: {self.state.value}, clear the fault first")
        if self.state is not S.STOWED:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Sample denied: already {self.state.value}")
        if footing is not Footing.GROUND:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Sample denied: {footing.value}, land on the ground")
        self.count += 1
        self.sample = Sample(sample_id(self.sysid, self.count), site, ground.strip(), now)
        self.reason = ""
        self.handle(E.START, now)
        return Answer(RESULT_ACCEPTED)

    def abort(self, now: int) -> Answer:
        if self.state not in RUNNING:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Abort denied: not sampling ({self.state.value})")
        self._abort("commanded", now)
        return Answer(RESULT_ACCEPTED)

    def hand_over(self, footing: Footing, now: int) -> Answer:
        """A bay takes the sealed sample (its record stays here as the last sample)."""
        if self.state is not S.HOLDING or self.sample is None:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Hand-over denied: no sample aboard ({self.state.value})")
        if footing is not Footing.BAY:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Hand-over denied: not in a bay ({footing.value})")
        self.handle(E.HAND_OVER, now)
        self.sample.state = SampleState.HANDED_OVER
        self.statustext(mav.MAV_SEVERITY_INFO, f"Sample {self.sample.id} handed over")
        return Answer(RESULT_ACCEPTED)

    def clear_fault(self, now: int) -> Answer:
        """The operator's acknowledgement of a fault: stow the tube from where it is."""
        if self.state not in FAULTS:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Clear denied: no fault ({self.state.value})")
        self.handle(E.CLEAR, now)
        return Answer(RESULT_ACCEPTED)

    # --- failure injection (MAV_CMD_INJECT_FAILURE) -------------------------------------------
    def inject(self, failure: SamplerFailure) -> None:
        self.injected.add(failure)

    def clear_injected(self, failure: SamplerFailure) -> None:
        self.injected.discard(failure)

    # --- time ------------------------------------------------------------------------------
    def step(self, now: int, footing: Footing) -> None:
        """Run the phases due by `now` (each ends at its exact time), then check the ground."""
        while True:
            if self.state in MOVING and SamplerFailure.JAM in self.injected:
                self._jam(now)
                return
            end = self.entered_at + self.duration_us
            if self.state not in PHASE_PARAM or end > now:
                break
            self._finish(end)
        if self.state in RUNNING and footing is not Footing.GROUND:
            self._abort(f"left the ground ({footing.value})", now)

    def _finish(self, at: int) -> None:
        """The current timed phase has run its time."""
        sample = self.sample
        if self.state is S.DEPLOYING:
            self.handle(E.DEPLOYED, at)
        elif self.state is S.SAMPLING:
            self.handle(E.FILLED, at)
        elif self.state is S.SEALING and SamplerFailure.SEAL in self.injected:
            self.handle(E.SEAL_LEAK, at)
            self._end_sample(SampleState.LOST, "tip seal did not close")
        elif self.state is S.SEALING:
            self.handle(E.SEALED, at)
            if sample is not None:
                sample.state, sample.sealed_us = SampleState.SEALED, at
                self.statustext(mav.MAV_SEVERITY_INFO, f"Sample {sample.id} sealed")
        else:
            full = sample is not None and sample.state is SampleState.SEALED
            self.handle(E.STOWED_FULL if full else E.STOWED_EMPTY, at)

    def _jam(self, now: int) -> None:
        """The tube's motor stalled: cut it, the tube stays where it is."""
        out = self.extension(now)
        self.handle(E.JAM, now)
        why = f"tube jammed {out * 100:.0f} % out"
        if self.sample is not None and self.sample.state is SampleState.TAKING:
            self._end_sample(SampleState.ABORTED, why)
        else:
            self.reason = why
            self.statustext(mav.MAV_SEVERITY_WARNING, f"Sampler: {why}")

    def _abort(self, why: str, now: int) -> None:
        self.handle(E.ABORT, now)
        self._end_sample(SampleState.ABORTED, why)

    def _end_sample(self, state: SampleState, why: str) -> None:
        """The sample being taken will not be kept: record and report why."""
        self.reason = why
        sample = self.sample
        if sample is not None:
            sample.state, sample.reason = state, why
            self.statustext(mav.MAV_SEVERITY_WARNING, f"Sample {sample.id} {state.value}: {why}")


def _bad_site(site: Site) -> str:
    """Why `site` is no place in the world ('' when it is one)."""
    if not all(math.isfinite(v) for v in (site.lat, site.lon, site.alt)):
        return "site position not finite"
    if not (-90.0 <= site.lat <= 90.0 and -180.0 <= site.lon <= 180.0):
        return "site latitude or longitude out of range"
    return ""
