"""The sampler module (fsw/cobot/sampler_control.py) flown closed loop: a Cobot landed on the
ground off the pad (tests/closed_loop.py, the body laid 60 m east before the first step) takes a
sample: the sampler's power output reaches the vehicle, the HIL step then carries the tip's
GroundSense, which names the sample's ground; the phases run their SS_SMP_* times to HOLDING;
the footing refuses a sample in the air; the injected jam and seal failure; SS_SAMPLER_STATUS."""

import math

import pytest

from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_DENIED, RESULT_FAILED, RESULT_TEMPORARILY_REJECTED, Answer, Codec, DatagramParser, mav,
)
from fsw.core.params import ParamStore
from fsw.cobot.failure_injection import FailureInjector
from fsw.cobot.params import ALL as FSW_PARAMS
from fsw.cobot.sampler import Footing, SampleState, SamplerState
from fsw.cobot.sampler_control import STATUS_STATE, UNREAD, SamplerControl, ground_kind, ground_name
from fsw.cobot.topics import CobotBus, DockStatus, NavState
from sim_bridge.airframe import Airframe
from tests.closed_loop import ClosedLoop

St = SamplerState
SECOND = 1_000_000
TUBE, SEAL = mav.FAILURE_UNIT_SS_SAMPLER_TUBE, mav.FAILURE_UNIT_SS_SAMPLER_SEAL
STUCK, OFF, OK = mav.FAILURE_TYPE_STUCK, mav.FAILURE_TYPE_OFF, mav.FAILURE_TYPE_OK
TEMP = RESULT_TEMPORARILY_REJECTED
WARNING, INFO = 4, 6
EAST, NORTH = 60.0, 5.0  # off the pad (its flat square is about 21 m each way)
FAST = {"SS_SMP_DEPLOY_T": 0.4, "SS_SMP_VAC_T": 1.0, "SS_SMP_SEAL_T": 0.2, "SS_SMP_STOW_T": 0.4}


class GroundLoop(ClosedLoop):
    """ClosedLoop with the Cobot laid on the ground at (east, north) before the first step (its
    estimator initialises there), every HIL step kept."""

    def __init__(self, east: float = EAST, north: float = NORTH, **kw):
        super().__init__(**kw)
        half_height = Airframe.from_params(self.sim_params).size[2] / 2
        ground = self.scene.terrain.height_at(east, north)
        self.world.place(self.vehicle.body, (east, north, ground + half_height + 0.01), (1.0, 0.0, 0.0, 0.0))
        self.vehicle.state = self.world.state(self.vehicle.body)
        self.sensed = []
        self.changes: list[SamplerState] = []  # the states SS_SAMPLER_STATUS was sent at at once
        self.fsw.sampler.changed = lambda: self.changes.append(self.fsw.sampler.sampler.state)

    def texts(self) -> list[str]:
        return [t for _, t in self.messages]


def make(overrides: dict | None = None) -> GroundLoop:
    loop = GroundLoop(fsw_overrides={"SYS_FAILURE_EN": 1, **(overrides or {})})
    loop.run(3.0)
    assert loop.fsw.bus.land_detected.latest and loop.fsw.state.latest.valid
    return loop


@pytest.fixture
def loop():
    lp = make()
    yield lp
    lp.close()


@pytest.fixture
def fast():
    """The same, the sampler's phases shortened (SS_SMP_*: 2 s a sample)."""
    lp = make(FAST)
    yield lp
    lp.close()


def state(loop) -> SamplerState:
    return loop.fsw.sampler.sampler.state


def phase_us(loop, *names: str) -> int:
    return sum(round(loop.fsw_params[f"SS_SMP_{n}_T"] * SECOND) for n in names)


def status(loop):
    """SS_SAMPLER_STATUS now, through the wire."""
    codec = Codec(1, mav.MAV_COMP_ID_AUTOPILOT1)
    (msg,) = DatagramParser().parse(codec.encode(loop.fsw.sampler.status(codec.mav, loop.fsw.now)))
    assert msg.get_type() == "SS_SAMPLER_STATUS"
    return msg


