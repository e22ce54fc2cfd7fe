"""The sampler module: the sampler's table (`fsw.cobot.sampler`) on the bus and its hardware.

Its footing comes from the land detector and the docking state (on a partner, in a bay, on the
ground, in the air); where a sample is taken from the estimate; what the ground is from the
tube's tip sensor (SS_GROUND_SENSE, in the HIL step while the sampler is powered: the first
reading of the tip on the ground names the sample's ground). The sampler's power output (the
actuator frame's sampler channel) is on while its motor, vacuum or seal runs. Injected failures
(FAILURE_UNIT_SS_SAMPLER_TUBE stuck, _SEAL off) reach the table at the next step. In a bay, the
bay module hands the held sample over and tells this module when the Home-base took it.
"""

from __future__ import annotations

from typing import Callable

from fsw.core.mavlink import RESULT_DENIED, Answer, mav
from fsw.core.params import ParamStore
from fsw.core.schedule import Module
from fsw.cobot.failure_injection import OFF, SAMPLER_SEAL, SAMPLER_TUBE, STUCK, FailureInjector
from fsw.cobot.sampler import (
    ID_PER_COBOT, POWERED, RUNNING, Footing, Sampler, SamplerFailure, SamplerState, SampleState, Site,
)
from fsw.cobot.topics import CobotBus

TIP_ON_GROUND_M = 0.05  # the tube's reach below the stowed tip: a ground further away is not sampled
UNREAD = "unread"  # a sample's ground until the tip has read it
STATUS_STATE = {  # the table's states as the dialect numbers them
    name: getattr(mav, f"SS_SAMPLER_STATE_{name}") for name in
    ("STOWED", "DEPLOYING", "SAMPLING", "SEALING", "STOWING", "HOLDING", "JAMMED", "SEAL_FAILED")
}


def ground_name(kind: int) -> str:
    """An SS_GROUND's name without its prefix ("THOLIN_SAND")."""
    entry = mav.enums["SS_GROUND"].get(kind)
    return entry.name.removeprefix("SS_GROUND_") if entry is not None else UNREAD


def ground_kind(name: str) -> int:
    """The SS_GROUND of a name, SS_GROUND_NONE for one the tip never read."""
    return int(getattr(mav, f"SS_GROUND_{name}", mav.SS_GROUND_NONE))


class SamplerControl(Module):
    name = "sampler"

    def __init__(self, bus: CobotBus, params: ParamStore, sysid: int, injector: FailureInjector,
                 in_bay: Callable[[], bool], statustext: Callable[[int, str], None]):
        self.bus = bus
        self.sampler = Sampler(params, sysid, statustext)
        self.injector = injector
        self.in_bay = in_bay
        self.powered = False
        self._state = self.sampler.state
        self.changed: Callable[[], None] = lambda: None  # set by the endpoint: SS_SAMPLER_STATUS now

    def footing(self) -> Footing:
        if self.in_bay():
            return Footing.BAY
        if self.bus.dock_status.latest.state == mav.SS_DOCK_STATE_DOCKED:
            return Footing.PARTNER
        return Footing.GROUND if self.bus.land_detected.latest else Footing.AIRBORNE

    # --- commands ------------------------------------------------------------------------------
    def command(self, action: float, now: int) -> Answer:
        """MAV_CMD_SS_SAMPLE: 1 take a sample here; 0 abort one under way, or clear a fault."""
        if action == 1:
            state = self.bus.vehicle_state.latest
            if state is None or not state.valid:
                return Answer(RESULT_DENIED, "Sample denied: no position estimate")
            return self.sampler.start(Site(state.lat, state.lon, state.alt), UNREAD, self.footing(), now)
        if action == 0:
            if self.sampler.state in RUNNING:
                return self.sampler.abort(now)
            return self.sampler.clear_fault(now)
        return Answer(RESULT_DENIED, f"Sample denied: action {action:g} is neither 1 (take) nor 0 (abort, clear)")

    def held(self) -> tuple[int, int, float, float, float, float] | None:
        """The sealed sample aboard, for the hand-over: (number, SS_GROUND, sealed at s, lat, lon, alt)."""
        s = self.sampler
        sample = s.sample
        if s.state is not SamplerState.HOLDING or sample is None or sample.sealed_us is None:
            return None
        site = sample.site
        return sample.id % ID_PER_COBOT, ground_kind(sample.ground), sample.sealed_us * 1e-6, site.lat, site.lon, site.alt

    def handed_over(self, number: int) -> None:
        sample = self.sampler.sample
        if sample is not None and sample.id % ID_PER_COBOT == number:
            self.sampler.hand_over(self.footing(), self.bus.now)  # refused unless in a bay

    # --- the step ------------------------------------------------------------------------------
    def update(self, now: int, dt: float) -> None:
        s = self.sampler
        self._failures()
        s.step(now, self.footing())
        sensed = self.bus.sensors.latest
        sample = s.sample
        if (sensed is not None and sensed.ground is not None and sample is not None and sample.ground == UNREAD
                and sample.state is SampleState.TAKING and sensed.ground.distance <= TIP_ON_GROUND_M):
            sample.ground = ground_name(sensed.ground.ground)
        self.powered = s.state in POWERED
        if s.state is not self._state:
            self._state = s.state
            self.changed()

    def _failures(self) -> None:
        s, injector = self.sampler, self.injector
        for unit, kind, failure in ((SAMPLER_TUBE, STUCK, SamplerFailure.JAM), (SAMPLER_SEAL, OFF, SamplerFailure.SEAL)):
            if injector.failure_of(unit) == kind:
                s.inject(failure)
            else:
                s.clear_injected(failure)

    def status(self, m, now: int):
        """SS_SAMPLER_STATUS."""
        s = self.sampler
        st, sample = s.status(now), s.sample
        lat = round(sample.site.lat * 1e7) if sample is not None else 0
        lon = round(sample.site.lon * 1e7) if sample is not None else 0
        ground = ground_kind(sample.ground) if sample is not None else mav.SS_GROUND_NONE
        return m.ss_sampler_status_encode(now, st.sample_id, lat, lon, st.extension, st.progress, s.power_w, s.count,
                                          STATUS_STATE[st.state.name], ground)
