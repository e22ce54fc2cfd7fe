"""The sampler: every row of its table (raw and through the commands), every refusal with its
reason and nothing changed, leaving the ground, the jam and the seal failure, power and timing."""

import logging
import math
from dataclasses import replace

import pytest

from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_FAILED, RESULT_TEMPORARILY_REJECTED
from fsw.core.params import ParamStore
from fsw.cobot.sampler import (
    PARAMS, PHASE_PARAM, TABLE, Footing, Sampler, SamplerEvent, SamplerFailure, SamplerState, SamplerStatus,
    SampleState, Site, sample_id,
)

S, E, F = SamplerState, SamplerEvent, Footing
SECOND = 1_000_000
DEFAULT = {spec.name: spec.default for spec in PARAMS}
DEPLOY, VAC, SEAL, STOW = (round(DEFAULT[n] * SECOND) for n in ("SS_SMP_DEPLOY_T", "SS_SMP_VAC_T", "SS_SMP_SEAL_T", "SS_SMP_STOW_T"))
SITE = Site(-12.5, 45.25, 3.5)
GROUND = "tholin sand"
WARNING, INFO = 4, 6


class Rig:
    """A sampler on a fake clock, its STATUSTEXTs collected."""

    def __init__(self, sysid: int = 3):
        self.params = ParamStore(PARAMS)
        self.texts: list[tuple[int, str]] = []
        self.s = Sampler(self.params, sysid, lambda sev, text: self.texts.append((sev, text)))
        self.now = 0

    def start(self, footing: Footing = F.GROUND, site: Site = SITE, ground: str = GROUND):
        return self.s.start(site, ground, footing, self.now)

    def advance(self, us: int, footing: Footing = F.GROUND) -> None:
        self.now += us
        self.s.step(self.now, footing)

    def run(self, route) -> None:
        """Walk a route: a number advances the clock that many microseconds on the ground, a word
        is a command or an injection."""
        for act in route:
            if isinstance(act, int):
                self.advance(act)
            else:
                ACTIONS[act](self)


def _accepted(answer) -> None:
    assert answer.result == RESULT_ACCEPTED, answer


ACTIONS = {
    "start": lambda r: _accepted(r.start()),
    "abort": lambda r: _accepted(r.s.abort(r.now)),
    "clear": lambda r: _accepted(r.s.clear_fault(r.now)),
    "hand over": lambda r: _accepted(r.s.hand_over(F.BAY, r.now)),
    "take off": lambda r: r.s.step(r.now, F.AIRBORNE),
    "inject jam": lambda r: r.s.inject(SamplerFailure.JAM),
    "repair jam": lambda r: r.s.clear_injected(SamplerFailure.JAM),
    "inject seal": lambda r: r.s.inject(SamplerFailure.SEAL),
}

