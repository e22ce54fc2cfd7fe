"""One Cobot's flight software, one pass per simulation step (event-driven by the HIL step).

failure injection (sensors) -> estimator -> battery -> commander and failsafes -> setpoint of the
mode flown (navigator, offboard or sticks; 50 Hz) -> position control (50 Hz) -> attitude and
rate control (every step) -> allocation -> failure injection (motors) -> failure detector.
Every component reads the latest values of the topics it needs; the MAVLink endpoint reads the
same topics to build telemetry.
"""

from __future__ import annotations

import math
from typing import Callable

from fsw.core.bus import Topic
from fsw.core.params import ParamStore
from fsw.cobot.comm_chain import chain_problem, station
from fsw.cobot.commander import Answer, Commander
from fsw.cobot.control.allocation import Mixer, thrust_to_output
from fsw.cobot.control.attitude import AttitudeController
from fsw.cobot.control.position import PositionController, PositionGains
from fsw.cobot.control.rate import RateController, RateGains
from fsw.cobot.estimator import Estimator
from fsw.cobot.failsafe import MANUAL_MODES
from fsw.cobot.failure_detector import FailureDetector
from fsw.cobot.failure_injection import FailureInjector
from fsw.cobot.land_detector import LandDetector
from fsw.cobot.manual_control import ManualFlight, ManualInput, Sticks
from fsw.cobot.mission_runner import mission_problem
from fsw.cobot.navigator import Navigator
from fsw.cobot.offboard import OffboardInput
from fsw.cobot.power import BatteryEstimator
from fsw.cobot.topics import (
    AttitudeSetpoint, Battery, Home, LandedState, NavState, PositionSetpoint, RateSetpoint, VehicleState,
)
from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_TEMPORARILY_REJECTED
from fsw.core.rotation import q_rotate
from hil.contract import SensorStep

POSITION_DIVIDER = 5  # position control at a fifth of the HIL rate (50 Hz at 250 Hz)
COMMANDER_DIVIDER = 5  # commander and failsafes at 50 Hz too (requests between steps refresh at once)
MOTORS = 4
LIFTOFF_CLIMB_MPS = 0.1  # a landed vehicle's setpoint must ask for at least this climb to spin up
CENTRED = Sticks()
Z_AXIS = (0.0, 0.0, 1.0)

Setpoint = PositionSetpoint | AttitudeSetpoint | RateSetpoint


def per_axis(p: ParamStore, name: str) -> tuple[float, float, float]:
    """The roll, pitch and yaw parameters of a pattern such as "MC_{}RATE_P"."""
    return float(p[name.format("ROLL")]), float(p[name.format("PITCH")]), float(p[name.format("YAW")])


def rate_gains(p: ParamStore) -> RateGains:
    return RateGains(
        p=per_axis(p, "MC_{}RATE_P"),
        i=per_axis(p, "MC_{}RATE_I"),
        d=per_axis(p, "MC_{}RATE_D"),
        int_lim=(p["MC_RR_INT_LIM"], p["MC_PR_INT_LIM"], p["MC_YR_INT_LIM"]),
    )


def position_gains(p: ParamStore) -> PositionGains:
    return PositionGains(
        pos_p=(p["MPC_XY_P"], p["MPC_XY_P"], p["MPC_Z_P"]),
        vel_p=(p["MPC_XY_VEL_P_ACC"], p["MPC_XY_VEL_P_ACC"], p["MPC_Z_VEL_P_ACC"]),
        vel_i=(p["MPC_XY_VEL_I_ACC"], p["MPC_XY_VEL_I_ACC"], p["MPC_Z_VEL_I_ACC"]),
        vel_d=(p["MPC_XY_VEL_D_ACC"], p["MPC_XY_VEL_D_ACC"], p["MPC_Z_VEL_D_ACC"]),
        vel_max_xy=p["MPC_XY_VEL_MAX"], vel_max_up=p["MPC_Z_VEL_MAX_UP"], vel_max_down=p["MPC_Z_VEL_MAX_DN"],
        tilt_max=math.radians(p["MPC_TILTMAX_AIR"]), hover_thrust=p["MPC_THR_HOVER"],
        thr_min=p["MPC_THR_MIN"], thr_max=p["MPC_THR_MAX"], gravity=p["SS_GRAVITY"],
    )


def rotors(p: ParamStore) -> list[tuple[float, float, float]]:
    return [(p[f"CA_ROTOR{i}_PX"], p[f"CA_ROTOR{i}_PY"], p[f"CA_ROTOR{i}_KM"]) for i in range(MOTORS)]


