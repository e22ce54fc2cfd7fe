"""A Cobot's flight software flying a simulated Cobot in one process, for controller tests.

No processes, no transport: the same scene (terrain, lava tube), SimVehicle and FlightSoftware
the swarm runs, stepped in lockstep by a plain loop on simulation time.
"""

from __future__ import annotations

from fsw.core.geo import SOTRA_PATERA
from fsw.core.params import ParamStore
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.params import ALL as FSW_PARAMS
from hil.contract import actuator_channels
from sim_bridge.airframe import Airframe
from sim_bridge.params import ALL as SIM_PARAMS
from sim_bridge.scene import build_scene
from sim_bridge.vehicle import SimVehicle


class Stepping:
    """A loop on simulation time: `step()` advances one HIL step of `dt_usec`."""

    time_usec: int
    dt_usec: int

    def step(self) -> None:
        raise NotImplementedError

    def run(self, seconds: float, until=None) -> bool:
        """Step for `seconds` of simulation time, or until `until()` is true (returns True then)."""
        end = self.time_usec + int(seconds * 1e6)
        while self.time_usec < end:
            self.step()
            if until is not None and until():
                return True
        return until is None


class ClosedLoop(Stepping):
    def __init__(self, sim_overrides: dict | None = None, fsw_overrides: dict | None = None, soc: float = 1.0):
        self.sim_params = ParamStore(SIM_PARAMS)
        for k, v in (sim_overrides or {}).items():
            self.sim_params.set(k, v)
        self.fsw_params = ParamStore(FSW_PARAMS)
        for k, v in (fsw_overrides or {}).items():
            self.fsw_params.set(k, v)
        p = self.sim_params
        self.dt_usec = int(1e6 / p["SIM_RATE"])
        self.scene = build_scene(p, self.dt_usec * 1e-6)
        self.world = self.scene.world
        af = Airframe.from_params(p)
        self.vehicle = SimVehicle(1, self.world, af, p, SOTRA_PATERA, (0.0, 5.0, af.size[2] / 2 + 0.01), soc,
                                  self.scene.ground)
        self.messages: list[tuple[int, str]] = []
        self.fsw = FlightSoftware(self.fsw_params, lambda sev, text: self.messages.append((sev, text)))
        self.time_usec = 0
        self.sensed: list | None = None  # a list to record every step the flight software is given

    def step(self) -> None:
        step = self.vehicle.sense(self.time_usec, self.dt_usec * 1e-6)
        if self.sensed is not None:
            self.sensed.append(step)
        controls, armed = self.fsw.step(step)
        fsw = self.fsw
        self.vehicle.set_controls(actuator_channels(controls, fsw.magnets_powered(), fsw.heater_duty(), fsw.sampler.powered),
                                  armed)
        self.vehicle.apply_controls(self.dt_usec * 1e-6)
        self.advance_world()
        self.time_usec += self.dt_usec

    def advance_world(self) -> None:
        """The physics step (a loop with more in its world steps that too)."""
        self.world.step()

    @property
    def altitude(self) -> float:
        """Height of the vehicle above home, from the flight software's estimate."""
        return self.fsw.home.latest.pos[2] - self.fsw.state.latest.pos[2]

    def close(self) -> None:
        self.world.close()