TO_STOWING = ["start", DEPLOY, VAC, SEAL]  # a sealed sample on its way in
TO_HOLDING = [*TO_STOWING, STOW]
TO_JAMMED = ["start", DEPLOY // 2, "inject jam", 1]
TO_SEAL_FAILED = ["inject seal", *TO_STOWING]

# How each row of the table happens through the commands, the clock and the injections.
ROUTES = {
    (S.STOWED, E.START): ["start"],
    (S.DEPLOYING, E.DEPLOYED): ["start", DEPLOY],
    (S.SAMPLING, E.FILLED): ["start", DEPLOY, VAC],
    (S.SEALING, E.SEALED): TO_STOWING,
    (S.SEALING, E.SEAL_LEAK): TO_SEAL_FAILED,
    (S.STOWING, E.STOWED_FULL): TO_HOLDING,
    (S.STOWING, E.STOWED_EMPTY): ["start", DEPLOY // 2, "abort", STOW],
    (S.HOLDING, E.HAND_OVER): [*TO_HOLDING, "hand over"],
    (S.DEPLOYING, E.ABORT): ["start", 1, "abort"],
    (S.SAMPLING, E.ABORT): ["start", DEPLOY, 1, "take off"],
    (S.SEALING, E.ABORT): ["start", DEPLOY, VAC, 1, "abort"],
    (S.DEPLOYING, E.JAM): TO_JAMMED,
    (S.STOWING, E.JAM): [*TO_STOWING, STOW // 2, "inject jam", 1],
    (S.JAMMED, E.CLEAR): [*TO_JAMMED, "repair jam", "clear"],
    (S.SEAL_FAILED, E.CLEAR): [*TO_SEAL_FAILED, "clear"],
}


def snapshot(r: Rig):
    s = r.s
    return (s.state, s.status(r.now), s.entered_at, s.duration_us, s.entry_extension, s.count, s.reason,
            replace(s.sample) if s.sample else None, frozenset(s.injected), list(r.texts))


# --- the table ------------------------------------------------------------------------------
@pytest.mark.parametrize("state, event, target", [(s, e, t) for (s, e), t in TABLE.items()],
                         ids=[f"{s.name}-{e.name}" for s, e in TABLE])
def test_every_row_of_the_table(state, event, target):
    r = Rig()
    r.s.machine.state = state  # the row under test
    assert r.s.handle(event, 5)
    assert r.s.state is target and r.s.entered_at == 5


def test_an_event_without_a_row_changes_nothing():
    for state in SamplerState:
        for event in SamplerEvent:
            if (state, event) in TABLE:
                continue
            r = Rig()
            r.s.machine.state = state
            before = snapshot(r)
            assert not r.s.handle(event, 5) and snapshot(r) == before, (state, event)


def test_every_row_has_a_route_through_the_commands():
    assert set(ROUTES) == set(TABLE)


@pytest.mark.parametrize("state, event", list(TABLE), ids=[f"{s.name}-{e.name}" for s, e in TABLE])
def test_every_row_happens_through_the_commands(state, event, caplog):
    caplog.set_level(logging.INFO, logger="sampler")
    r = Rig()
    r.run(ROUTES[(state, event)])
    target = TABLE[(state, event)]
    assert r.s.state is target
    assert [rec.getMessage() for rec in caplog.records if rec.name == "sampler"][-1] == \
        f"{state.name} -> {target.name} on {event.name}"


# --- refusals -------------------------------------------------------------------------------
TEMP = RESULT_TEMPORARILY_REJECTED
REFUSALS = [
    ("start flying", [], lambda r: r.start(F.AIRBORNE), TEMP, "Sample denied: airborne, land on the ground"),
    ("start on a partner", [], lambda r: r.start(F.PARTNER), TEMP,
     "Sample denied: docked on a partner, land on the ground"),
    ("start in a bay", [], lambda r: r.start(F.BAY), TEMP, "Sample denied: in a bay, land on the ground"),
    ("start while deploying", ["start"], lambda r: r.start(), TEMP, "Sample denied: already deploying"),
    ("start while sampling", ["start", DEPLOY], lambda r: r.start(), TEMP, "Sample denied: already sampling"),
    ("start while sealing", ["start", DEPLOY, VAC], lambda r: r.start(), TEMP, "Sample denied: already sealing"),
    ("start while stowing", TO_STOWING, lambda r: r.start(), TEMP, "Sample denied: already stowing"),
    ("start holding", TO_HOLDING, lambda r: r.start(), TEMP,
     "Sample denied: holding sample 300001, hand it over at a bay"),
    ("start holding, flying", TO_HOLDING, lambda r: r.start(F.AIRBORNE), TEMP,
     "Sample denied: holding sample 300001, hand it over at a bay"),
    ("start jammed", TO_JAMMED, lambda r: r.start(), RESULT_FAILED, "Sample denied: jammed, clear the fault first"),
    ("start seal failed", TO_SEAL_FAILED, lambda r: r.start(), RESULT_FAILED,
     "Sample denied: seal failed, clear the fault first"),
    ("start nowhere", [], lambda r: r.start(site=Site(math.nan, 0.0, 0.0)), RESULT_DENIED,
     "Sample denied: site position not finite"),
    ("start at infinite altitude", [], lambda r: r.start(site=Site(0.0, 0.0, math.inf)), RESULT_DENIED,
     "Sample denied: site position not finite"),
    ("start off the globe", [], lambda r: r.start(site=Site(91.0, 0.0, 0.0)), RESULT_DENIED,
     "Sample denied: site latitude or longitude out of range"),
    ("start past the date line", [], lambda r: r.start(site=Site(0.0, -180.5, 0.0)), RESULT_DENIED,
     "Sample denied: site latitude or longitude out of range"),
    ("start on no ground", [], lambda r: r.start(ground="  "), RESULT_DENIED, "Sample denied: ground type missing"),
    ("abort stowed", [], lambda r: r.s.abort(r.now), TEMP, "Abort denied: not sampling (stowed)"),
    ("abort stowing", TO_STOWING, lambda r: r.s.abort(r.now), TEMP, "Abort denied: not sampling (stowing)"),
    ("abort holding", TO_HOLDING, lambda r: r.s.abort(r.now), TEMP, "Abort denied: not sampling (holding)"),
    ("abort jammed", TO_JAMMED, lambda r: r.s.abort(r.now), TEMP, "Abort denied: not sampling (jammed)"),
    ("abort seal failed", TO_SEAL_FAILED, lambda r: r.s.abort(r.now), TEMP,
     "Abort denied: not sampling (seal failed)"),
    ("hand over nothing", [], lambda r: r.s.hand_over(F.BAY, r.now), TEMP,
     "Hand-over denied: no sample aboard (stowed)"),
    ("hand over while sampling", ["start", DEPLOY], lambda r: r.s.hand_over(F.BAY, r.now), TEMP,
     "Hand-over denied: no sample aboard (sampling)"),
    ("hand over while stowing", TO_STOWING, lambda r: r.s.hand_over(F.BAY, r.now), TEMP,
     "Hand-over denied: no sample aboard (stowing)"),
    ("hand over on the ground", TO_HOLDING, lambda r: r.s.hand_over(F.GROUND, r.now), TEMP,
     "Hand-over denied: not in a bay (ground)"),
    ("hand over flying", TO_HOLDING, lambda r: r.s.hand_over(F.AIRBORNE, r.now), TEMP,
     "Hand-over denied: not in a bay (airborne)"),
    ("hand over to a partner", TO_HOLDING, lambda r: r.s.hand_over(F.PARTNER, r.now), TEMP,
     "Hand-over denied: not in a bay (docked on a partner)"),
    ("clear no fault", [], lambda r: r.s.clear_fault(r.now), TEMP, "Clear denied: no fault (stowed)"),
    ("clear while sampling", ["start", DEPLOY], lambda r: r.s.clear_fault(r.now), TEMP,
     "Clear denied: no fault (sampling)"),
    ("clear holding", TO_HOLDING, lambda r: r.s.clear_fault(r.now), TEMP, "Clear denied: no fault (holding)"),
]


@pytest.mark.parametrize("route, command, result, reason", [c[1:] for c in REFUSALS], ids=[c[0] for c in REFUSALS])
def test_a_refused_command_says_why_and_changes_nothing(route, command, result, reason):
    r = Rig()
    r.run(route)
    r.now += 1
    before = snapshot(r)
    answer = command(r)
    assert (answer.result, answer.reason) == (result, reason)
    assert snapshot(r) == before


def test_a_refused_start_while_flying_leaves_the_next_start_its_id():
    r = Rig()
    r.start(F.AIRBORNE)
    assert r.start().ok and r.s.sample.id == 300001


# --- a sample, start to bay -----------------------------------------------------------------
def test_each_phase_lasts_its_parameter_to_the_microsecond():
    r = Rig()
    r.now = t0 = 7 * SECOND
    assert r.start().ok and r.s.state is S.DEPLOYING
    end = t0
    for length, before, after in ((DEPLOY, S.DEPLOYING, S.SAMPLING), (VAC, S.SAMPLING, S.SEALING),
                                  (SEAL, S.SEALING, S.STOWING), (STOW, S.STOWING, S.HOLDING)):
        end += length
        r.s.step(end - 1, F.GROUND)
        assert r.s.state is before
        r.s.step(end, F.GROUND)
        assert r.s.state is after and r.s.entered_at == end
    assert r.s.sample.started_us == t0 and r.s.sample.sealed_us == t0 + DEPLOY + VAC + SEAL


def test_one_long_step_runs_every_phase_due_at_its_own_time():
    r = Rig()
    r.start()
    r.advance(DEPLOY + VAC + SEAL + STOW + 60 * SECOND)
    assert r.s.state is S.HOLDING and r.s.entered_at == DEPLOY + VAC + SEAL + STOW
    assert r.s.sample.state is SampleState.SEALED and r.s.sample.sealed_us == DEPLOY + VAC + SEAL
    assert r.texts == [(INFO, "Sample 300001 sealed")]


def test_the_sample_record_says_where_what_and_when():
    r = Rig(sysid=7)
    r.now = 2 * SECOND
    r.start(ground="  ice pebbles ")
    rec = r.s.sample
    assert (rec.id, rec.site, rec.ground, rec.started_us, rec.sealed_us, rec.state, rec.reason) == \
        (700001, SITE, "ice pebbles", 2 * SECOND, None, SampleState.TAKING, "")


def test_a_bay_takes_the_sample_and_the_sampler_is_ready_again():
    r = Rig()
    r.run(TO_HOLDING)
    assert r.s.hand_over(F.BAY, r.now).ok
    assert r.s.state is S.STOWED and r.s.sample.state is SampleState.HANDED_OVER
    assert r.texts[-1] == (INFO, "Sample 300001 handed over")
    assert r.start().ok and r.s.sample.id == 300002 and r.s.sample.state is SampleState.TAKING


def test_sample_ids_count_every_attempt_of_each_cobot():
    r = Rig(sysid=12)
    r.run(["start", "abort", STOW, "start"])
    assert r.s.sample.id == sample_id(12, 2) == 1_200_002


def test_progress_and_the_tube_through_a_cycle():
    r = Rig()
    r.start()
    checks = ((DEPLOY // 4, S.DEPLOYING, 0.25, 0.25), (DEPLOY * 3 // 4 + VAC // 2, S.SAMPLING, 0.5, 1.0),
              (VAC // 2 + SEAL // 2, S.SEALING, 0.5, 1.0), (SEAL // 2 + STOW // 4, S.STOWING, 0.25, 0.75),
              (STOW, S.HOLDING, 0.0, 0.0))
    for dt, state, progress, extension in checks:
        r.advance(dt)
        st = r.s.status(r.now)
        assert st.state is state
        assert st.progress == pytest.approx(progress) and st.extension == pytest.approx(extension), state


def test_the_status_carries_the_sample_and_the_last_failure():
    r = Rig()
    assert r.s.status(0) == SamplerStatus(S.STOWED, 0.0, 0.0, 0, "")
    r.run(TO_JAMMED)
    st = r.s.status(r.now)
    assert (st.state, st.progress, st.sample_id, st.reason) == (S.JAMMED, 0.0, 300001, "tube jammed 50 % out")
    r.run(["repair jam", "clear", DEPLOY, "start"])
    assert r.s.status(r.now).reason == "" and r.s.status(r.now).sample_id == 300002


# --- leaving the ground ---------------------------------------------------------------------
@pytest.mark.parametrize("footing", [F.AIRBORNE, F.PARTNER, F.BAY])
@pytest.mark.parametrize("route, out", [(["start", DEPLOY // 2], 0.5), (["start", DEPLOY + 1], 1.0),
                                        (["start", DEPLOY, VAC + 1], 1.0)],
                         ids=["deploying", "sampling", "sealing"])
def test_leaving_the_ground_aborts_the_sample_and_stows_the_tube(route, out, footing):
    r = Rig()
    r.run(route)
    r.advance(0, footing)
    why = f"left the ground ({footing.value})"
    assert r.s.state is S.STOWING and r.s.reason == why
    assert (r.s.sample.state, r.s.sample.reason, r.s.sample.sealed_us) == (SampleState.ABORTED, why, None)
    assert r.texts[-1] == (WARNING, f"Sample 300001 aborted: {why}")
    r.advance(round(STOW * out) - 1, footing)
    assert r.s.state is S.STOWING
    r.advance(1, footing)
    assert r.s.state is S.STOWED  # the way in is as long as the way out was


def test_a_commanded_abort_says_so():
    r = Rig()
    r.run(["start", DEPLOY, 1, "abort"])
    assert r.s.sample.state is SampleState.ABORTED and r.s.reason == "commanded"
    assert r.texts[-1] == (WARNING, "Sample 300001 aborted: commanded")


@pytest.mark.parametrize("route, state", [(TO_STOWING, S.STOWING), (TO_HOLDING, S.HOLDING), ([], S.STOWED)])
def test_taking_off_with_the_sample_sealed_or_none_changes_nothing(route, state):
    r = Rig()
    r.run(route)
    before = snapshot(r)
    r.s.step(r.now, F.AIRBORNE)
    assert snapshot(r) == before and r.s.state is state


def test_a_sealed_sample_stows_in_flight():
    r = Rig()
    r.run(TO_STOWING)
    r.advance(STOW, F.AIRBORNE)
    assert r.s.state is S.HOLDING and r.s.sample.state is SampleState.SEALED


# --- failures -------------------------------------------------------------------------------
def test_a_jam_stops_the_tube_where_it_is_and_ends_the_sample():
    r = Rig()
    r.run(["start", DEPLOY * 2 // 5, "inject jam", 0])
    assert r.s.state is S.JAMMED and r.s.extension(r.now) == pytest.approx(0.4) and r.s.power_w == 0.0
    assert r.s.sample.state is SampleState.ABORTED and r.s.sample.reason == "tube jammed 40 % out"
    assert r.texts[-1] == (WARNING, "Sample 300001 aborted: tube jammed 40 % out")
    r.advance(60 * SECOND)
    assert r.s.state is S.JAMMED and r.s.extension(r.now) == pytest.approx(0.4)


def test_a_tube_still_jammed_jams_again_when_cleared_and_stows_once_free():
    r = Rig()
    r.run(["start", DEPLOY * 2 // 5, "inject jam", 0, "clear"])
    assert r.s.state is S.STOWING
    r.advance(1)
    assert r.s.state is S.JAMMED and r.texts[-1] == (WARNING, "Sampler: tube jammed 40 % out")
    r.run(["repair jam", "clear"])
    r.advance(STOW * 2 // 5 - 2)  # the way in from 40 % out (less the microsecond it moved)
    assert r.s.state is S.STOWING
    r.advance(1)
    assert r.s.state is S.STOWED and r.s.extension(r.now) == 0.0


def test_a_jam_while_stowing_keeps_the_sealed_sample():
    r = Rig()
    r.run([*TO_STOWING, STOW // 2, "inject jam", 0])
    assert r.s.state is S.JAMMED and r.s.reason == "tube jammed 50 % out"
    assert r.s.sample.state is SampleState.SEALED
    r.run(["repair jam", "clear", STOW // 2])
    assert r.s.state is S.HOLDING and r.s.hand_over(F.BAY, r.now).ok


def test_a_jam_shows_only_when_the_tube_moves():
    r = Rig()
    r.run(["start", DEPLOY, "inject jam", VAC // 2])
    assert r.s.state is S.SAMPLING
    r.advance(VAC // 2 + SEAL)  # sealed, and the tube jams as it starts in
    assert r.s.state is S.JAMMED and r.s.reason == "tube jammed 100 % out"
    assert r.s.sample.state is SampleState.SEALED


def test_a_seal_failure_loses_the_sample_with_the_tube_out():
    r = Rig()
    r.run(TO_SEAL_FAILED)
    assert r.s.state is S.SEAL_FAILED and r.s.entered_at == DEPLOY + VAC + SEAL
    assert (r.s.sample.state, r.s.sample.reason, r.s.sample.sealed_us) == (SampleState.LOST, "tip seal did not close", None)
    assert r.texts[-1] == (WARNING, "Sample 300001 lost: tip seal did not close")
    assert r.s.extension(r.now) == 1.0 and r.s.power_w == 0.0 and r.s.status(r.now).reason == "tip seal did not close"
    r.run(["clear", STOW])
    assert r.s.state is S.STOWED  # empty: nothing to hand over
    r.s.clear_injected(SamplerFailure.SEAL)
    r.run(TO_HOLDING)
    assert r.s.sample.id == 300002 and r.s.sample.state is SampleState.SEALED


def test_injecting_and_clearing_a_failure_twice_is_harmless():
    r = Rig()
    r.s.inject(SamplerFailure.JAM)
    r.s.inject(SamplerFailure.JAM)
    assert r.s.injected == {SamplerFailure.JAM}
    r.s.clear_injected(SamplerFailure.JAM)
    r.s.clear_injected(SamplerFailure.JAM)
    r.s.clear_injected(SamplerFailure.SEAL)
    assert r.s.injected == set()


# --- power and parameters -------------------------------------------------------------------
@pytest.mark.parametrize("state", list(SamplerState))
def test_power_runs_only_with_the_motor_vacuum_or_seal(state):
    r = Rig()
    r.s.machine.state = state
    running = state in (S.DEPLOYING, S.SAMPLING, S.SEALING, S.STOWING)
    assert r.s.power_w == (1.0 if running else 0.0)


def test_power_follows_its_parameter():
    r = Rig()
    r.start()
    r.params.set("SS_SMP_POWER", 2.5)
    assert r.s.power_w == 2.5


def test_each_timed_phase_has_a_declared_parameter():
    names = {spec.name for spec in PARAMS}
    assert set(PHASE_PARAM.values()) <= names and len(names) == len(PARAMS)
    assert DEFAULT["SS_SMP_POWER"] == 1.0  # the report's figure


def test_a_changed_timing_applies_from_the_next_phase():
    r = Rig()
    r.start()
    r.params.set("SS_SMP_DEPLOY_T", 1.0)
    r.params.set("SS_SMP_VAC_T", 5.0)
    r.advance(SECOND)
    assert r.s.state is S.DEPLOYING  # the deployment keeps the time it began with
    r.advance(DEPLOY - SECOND + 5 * SECOND)
    assert r.s.state is S.SEALING
