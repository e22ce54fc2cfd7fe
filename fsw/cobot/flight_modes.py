"""The flown mode's setpoint: the navigator's auto modes, the sticks' manual modes or offboard.

The module follows the commander's navigation state, publishes the setpoint of the mode flown
(trajectory, attitude or body rates) and whether an auto mode is landing, checks the stored
mission against home (PX4's feasibility check), and takes the commands that move a flying
vehicle (reposition, comm chain). A mode switch of its own (takeoff done, mission finished)
goes to the commander (`set_intended`), where PX4's navigator sends a vehicle_command.
"""

from __future__ import annotations

import math
from typing import Callable

from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_TEMPORARILY_REJECTED, Answer
from fsw.core.params import ParamStore
from fsw.core.schedule import Module
from fsw.cobot.comm_chain import chain_problem, station
from fsw.cobot.commander import PAIR_MODES, Commander
from fsw.cobot.failsafe import MANUAL_MODES
from fsw.cobot.manual_control import ManualFlight, ManualInput, Sticks
from fsw.cobot.mission_runner import mission_problem
from fsw.cobot.navigator import Navigator
from fsw.cobot.offboard import OffboardInput
from fsw.cobot.topics import CobotBus, Home, NavState, PositionSetpoint, VehicleState

CENTRED = Sticks()


