"""One Cobot's flight software: its modules on one bus, run by one schedule table.

Each HIL step the schedule walks its table in order (the order is the data flow) and runs each
module on its divider of the 250 Hz HIL rate, or sooner when a topic it follows changed: the
commander and the flight modes on vehicle_status (a command switched the mode or armed), the
position control on takeoff_status (spin-up and landing). Modules never call each other's
step; they read the latest values of the topics they need (`fsw.cobot.topics.CobotBus`), and
so do telemetry and the MAVLink endpoint. FlightSoftware is the topology: it creates the bus,
the modules and the table, hands each HIL step in and returns the outputs delivered.
"""

from __future__ import annotations

from typing import Callable

from fsw.core.bus import Topic
from fsw.core.params import ParamStore
from fsw.core.schedule import Module, Schedule
from fsw.cobot.commander import Commander
from fsw.cobot.bay_control import BayControl, BayState
from fsw.cobot.dock_control import DockControl
from fsw.cobot.estimator import Estimator
from fsw.cobot.failure_detector import FailureDetector
from fsw.cobot.failure_injection import FailureInjector
from fsw.cobot.flight_modes import FlightModes
from fsw.cobot.land_detector import LandDetector
from fsw.cobot.manual_control import ManualInput
from fsw.cobot.modules import (
    Allocation, AttitudeControl, BatteryModule, CommanderModule, EstimatorModule, FailureDetection, LandDetection,
    OutputInjection, PositionControl, RateControl, SensorInjection, TakeoffGate,
)
from fsw.cobot.offboard import OffboardInput
from fsw.cobot.pair_control import PairControl
from fsw.cobot.sampler_control import SamplerControl
from fsw.cobot.power import BatteryEstimator
from fsw.cobot.thermal_control import ThermalControl
from fsw.cobot.topics import CobotBus, Home, VehicleState
from hil.contract import SensorStep

HIL_RATE_HZ = 250
COMMANDER_DIVIDER = 5  # 50 Hz; a request between steps refreshes the commander's conditions at once
POSITION_DIVIDER = 5  # 50 Hz, as the flight modes that feed it
THERMAL_DIVIDER = 25  # 10 Hz: the thermal time constants are hours


class FlightSoftware:
    def __init__(self, params: ParamStore, statustext: Callable[[int, str], None], seed: int = 0, sysid: int = 1):
        self.p = params
        self.statustext = statustext
        bus = self.bus = CobotBus()
        self.injector = FailureInjector(params, seed)
        self.estimator = Estimator(params)
        self.manual = ManualInput(params)
        self.offboard = OffboardInput(params)
        self.commander = Commander(params, statustext, self._refresh_conditions, bus.vehicle_status)
        self.land_detector = LandDetector(params)
        self.failure_detector = FailureDetector(params)
        self.sensor_input = SensorInjection(bus, self.injector)
        self.commander_module = CommanderModule(bus, params, self.commander, self.manual, self.offboard)
        self.docking = DockControl(bus, params, sysid, self.commander, statustext)
        self.bays = BayControl(bus, params, sysid, self.commander, statustext)
        self.sampler = SamplerControl(bus, params, sysid, self.injector, lambda: self.bays.state is BayState.IN_BAY,
                                      statustext)
        self.bays.sample_to_hand = self.sampler.held
        self.bays.handed_over = self.sampler.handed_over
        self.modes = FlightModes(bus, params, self.commander, self.manual, self.offboard, statustext)
        self.navigator = self.modes.navigator
        self.position = PositionControl(bus, params)
        self.attitude = AttitudeControl(bus, params)
        self.rate = RateControl(bus, params)
        self.pair = PairControl(bus, params, self.commander, self.manual, self.offboard, self.navigator.mission,
                                statustext)
        self.allocation = Allocation(bus, params)
        # (module, divider of the HIL rate), in the order they run
        table: list[tuple[Module, int]] = [
            (self.sensor_input, 1),
            (EstimatorModule(bus, self.estimator), 1),
            (BatteryModule(bus, BatteryEstimator(params)), 1),
            (ThermalControl(bus, params), THERMAL_DIVIDER),
            (self.commander_module, COMMANDER_DIVIDER),
            (self.docking, POSITION_DIVIDER),
            (self.bays, POSITION_DIVIDER),
            (self.sampler, POSITION_DIVIDER),
            (self.modes, POSITION_DIVIDER),
            (TakeoffGate(bus, params), 1),
            (self.position, POSITION_DIVIDER),
            (self.attitude, 1),
            (self.rate, 1),
            (self.pair, 1),
            (self.allocation, 1),
            (OutputInjection(bus, self.injector), 1),
            (FailureDetection(bus, self.failure_detector), 1),
            (LandDetection(bus, self.land_detector), 1),
        ]
        self.schedule = Schedule(HIL_RATE_HZ, table)
        bus.vehicle_status.subscribe(self.schedule.waker(self.commander_module.name))
        bus.vehicle_status.subscribe(self.schedule.waker(self.modes.name))
        bus.spool.subscribe(self.schedule.waker(self.position.name))
        params.on_change(lambda name, value: self._retune())

    def _retune(self) -> None:
        """Changed gains apply at once, without resetting the controllers' integrators."""
        self.position.retune()
        self.attitude.retune()
        self.rate.retune()
        self.pair.retune()
        self.allocation.retune()

    @property
    def now(self) -> int:
        return self.bus.now

    @property
    def state(self) -> Topic[VehicleState | None]:
        return self.bus.vehicle_state

    @property
    def home(self) -> Topic[Home | None]:
        return self.bus.home

    @property
    def controls(self) -> list[float]:
        """The outputs commanded this step (before injected motor failures)."""
        return self.bus.actuator_controls.latest

    def set_home(self, state: VehicleState) -> None:
        self.commander_module.set_home(state)

    def gcs_heartbeat(self) -> None:
        """A ground station's HEARTBEAT arrived (the data-link-loss failsafe watches these)."""
        self.bus.gcs_heartbeat.publish(self.now)

    def _refresh_conditions(self) -> None:
        """Inputs that arrived since the last step (setpoints, sticks) count for a request now."""
        state = self.bus.vehicle_state.latest
        if state is not None:
            self.commander_module.refresh(self.now, state)

    def heater_duty(self) -> float:
        thermal = self.bus.thermal.latest
        return thermal.duty if thermal is not None else 0.0

    def magnets_powered(self) -> bool:
        """The docking magnets' power output, through an injected latch failure."""
        return self.injector.apply_magnets(self.bus.magnets_powered.latest or self.bus.bay_magnets.latest)

    def step(self, s: SensorStep) -> tuple[list[float], bool]:
        """One HIL step: the motor outputs delivered and whether the vehicle is armed."""
        self.sensor_input.raw = s
        self.schedule.run(s.time_usec)
        return self.bus.actuator_outputs.latest, self.commander.armed