def take_off(loop) -> None:
    cmd = loop.fsw.commander
    assert cmd.request_mode(NavState.AUTO_TAKEOFF).ok and cmd.request_arm(loop.time_usec).ok
    assert loop.run(20.0, until=lambda: cmd.nav_state is NavState.AUTO_LOITER)


def hold_sample(loop) -> None:
    assert loop.fsw.sampler.command(1, loop.fsw.now).ok
    assert loop.run(40.0, until=lambda: state(loop) is St.HOLDING)


def test_the_cobot_stands_off_the_pad(loop):
    e, n, _ = loop.vehicle.state[0]
    assert math.dist((e, n), (EAST, NORTH)) < 0.1
    kind = loop.scene.ground.kind_at(e, n)
    assert kind not in (mav.SS_GROUND_PAD, mav.SS_GROUND_NONE)
    assert loop.fsw.sampler.footing() is Footing.GROUND


def test_a_sample_on_the_ground_powers_the_sampler_reads_the_ground_and_is_held_sealed(loop):
    fsw, sampler = loop.fsw, loop.fsw.sampler
    idle = status(loop)
    assert (idle.state, idle.sample_id, idle.lat, idle.lon, idle.ground, idle.power, idle.samples) == \
        (mav.SS_SAMPLER_STATE_STOWED, 0, 0, 0, mav.SS_GROUND_NONE, 0.0, 0)
    assert not any(s.ground for s in loop.sensed)  # no tip reading while the sampler is off
    site, start = fsw.state.latest, fsw.now
    e, n, _ = loop.vehicle.state[0]
    kind = loop.scene.ground.kind_at(e, n)
    assert sampler.command(1, start) == Answer(RESULT_ACCEPTED)
    assert state(loop) is St.DEPLOYING and sampler.sampler.sample.ground == UNREAD
    first = len(loop.sensed)
    loop.run(0.1)
    # the module's power output, through the actuator frame to the vehicle, and the tip's reading back
    assert sampler.powered and loop.vehicle.sampler_on
    readings = [s.ground for s in loop.sensed[first:] if s.ground is not None]
    assert readings and all(g.ground == kind and g.distance <= 0.05 for g in readings), readings
    assert sampler.sampler.sample.ground == ground_name(kind) == mav.enums["SS_GROUND"][kind].name[len("SS_GROUND_"):]
    during = status(loop)
    assert (during.state, during.sample_id, during.ground, during.power, during.samples) == \
        (mav.SS_SAMPLER_STATE_DEPLOYING, 100001, kind, 1.0, 1)
    assert (during.lat, during.lon) == (round(site.lat * 1e7), round(site.lon * 1e7))
    assert 0.0 < during.extension < 0.1 and 0.0 < during.progress < 0.1
    # the phases, each its time
    sealed_at = start + phase_us(loop, "DEPLOY", "VAC", "SEAL")
    held_at = sealed_at + phase_us(loop, "STOW")
    assert loop.run(40.0, until=lambda: state(loop) is St.HOLDING)
    assert held_at <= fsw.now < held_at + 25_000  # seen at the module's next 50 Hz update
    assert loop.changes == [St.DEPLOYING, St.SAMPLING, St.SEALING, St.STOWING, St.HOLDING]
    assert not sampler.powered
    held_steps = len(loop.sensed)
    loop.run(0.1)
    assert not loop.vehicle.sampler_on
    assert not any(s.ground for s in loop.sensed[held_steps + 1:])  # the step after: no tip reading
    assert "Sample 100001 sealed" in loop.texts()
    number, ground, sealed_s, lat, lon, alt = sampler.held()
    assert (number, ground, lat, lon, alt) == (1, kind, site.lat, site.lon, site.alt)
    assert sealed_s == pytest.approx(sealed_at * 1e-6, abs=1e-9)
    held = status(loop)
    assert (held.state, held.sample_id, held.ground, held.power, held.extension, held.samples) == \
        (mav.SS_SAMPLER_STATE_HOLDING, 100001, kind, 0.0, 0.0, 1)
    assert (held.lat, held.lon) == (round(site.lat * 1e7), round(site.lon * 1e7))
    answer = sampler.command(1, fsw.now)  # one sample aboard at a time
    assert (answer.result, answer.reason) == (TEMP, "Sample denied: holding sample 100001, hand it over at a bay")


