"""One Cobot's flight software, one pass per simulation step (event-driven by the HIL step).

estimator -> battery -> commander -> navigator (50 Hz) -> position control (50 Hz) -> attitude
and rate control (every step) -> allocation. Every component reads the latest values of the
topics it needs; the MAVLink endpoint reads the same topics to build telemetry.
"""

from __future__ import annotations

import math
from typing import Callable

from fsw.core.bus import Topic
from fsw.core.params import ParamStore
from fsw.cobot.commander import Commander
from fsw.cobot.control.allocation import Mixer, thrust_to_output
from fsw.cobot.control.attitude import AttitudeController
from fsw.cobot.control.position import PositionController, PositionGains
from fsw.cobot.control.rate import RateController, RateGains
from fsw.cobot.estimator import GroundTruthEstimator
from fsw.cobot.land_detector import LandDetector
from fsw.cobot.navigator import Navigator, RtlPhase
from fsw.cobot.power import BatteryEstimator
from fsw.cobot.topics import Battery, Home, LandedState, NavState, VehicleState
from hil.contract import SensorStep

POSITION_DIVIDER = 5  # position control at a fifth of the HIL rate (50 Hz at 250 Hz)
NAV_FIX_TIMEOUT_US = 1_000_000
MOTORS = 4


def rate_gains(p: ParamStore) -> RateGains:
    axes = ("ROLL", "PITCH", "YAW")
    return RateGains(
        p=tuple(p[f"MC_{a}RATE_P"] for a in axes),
        i=tuple(p[f"MC_{a}RATE_I"] for a in axes),
        d=tuple(p[f"MC_{a}RATE_D"] for a in axes),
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
    def __init__(self, params: ParamStore, statustext: Callable[[int, str], None]):
        self.p = params
        self.statustext = statustext
        self.state: Topic[VehicleState | None] = Topic("vehicle_state", None)
        self.battery: Topic[Battery | None] = Topic("battery_status", None)
        self.home: Topic[Home | None] = Topic("home_position", None)
        self.landed_state: Topic[LandedState] = Topic("landed_state", LandedState.ON_GROUND)
        self.estimator = GroundTruthEstimator()
        self.power = BatteryEstimator(params)
        self.commander = Commander(params, statustext)
        self.navigator = Navigator(params)
        self.land_detector = LandDetector(params)
        self._build_controllers()
        params.on_change(lambda name, value: self._retune())
        self.last_fix_usec: int | None = None
        self.last_time: int | None = None
        self.steps = 0
        self.thrust = 0.0
        self.vel_sp_z = 0.0
        self.q_sp = (1.0, 0.0, 0.0, 0.0)
        self.controls = [0.0] * MOTORS
        self._was_armed = False

    def _build_controllers(self) -> None:
        p = self.p
        self.position = PositionController(position_gains(p))
        rate_max = tuple(math.radians(p[f"MC_{a}RATE_MAX"]) for a in ("ROLL", "PITCH", "YAW"))
        self.attitude = AttitudeController((p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"]), p["MC_YAW_WEIGHT"], rate_max)
        self.rate = RateController(rate_gains(p))
        self.mixer = Mixer(rotors(p))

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

    def step(self, s: SensorStep) -> tuple[list[float], bool]:
        now = s.time_usec
        dt = (now - self.last_time) * 1e-6 if self.last_time is not None and now > self.last_time else 0.004
        self.last_time = now
        self.steps += 1
        state = self.estimator.update(s)
        self.state.publish(state)
        if s.battery is not None:
            self.battery.publish(self.power.update(now, s.battery))
        if s.fix is not None:
            self.last_fix_usec = now
        if self.home.latest is None and state.valid:
            self.set_home(state)

        cmd = self.commander
        c = cmd.cond
        c.imu = True
        c.nav_fix = self.last_fix_usec is not None and now - self.last_fix_usec < NAV_FIX_TIMEOUT_US
        c.position = state.valid
        c.home = self.home.latest is not None
        c.battery = self.battery.latest
        c.landed = self.land_detector.landed
        cmd.update(now)
        armed = cmd.armed
        if armed and not self._was_armed:
            self.set_home(state)  # PX4 sets home where it arms
        if not armed and self._was_armed:
            self._reset_control()
        self._was_armed = armed

        if self.navigator.mode is not cmd.nav_state:
            self.navigator.enter(cmd.nav_state, state, self.home.latest)
        landed = self.land_detector.landed
        flying = armed and (not landed or cmd.nav_state is NavState.AUTO_TAKEOFF)
        if not flying:
            self._reset_control()
            self.controls = [0.0] * MOTORS
            self.land_detector.update(state, armed, 0.0, 0.0)
            self._publish_landed(armed)
            return self.controls, armed

        if self.steps % POSITION_DIVIDER == 0 or self.thrust == 0.0:
            self._position_step(state, dt * POSITION_DIVIDER)
        rate_sp = self.attitude.update(state.q, self.q_sp)
        torque = self.rate.update(state.rates, rate_sp, dt, integrate=not landed)
        thrusts = self.mixer.mix(self.thrust, *torque)
        self.controls = [thrust_to_output(t) for t in thrusts]
        self.land_detector.update(state, armed, self.thrust, self.vel_sp_z)
        self._publish_landed(armed)
        return self.controls, armed

    def _position_step(self, state: VehicleState, dt: float) -> None:
        nav = self.navigator
        sp = nav.update(state, self.home.latest, self.land_detector.landed, dt)
        if nav.mode is NavState.AUTO_TAKEOFF and nav.finished:
            self.commander.set_nav_state(NavState.AUTO_LOITER)
            nav.hold_at(nav.goal_xy, nav.goal_z)
            self.statustext(6, "Takeoff complete, holding")
        out = self.position.update(state.pos, state.vel, sp.pos, sp.vel, sp.yaw, dt)
        self.q_sp = out.q_sp
        self.thrust = out.thrust
        self.vel_sp_z = out.vel_sp[2]

    def _reset_control(self) -> None:
        self.position.reset()
        self.rate.reset()
        self.thrust = 0.0
        self.vel_sp_z = 0.0

    def _publish_landed(self, armed: bool) -> None:
        nav_state = self.commander.nav_state
        if self.land_detector.landed:
            value = LandedState.ON_GROUND
        elif nav_state is NavState.AUTO_TAKEOFF:
            value = LandedState.TAKEOFF
        elif nav_state is NavState.AUTO_LAND or (nav_state is NavState.AUTO_RTL and self.navigator.rtl_phase is RtlPhase.LAND):
            value = LandedState.LANDING
        else:
            value = LandedState.IN_AIR
        if value is not self.landed_state.latest:
            self.landed_state.publish(value)