class FlightSoftware:
    def __init__(self, params: ParamStore, statustext: Callable[[int, str], None], seed: int = 0):
        self.p = params
        self.statustext = statustext
        self.state: Topic[VehicleState | None] = Topic("vehicle_state", None)
        self.battery: Topic[Battery | None] = Topic("battery_status", None)
        self.home: Topic[Home | None] = Topic("home_position", None)
        self.landed_state: Topic[LandedState] = Topic("landed_state", LandedState.ON_GROUND)
        self.estimator = Estimator(params)
        self.injector = FailureInjector(params, seed)
        self.power = BatteryEstimator(params)
        self.commander = Commander(params, statustext, self._refresh_conditions)
        self.navigator = Navigator(params)
        self.manual = ManualInput(params)
        self.manual_flight = ManualFlight(params)
        self.offboard = OffboardInput(params)
        self.land_detector = LandDetector(params)
        self.failure_detector = FailureDetector(params)
        self._build_controllers()
        params.on_change(lambda name, value: self._retune())
        self.last_gcs_heartbeat: int | None = None
        self.mission_problem = "no mission"  # why the stored mission cannot be flown ('' when it can)
        self._mission_home: Home | None = None  # the home the feasibility was checked against
        self.last_time: int | None = None
        self.steps = 0
        self.setpoint: Setpoint | None = None  # what the flown mode asks for (telemetry and logs)
        self.thrust = 0.0
        self.vertical_thrust: float | None = None  # set in position-controlled modes
        self.vel_sp_z = 0.0
        self.q_sp = (1.0, 0.0, 0.0, 0.0)
        self.rate_sp: tuple[float, float, float] | None = None  # set when the mode commands body rates
        self.yaw_rate_ff = 0.0
        self.controls = [0.0] * MOTORS
        self._yaw_hold: float | None = None
        self._flown: NavState | None = None
        self._was_armed = False

    def _build_controllers(self) -> None:
        p = self.p
        self.position = PositionController(position_gains(p))
        roll, pitch, yaw = per_axis(p, "MC_{}RATE_MAX")
        rate_max = (math.radians(roll), math.radians(pitch), math.radians(yaw))
        self.attitude = AttitudeController((p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"]), p["MC_YAW_WEIGHT"], rate_max)
        self.rate = RateController(rate_gains(p))
        self.mixer = Mixer(rotors(p), airmode=p["MC_AIRMODE"] > 0)

    def _retune(self) -> None:
        """Apply changed gains without resetting the controllers' integrators."""
        integrators = (self.position.vel_int, self.rate.integral)
        self._build_controllers()
        self.position.vel_int, self.rate.integral = integrators

    @property
    def now(self) -> int:
        return self.last_time or 0

    def set_home(self, state: VehicleState) -> None:
        self.home.publish(Home(state.pos, state.lat, state.lon, state.alt, state.yaw))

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
        if self.commander.nav_state is NavState.AUTO_MISSION and self.state.latest is not None:
            self.navigator.enter(NavState.AUTO_MISSION, self.state.latest, self.home.latest)

    def _check_mission(self) -> None:
        """PX4's feasibility check, against the current home, whenever the mission or home changes."""
        self._mission_home = self.home.latest
        self.mission_problem = mission_problem(self.navigator.mission.items, self.home.latest, self.p["MIS_DIST_1WP"])
        self.commander.cond.mission = not self.mission_problem

    def gcs_heartbeat(self) -> None:
        """A ground station's HEARTBEAT arrived (the data-link-loss failsafe watches these)."""
        self.last_gcs_heartbeat = self.now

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
        state = self.state.latest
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
        home, state = self.home.latest, self.state.latest
        assert home is not None and state is not None, "checked by _refuse_unless_flying"
        entrance, _ = self._local(lat, lon, home.alt)
        plan = station(entrance, heading, int(place), spacing, approach)
        self.navigator.follow(state, list(plan.route), home.pos[2] - altitude)
        return Answer(RESULT_ACCEPTED, f"Comm chain: station {int(place)} at {plan.depth:.0f} m")

    def _refuse_unless_flying(self, what: str) -> Answer | None:
        """Commands that move a flying vehicle need its position, home and the vehicle in the air."""
        state, home = self.state.latest, self.home.latest
        if state is None or home is None or not state.valid:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"{what} denied: no position estimate")
        if not self.commander.armed or self.land_detector.landed:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"{what} denied: not flying")
        return None

    def _refuse_unless_holding(self, what: str, change_mode: bool) -> Answer | None:
        """Such commands fly in HOLD: switch there when allowed (PX4's CHANGE_MODE flag)."""
        cmd = self.commander
        if cmd.nav_state is NavState.AUTO_LOITER:
            return None
        if not change_mode:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"{what} denied: not in HOLD")
        answer = cmd.request_mode(NavState.AUTO_LOITER)
        if not answer.ok:
            return answer
        state = self.state.latest
        assert state is not None, "checked by _refuse_unless_flying"
        self._follow_mode(state)
        return None

    def _local(self, lat: float, lon: float, alt: float) -> tuple[tuple[float, float], float]:
        """Local (north, east) and down of a global position, through home's geodetic origin."""
        home = self.home.latest
        assert home is not None, "checked by _refuse_unless_flying"
        north, east, up = GeoOrigin(home.lat, home.lon, home.alt).to_local(lat, lon, alt)
        return (home.pos[0] + north, home.pos[1] + east), home.pos[2] - up

    # --- the step ----------------------------------------------------------------------------
    def step(self, s: SensorStep) -> tuple[list[float], bool]:
        now = s.time_usec
        dt = (now - self.last_time) * 1e-6 if self.last_time is not None and now > self.last_time else 0.004
        self.last_time = now
        self.steps += 1
        sensed = self.injector.apply_sensors(s)
        state = self.estimator.update(sensed)
        self.state.publish(state)
        if sensed.battery is not None:
            self.battery.publish(self.power.update(now, sensed.battery))
        if self.home.latest is None and state.valid:
            self.set_home(state)

        cmd = self.commander
        if self.steps % COMMANDER_DIVIDER == 0 or self.steps == 1:
            self._update_conditions(now, state)
            cmd.update(now)
        armed = cmd.armed and not cmd.terminated
        if cmd.armed and not self._was_armed:
            self.set_home(state)  # PX4 sets home where it arms
            self.failure_detector.reset()
        if not armed and self._was_armed:
            self._reset_control()
        self._was_armed = cmd.armed
        if self._flown is not cmd.nav_state:
            self._follow_mode(state)

        landed = self.land_detector.landed
        if armed and (self.steps % POSITION_DIVIDER == 0 or self.thrust == 0.0):
            self._setpoint_step(state, now, dt * POSITION_DIVIDER if self.thrust else dt)
        if not armed or (landed and not self._wants_liftoff(state)):
            self._reset_control()
            self.controls = [0.0] * MOTORS
            self.land_detector.update(state, cmd.armed, 0.0, 0.0)
            self._publish_landed()
            return self.injector.apply_outputs(self.controls), cmd.armed

        rate_sp = self.rate_sp if self.rate_sp is not None else self.attitude.update(state.q, self.q_sp, self.yaw_rate_ff)
        torque = self.rate.update(state.rates, rate_sp, dt, integrate=not landed, saturation=self.mixer.saturation)
        thrusts = self.mixer.mix(self._tilt_compensated(state), *torque)
        self.controls = [thrust_to_output(t) for t in thrusts]
        delivered = self.injector.apply_outputs(self.controls)
        self.failure_detector.update(now, state.q, self.controls, delivered)
        self.land_detector.update(state, armed, self.thrust, self.vel_sp_z)
        self._publish_landed()
        return delivered, cmd.armed

    def _refresh_conditions(self) -> None:
        """Inputs that arrived since the last step (setpoints, sticks) count for a request now."""
        if self.state.latest is not None:
            self._update_conditions(self.now, self.state.latest)

    def _update_conditions(self, now: int, state: VehicleState) -> None:
        cmd = self.commander
        c, f = cmd.cond, cmd.flags
        health = self.estimator.health
        c.imu = health.gyro and health.accel
        c.rates = health.gyro
        c.attitude = health.attitude
        c.altitude = health.altitude
        c.nav_fix = health.fix
        c.position = state.valid and health.position
        c.home = self.home.latest is not None
        c.battery = self.battery.latest
        c.landed = self.land_detector.landed
        c.manual = self.manual.fresh(now)
        c.offboard = self.offboard.fresh(now)
        if self._mission_home is not self.home.latest:
            self._check_mission()
        p = self.p
        f.gcs_connection_lost = self.last_gcs_heartbeat is not None and now - self.last_gcs_heartbeat > p["COM_DL_LOSS_T"] * 1e6
        f.manual_control_lost = not c.manual
        f.offboard_signal_lost = not c.offboard
        f.battery_warning = c.battery.warning if c.battery is not None and c.battery.remaining >= 0 else 0
        f.geofence_breached = self._outside_geofence(state)
        f.fd_critical_failure = self.failure_detector.attitude_failed
        f.fd_motor_failure = self.failure_detector.motor_failed

    def _outside_geofence(self, state: VehicleState) -> bool:
        """PX4's geofence cylinder around home: GF_MAX_HOR_DIST and GF_MAX_VER_DIST (0: off)."""
        home, p = self.home.latest, self.p
        if home is None or not state.valid:
            return False
        hor, ver = p["GF_MAX_HOR_DIST"], p["GF_MAX_VER_DIST"]
        return (hor > 0 and math.dist(state.pos[:2], home.pos[:2]) > hor) or (ver > 0 and home.pos[2] - state.pos[2] > ver)

    def _follow_mode(self, state: VehicleState) -> None:
        """The commander switched the flown mode: the part that flies it starts from here."""
        mode = self.commander.nav_state
        self._flown = mode
        self._yaw_hold = state.yaw
        if mode in MANUAL_MODES:
            self.manual_flight.enter(mode, state)
        elif mode is not NavState.OFFBOARD:
            self.navigator.enter(mode, state, self.home.latest)

    def _setpoint_step(self, state: VehicleState, now: int, dt: float) -> None:
        mode = self.commander.nav_state
        if mode in MANUAL_MODES:
            sp = self.manual_flight.update(mode, self.manual.sticks or CENTRED, state, dt)
        elif mode is NavState.OFFBOARD and self.offboard.setpoint is not None:
            sp = self.offboard.setpoint
        else:
            sp = self._navigate(state, now, dt)
        self.setpoint = sp
        self.rate_sp = None
        self.yaw_rate_ff = 0.0
        self.vertical_thrust = None
        if isinstance(sp, RateSetpoint):
            self.rate_sp, self.thrust, self.vel_sp_z = sp.rates, sp.thrust, 0.0
        elif isinstance(sp, AttitudeSetpoint):
            self.q_sp, self.thrust, self.yaw_rate_ff, self.vel_sp_z = sp.q, sp.thrust, sp.yaw_rate, 0.0
        else:
            self._position_step(state, sp, dt)

    def _navigate(self, state: VehicleState, now: int, dt: float) -> PositionSetpoint:
        nav, cmd = self.navigator, self.commander
        sp = nav.update(state, self.home.latest, self.land_detector.landed, dt, now)
        if nav.wants_rtl:
            nav.wants_rtl = False
            cmd.set_intended(NavState.AUTO_RTL)
            self.statustext(6, "Mission finished, returning")
        elif nav.mode is NavState.AUTO_TAKEOFF and nav.finished:
            cmd.set_intended(NavState.AUTO_LOITER)
            nav.hold_at(nav.goal_xy, nav.goal_z)
            self._flown = cmd.nav_state
            self.statustext(6, "Takeoff complete, holding")
        return sp

    def _position_step(self, state: VehicleState, sp: PositionSetpoint, dt: float) -> None:
        yaw = sp.yaw
        if math.isnan(yaw):
            hold = self._yaw_hold if self._yaw_hold is not None else state.yaw
            if math.isfinite(sp.yaw_rate):
                hold += sp.yaw_rate * dt
                self.yaw_rate_ff = sp.yaw_rate
            yaw = hold
        self._yaw_hold = yaw
        out = self.position.update(state.pos, state.vel, sp.pos, sp.vel, yaw, dt, sp.acc)
        self.q_sp = out.q_sp
        self.thrust = out.thrust
        self.vel_sp_z = out.vel_sp[2]
        self.vertical_thrust = out.thrust * q_rotate(out.q_sp, Z_AXIS)[2]

    def _tilt_compensated(self, state: VehicleState) -> float:
        """The collective that gives the position controller's vertical thrust at the attitude the
        vehicle has now, not the one it is turning to: while it rotates between two tilted
        setpoints (a corner of an offboard square) it must not climb."""
        if self.vertical_thrust is None:
            return self.thrust
        up = q_rotate(state.q, Z_AXIS)[2]
        floor = math.cos(math.radians(self.p["MPC_TILTMAX_AIR"]))
        return min(self.vertical_thrust / max(up, floor), self.p["MPC_THR_MAX"])

    def _wants_liftoff(self, state: VehicleState) -> bool:
        """A landed vehicle spins up only when its setpoint asks to climb (PX4 takeoff handling)."""
        sp = self.setpoint
        if sp is None:
            return False
        if isinstance(sp, PositionSetpoint):
            return (sp.pos[2] < state.pos[2] - LIFTOFF_CLIMB_MPS or sp.vel[2] < -LIFTOFF_CLIMB_MPS
                    or sp.acc[2] < -LIFTOFF_CLIMB_MPS)
        return sp.thrust > 0.5 * self.p["MPC_THR_HOVER"]

    def _reset_control(self) -> None:
        self.position.reset()
        self.rate.reset()
        self.thrust = 0.0
        self.vel_sp_z = 0.0

    def _publish_landed(self) -> None:
        nav_state = self.commander.nav_state
        if self.land_detector.landed:
            value = LandedState.ON_GROUND
        elif nav_state is NavState.AUTO_TAKEOFF:
            value = LandedState.TAKEOFF
        elif self.navigator.landing and nav_state is self.navigator.mode:
            value = LandedState.LANDING
        else:
            value = LandedState.IN_AIR
        if value is not self.landed_state.latest:
            self.landed_state.publish(value)