def test_a_sample_handed_over_is_ignored_unless_in_a_bay(fast):
    """Found by this test: SamplerControl.handed_over passes Footing.BAY to the table whatever the
    footing (sampler_control.py, `handed_over`), so a sample is handed over on the ground."""
    loop, sampler = fast, fast.fsw.sampler
    hold_sample(loop)
    held = sampler.held()
    assert sampler.footing() is Footing.GROUND
    sampler.handed_over(2)  # not its number
    assert state(loop) is St.HOLDING and sampler.held() == held
    sampler.handed_over(1)  # its number, on the ground
    assert state(loop) is St.HOLDING and sampler.held() == held
    assert sampler.sampler.sample.state is SampleState.SEALED


def test_a_sample_is_refused_in_the_air_and_one_under_way_aborted_by_the_take_off(loop):
    fsw, sampler = loop.fsw, loop.fsw.sampler
    assert sampler.command(1, fsw.now).ok
    loop.run(1.0)
    take_off(loop)
    assert sampler.footing() is Footing.AIRBORNE
    assert "Sample 100001 aborted: left the ground (airborne)" in loop.texts()
    assert sampler.sampler.sample.state is SampleState.ABORTED and sampler.held() is None
    assert loop.run(5.0, until=lambda: state(loop) is St.STOWED)  # the tube comes in, empty
    assert not sampler.powered and not loop.vehicle.sampler_on
    count = sampler.sampler.count
    answer = sampler.command(1, fsw.now)
    assert (answer.result, answer.reason) == (TEMP, "Sample denied: airborne, land on the ground")
    assert state(loop) is St.STOWED and sampler.sampler.count == count
    loop.run(0.5)
    assert not sampler.powered and not loop.vehicle.sampler_on


def test_an_injected_jam_stops_the_tube_until_repaired_and_cleared(loop):
    fsw, sampler = loop.fsw, loop.fsw.sampler
    assert sampler.command(1, fsw.now).ok
    loop.run(2.0)  # half way out
    assert fsw.injector.command(TUBE, STUCK, 0).ok
    assert loop.run(0.1, until=lambda: state(loop) is St.JAMMED)
    assert not sampler.powered
    loop.run(0.05)
    assert not loop.vehicle.sampler_on  # the motor cut
    jammed = status(loop)
    assert jammed.state == mav.SS_SAMPLER_STATE_JAMMED and jammed.power == 0.0
    assert 0.45 < jammed.extension < 0.55
    assert sampler.sampler.sample.state is SampleState.ABORTED
    assert any(t.startswith("Sample 100001 aborted: tube jammed ") and t.endswith(" % out") for t in loop.texts())
    answer = sampler.command(1, fsw.now)
    assert (answer.result, answer.reason) == (RESULT_FAILED, "Sample denied: jammed, clear the fault first")
    loop.run(1.0)
    assert state(loop) is St.JAMMED and status(loop).extension == jammed.extension  # the tube stays where it stopped
    assert sampler.command(0, fsw.now).ok  # cleared while still jammed: stalls again at the next step
    assert loop.run(0.1, until=lambda: state(loop) is St.JAMMED)
    out = status(loop).extension  # where it stalled again (the motor ran a step meanwhile)
    assert out <= jammed.extension
    assert fsw.injector.command(TUBE, OK, 0).ok
    assert sampler.command(0, fsw.now).ok
    assert state(loop) is St.STOWING
    stow_us = round(out * phase_us(loop, "STOW"))
    cleared = fsw.now
    assert loop.run(5.0, until=lambda: state(loop) is St.STOWED)
    assert cleared + stow_us <= fsw.now < cleared + stow_us + 25_000  # the way it was out, at the motor's speed
    assert status(loop).state == mav.SS_SAMPLER_STATE_STOWED and sampler.held() is None