class FlightModes(Module):
    name = "flight_mode_manager"

    def __init__(self, bus: CobotBus, params: ParamStore, commander: Commander, manual: ManualInput,
                 offboard: OffboardInput, statustext: Callable[[int, str], None]):
        self.bus = bus
        self.p = params
        self.commander = commander
        self.manual = manual
        self.offboard = offboard
        self.statustext = statustext
        self.navigator = Navigator(params)
        self.manual_flight = ManualFlight(params)
        self._flown: NavState | None = None
        self._mission_home: Home | None = None  # the home the feasibility was checked against
        self._docking = False  # flying the docking module's setpoint

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        state = bus.vehicle_state.latest
        if state is None:
            return
        if self._mission_home is not bus.home.latest:
            self._check_mission()
        status = bus.vehicle_status.latest
        if self._flown is not status.nav_state:
            self.follow(state)
        if status.armed and status.nav_state not in PAIR_MODES:  # the pair module drives those
            bus.setpoint.publish(self._setpoint(status.nav_state, state, now, dt))
        elif bus.setpoint.latest is not None and status.nav_state in PAIR_MODES:
            bus.setpoint.publish(None)
        landing = self.navigator.landing and bus.vehicle_status.latest.nav_state is self.navigator.mode
        if landing is not bus.nav_landing.latest:
            bus.nav_landing.publish(landing)

    def follow(self, state: VehicleState) -> None:
        """The commander switched the flown mode: the part that flies it starts from here."""
        mode = self.bus.vehicle_status.latest.nav_state
        self._flown = mode
        if mode in MANUAL_MODES:
            self.manual_flight.enter(mode, state)
        elif mode is not NavState.OFFBOARD and mode not in PAIR_MODES:
            self.navigator.enter(mode, state, self.bus.home.latest)

    def _setpoint(self, mode: NavState, state: VehicleState, now: int, dt: float):
        dock = self.bus.dock_setpoint.latest
        if mode is NavState.AUTO_LOITER and dock is not None:
            self._docking = True
            return dock
        if self._docking:  # the manoeuvre ended: hold where it left the vehicle
            self._docking = False
            if mode is NavState.AUTO_LOITER:
                self.navigator.enter(mode, state, self.bus.home.latest)
        if mode in MANUAL_MODES:
            return self.manual_flight.update(mode, self.manual.sticks or CENTRED, state, dt)
        if mode is NavState.OFFBOARD and self.offboard.setpoint is not None:
            return self.offboard.setpoint
        return self._navigate(state, now, dt)

    def _navigate(self, state: VehicleState, now: int, dt: float) -> PositionSetpoint:
        nav = self.navigator
        sp = nav.update(state, self.bus.home.latest, self.bus.land_detected.latest, dt, now)
        if nav.wants_rtl:
            nav.wants_rtl = False
            self.commander.set_intended(NavState.AUTO_RTL)
            self.statustext(6, "Mission finished, returning")
        elif nav.mode is NavState.AUTO_TAKEOFF and nav.finished:
            self.commander.set_intended(NavState.AUTO_LOITER)
            nav.hold_at(nav.goal_xy, nav.goal_z)
            self._flown = self.bus.vehicle_status.latest.nav_state
            self.statustext(6, "Takeoff complete, holding")
        return sp

    # --- the mission ------------------------------------------------------------------------
    def load_mission(self, items, current: int, items_changed: bool) -> None:
        """The stored mission changed (upload, clear, set current)."""
        runner = self.navigator.mission
        if not items_changed and runner.current == current:
            return  # the store echoing the runner's own progress
        if items_changed:
            runner.load(items, current)
            self._check_mission()
        else:
            runner.set_current(current)
        state = self.bus.vehicle_state.latest
        if self.bus.vehicle_status.latest.nav_state is NavState.AUTO_MISSION and state is not None:
            self.navigator.enter(NavState.AUTO_MISSION, state, self.bus.home.latest)

    def _check_mission(self) -> None:
        """PX4's feasibility check, against the current home, whenever the mission or home changes."""
        home = self._mission_home = self.bus.home.latest
        problem = mission_problem(self.navigator.mission.items, home, self.p["MIS_DIST_1WP"])
        if problem != self.bus.mission_problem.latest:
            self.bus.mission_problem.publish(problem)

    # --- commands that need the vehicle's state ----------------------------------------------
    def reposition(self, lat: float, lon: float, alt: float, yaw: float, change_mode: bool) -> Answer:
        """DO_REPOSITION (MAVSDK goto_location): loiter at a global point (NaN: keep that axis)."""
        refused = self._refuse_unless_flying("Reposition")
        if refused is not None:
            return refused
        if not all(math.isnan(v) or math.isfinite(v) for v in (lat, lon, alt, yaw)):
            return Answer(RESULT_DENIED, "Reposition denied: infinite coordinate")
        if not (math.isnan(lat) or -90 <= lat <= 90) or not (math.isnan(lon) or -180 <= lon <= 180):
            return Answer(RESULT_DENIED, "Reposition denied: latitude or longitude out of range")
        refused = self._refuse_unless_holding("Reposition", change_mode)
        if refused is not None:
            return refused
        state = self.bus.vehicle_state.latest
        assert state is not None, "checked by _refuse_unless_flying"
        xy, z = self._local(state.lat if math.isnan(lat) else lat, state.lon if math.isnan(lon) else lon,
                            state.alt if math.isnan(alt) else alt)
        self.navigator.reposition(state, xy, z, yaw)
        return Answer(RESULT_ACCEPTED)

    def comm_chain(self, lat: float, lon: float, place: float, spacing: float, altitude: float, heading: float,
                   approach: float) -> Answer:
        """MAV_CMD_SS_COMM_CHAIN: fly to station `place` of a relay chain into a cave and hold there."""
        refused = self._refuse_unless_flying("Comm chain")
        if refused is not None:
            return refused
        problem = chain_problem(place, spacing, altitude, heading, approach)
        if not problem and not (-90 <= lat <= 90 and -180 <= lon <= 180):
            problem = "entrance latitude or longitude out of range"
        if problem:
            return Answer(RESULT_DENIED, f"Comm chain denied: {problem}")
        refused = self._refuse_unless_holding("Comm chain", change_mode=True)
        if refused is not None:
            return refused
        home, state = self.bus.home.latest, self.bus.vehicle_state.latest
        assert home is not None and state is not None, "checked by _refuse_unless_flying"
        entrance, _ = self._local(lat, lon, home.alt)
        plan = station(entrance, heading, int(place), spacing, approach)
        self.navigator.follow(state, list(plan.route), home.pos[2] - altitude)
        return Answer(RESULT_ACCEPTED, f"Comm chain: station {int(place)} at {plan.depth:.0f} m")

    def _refuse_unless_flying(self, what: str) -> Answer | None:
        """Commands that move a flying vehicle need its position, home and the vehicle in the air."""
        state, home = self.bus.vehicle_state.latest, self.bus.home.latest
        if state is None or home is None or not state.valid:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"{what} denied: no position estimate")
        if not self.bus.vehicle_status.latest.armed or self.bus.land_detected.latest:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"{what} denied: not flying")
        return None

    def _refuse_unless_holding(self, what: str, change_mode: bool) -> Answer | None:
        """Such commands fly in HOLD: switch there when allowed (PX4's CHANGE_MODE flag)."""
        if self.bus.vehicle_status.latest.nav_state is NavState.AUTO_LOITER:
            return None
        if not change_mode:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"{what} denied: not in HOLD")
        answer = self.commander.request_mode(NavState.AUTO_LOITER)
        if not answer.ok:
            return answer
        state = self.bus.vehicle_state.latest
        assert state is not None, "checked by _refuse_unless_flying"
        self.follow(state)
        return None

    def _local(self, lat: float, lon: float, alt: float) -> tuple[tuple[float, float], float]:
        """Local (north, east) and down of a global position, through home's geodetic origin."""
        home = self.bus.home.latest
        assert home is not None, "checked by _refuse_unless_flying"
        north, east, up = GeoOrigin(home.lat, home.lon, home.alt).to_local(lat, lon, alt)
        return (home.pos[0] + north, home.pos[1] + east), home.pos[2] - up