def test_an_injected_seal_failure_loses_the_sample(fast):
    loop, fsw, sampler = fast, fast.fsw, fast.fsw.sampler
    assert fsw.injector.command(SEAL, OFF, 0).ok
    assert sampler.command(1, fsw.now).ok
    assert loop.run(5.0, until=lambda: state(loop) is St.SEAL_FAILED)
    assert "Sample 100001 lost: tip seal did not close" in loop.texts()
    assert sampler.sampler.sample.state is SampleState.LOST and sampler.held() is None
    loop.run(0.05)
    assert not sampler.powered and not loop.vehicle.sampler_on
    failed = status(loop)
    assert (failed.state, failed.extension, failed.power) == (mav.SS_SAMPLER_STATE_SEAL_FAILED, 1.0, 0.0)
    assert failed.ground == loop.scene.ground.kind_at(*loop.vehicle.state[0][:2])  # read before it was lost
    assert sampler.command(1, fsw.now).result == RESULT_FAILED
    assert sampler.command(0, fsw.now).ok  # cleared: the tube comes in, empty
    assert loop.run(2.0, until=lambda: state(loop) is St.STOWED)
    assert fsw.injector.command(SEAL, OK, 0).ok
    hold_sample(loop)  # repaired: the next sample is kept
    assert sampler.held()[0] == 2


def test_the_sample_command_aborts_clears_and_refuses_other_actions(fast):
    loop, fsw, sampler = fast, fast.fsw, fast.fsw.sampler
    answer = sampler.command(0, fsw.now)
    assert (answer.result, answer.reason) == (TEMP, "Clear denied: no fault (stowed)")
    for action in (2, -1, 0.5, math.nan):
        answer = sampler.command(action, fsw.now)
        assert (answer.result, answer.reason) == \
            (RESULT_DENIED, f"Sample denied: action {action:g} is neither 1 (take) nor 0 (abort, clear)")
    assert state(loop) is St.STOWED and sampler.sampler.count == 0
    assert sampler.command(1, fsw.now).ok
    loop.run(0.5)
    assert state(loop) is St.SAMPLING
    assert sampler.command(0, fsw.now).ok  # abort
    assert state(loop) is St.STOWING and sampler.sampler.sample.state is SampleState.ABORTED
    assert "Sample 100001 aborted: commanded" in loop.texts()
    assert loop.run(1.0, until=lambda: state(loop) is St.STOWED)
    assert status(loop).state == STATUS_STATE["STOWED"]


# --- the footing and the names, without a simulator ----------------------------------------------
def test_the_footing_comes_from_the_bay_the_dock_and_the_land_detector():
    bus, params = CobotBus(), ParamStore(FSW_PARAMS)
    in_bay = [False]
    sc = SamplerControl(bus, params, 1, FailureInjector(params, 0), lambda: in_bay[0], lambda sev, text: None)
    bus.land_detected.publish(True)
    assert sc.footing() is Footing.GROUND
    bus.land_detected.publish(False)
    assert sc.footing() is Footing.AIRBORNE
    bus.dock_status.publish(DockStatus(mav.SS_DOCK_STATE_DOCKED, 0, 2, 12, 0.0, 180.0, 0.0, 2))
    assert sc.footing() is Footing.PARTNER
    in_bay[0] = True
    assert sc.footing() is Footing.BAY


def test_ground_names_and_kinds_are_each_others_inverse():
    for kind in (mav.SS_GROUND_PAD, mav.SS_GROUND_THOLIN_SAND, mav.SS_GROUND_WATER_ICE,
                 mav.SS_GROUND_HYDROCARBON_MUD, mav.SS_GROUND_CRYOLAVA):
        assert ground_kind(ground_name(kind)) == kind
    assert ground_kind(UNREAD) == mav.SS_GROUND_NONE
    assert set(STATUS_STATE) == {s.name for s in SamplerState}
