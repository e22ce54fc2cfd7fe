"""The modules of a Cobot's flight software around its control chain: each wraps one piece of
pure logic (the estimator, the land detector, a controller...), reads its inputs from the bus
and publishes its outputs there. `fsw.cobot.flight` puts them in the schedule table.
"""

from __future__ import annotations

import math

from fsw.core.params import ParamStore
from fsw.core.rotation import q_rotate
from fsw.core.schedule import Module
from fsw.core.mavlink import mav
from fsw.cobot.commander import PAIR_MODES, Commander
from fsw.cobot.control.allocation import Mixer, rotors, sign, thrust_to_output
from fsw.cobot.control.pair import PairMixer, flying_demand
from fsw.cobot.control.attitude import AttitudeController, attitude_controller
from fsw.cobot.control.position import PositionController, position_gains
from fsw.cobot.control.rate import RateController, rate_gains
from fsw.cobot.estimator import Estimator
from fsw.cobot.failure_detector import FailureDetector
from fsw.cobot.failure_injection import FailureInjector
from fsw.cobot.land_detector import LandDetector
from fsw.cobot.manual_control import ManualInput
from fsw.cobot.offboard import OffboardInput
from fsw.cobot.power import BatteryEstimator
from fsw.cobot.topics import (
    AttitudeSetpoint, AttitudeTarget, CobotBus, FailureStatus, Home, LandedState, NavState, PairDemand, PositionSetpoint,
    RateSetpoint, Setpoint, Spool, VehicleState,
)
from hil.contract import SensorStep

LIFTOFF_CLIMB_MPS = 0.1  # a landed vehicle's setpoint must ask for at least this climb to spin up
Z_AXIS = (0.0, 0.0, 1.0)
LEVEL_FOR_TAKEOFF = math.cos(math.radians(30.0))  # a docked pair tilted more lies on its side


class SensorInjection(Module):
    """The HIL step as the flight software sees it: with the injected sensor failures."""
    name = "sensor_injection"

    def __init__(self, bus: CobotBus, injector: FailureInjector):
        self.bus = bus
        self.injector = injector
        self.raw: SensorStep | None = None  # the HIL step being flown

    def update(self, now: int, dt: float) -> None:
        if self.raw is not None:
            self.bus.sensors.publish(self.injector.apply_sensors(self.raw))


class EstimatorModule(Module):
    name = "estimator"

    def __init__(self, bus: CobotBus, estimator: Estimator):
        self.bus = bus
        self.estimator = estimator
        bus.estimator_health.publish(estimator.health)

    def update(self, now: int, dt: float) -> None:
        sensed = self.bus.sensors.latest
        if sensed is not None:
            self.bus.vehicle_state.publish(self.estimator.update(sensed))


class BatteryModule(Module):
    name = "battery_status"

    def __init__(self, bus: CobotBus, power: BatteryEstimator):
        self.bus = bus
        self.power = power

    def update(self, now: int, dt: float) -> None:
        sensed = self.bus.sensors.latest
        if sensed is not None and sensed.battery is not None:
            self.bus.battery.publish(self.power.update(now, sensed.battery))


def wants_liftoff(sp: Setpoint | None, state: VehicleState, hover_thrust: float) -> bool:
    """A landed vehicle spins up only when its setpoint asks to climb (PX4 takeoff handling)."""
    if sp is None:
        return False
    if isinstance(sp, PositionSetpoint):
        return (sp.pos[2] < state.pos[2] - LIFTOFF_CLIMB_MPS or sp.vel[2] < -LIFTOFF_CLIMB_MPS
                or sp.acc[2] < -LIFTOFF_CLIMB_MPS)
    return sp.thrust > 0.5 * hover_thrust


class TakeoffGate(Module):
    """Disarmed, idle on the ground, or flying: the control chain runs only while flying."""
    name = "takeoff"

    def __init__(self, bus: CobotBus, params: ParamStore):
        self.bus = bus
        self.p = params

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        status, state = bus.vehicle_status.latest, bus.vehicle_state.latest
        if not status.armed or status.terminated or state is None:
            spool = Spool.DISARMED
        elif status.nav_state in PAIR_MODES or bus.turtle.latest is not None:
            spool = Spool.GROUND_IDLE  # the pair's own control or the turtle drives the rotors
        elif bus.land_detected.latest and not wants_liftoff(bus.setpoint.latest, state, self.p["MPC_THR_HOVER"]):
            spool = Spool.GROUND_IDLE
        else:
            spool = Spool.FLYING
        if spool is not bus.spool.latest:
            bus.spool.publish(spool)


class PositionControl(Module):
    """The flown mode's setpoint to an attitude target: PX4's position control for a trajectory
    setpoint, passed through for an attitude or rate setpoint."""
    name = "position_control"

    def __init__(self, bus: CobotBus, params: ParamStore):
        self.bus = bus
        self.p = params
        self.controller = PositionController(position_gains(params))
        self._yaw_hold: float | None = None
        self._mode: NavState | None = None
        self._idle = True

    def retune(self) -> None:
        """Apply changed gains without resetting the integrator."""
        integrator = self.controller.vel_int
        self.controller = PositionController(position_gains(self.p))
        self.controller.vel_int = integrator

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        state, sp, target = bus.vehicle_state.latest, bus.setpoint.latest, bus.attitude_target.latest
        mode = bus.vehicle_status.latest.nav_state
        if mode is not self._mode and state is not None:
            self._mode = mode
            self._yaw_hold = state.yaw  # a new mode holds the heading it starts with
        if bus.spool.latest is not Spool.FLYING or state is None or sp is None:
            if not self._idle:
                self._idle = True
                self.controller.reset()
                bus.attitude_target.publish(AttitudeTarget(target.q, 0.0, 0.0, None, None, 0.0))
            return
        self._idle = False
        if isinstance(sp, RateSetpoint):
            bus.attitude_target.publish(AttitudeTarget(target.q, sp.thrust, 0.0, sp.rates, None, 0.0))
        elif isinstance(sp, AttitudeSetpoint):
            bus.attitude_target.publish(AttitudeTarget(sp.q, sp.thrust, sp.yaw_rate, None, None, 0.0))
        else:
            bus.attitude_target.publish(self._position(state, sp, dt))

    def _position(self, state: VehicleState, sp: PositionSetpoint, dt: float) -> AttitudeTarget:
        yaw, yaw_rate_ff = sp.yaw, 0.0
        if math.isnan(yaw):
            hold = self._yaw_hold if self._yaw_hold is not None else state.yaw
            if math.isfinite(sp.yaw_rate):
                hold += sp.yaw_rate * dt
                yaw_rate_ff = sp.yaw_rate
            yaw = hold
        self._yaw_hold = yaw
        out = self.controller.update(state.pos, state.vel, sp.pos, sp.vel, yaw, dt, sp.acc)
        return AttitudeTarget(out.q_sp, out.thrust, yaw_rate_ff, None, out.thrust * q_rotate(out.q_sp, Z_AXIS)[2],
                              out.vel_sp[2])


class AttitudeControl(Module):
    name = "attitude_control"

    def __init__(self, bus: CobotBus, params: ParamStore):
        self.bus = bus
        self.p = params
        self.controller: AttitudeController = attitude_controller(params)

    def retune(self) -> None:
        self.controller = attitude_controller(self.p)

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        state = bus.vehicle_state.latest
        if bus.spool.latest is not Spool.FLYING or state is None:
            return
        target = bus.attitude_target.latest
        rates = target.rates
        if rates is None:
            rates = self.controller.update(state.q, target.q, target.yaw_rate_ff)
        bus.rates_setpoint.publish(rates)


class RateControl(Module):
    name = "rate_control"

    def __init__(self, bus: CobotBus, params: ParamStore):
        self.bus = bus
        self.p = params
        self.controller = RateController(rate_gains(params))
        self._idle = True

    def retune(self) -> None:
        integrator = self.controller.integral
        self.controller = RateController(rate_gains(self.p))
        self.controller.integral = integrator

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        state = bus.vehicle_state.latest
        if bus.spool.latest is not Spool.FLYING or state is None:
            if not self._idle:
                self._idle = True
                self.controller.reset()
            return
        self._idle = False
        # the allocation's saturation of the last step stops the integrator in that direction
        bus.torque_setpoint.publish(self.controller.update(
            state.rates, bus.rates_setpoint.latest, dt, integrate=not bus.land_detected.latest,
            saturation=bus.saturation.latest))


class Allocation(Module):
    """Collective and torques to motor outputs; zero while not flying; the turtle's outputs while it
    turns over on the ground (PX4's allocation takes a direct actuator setpoint the same way).
    Docked, the pair's allocation (control/pair.py) gives this Cobot's share: of the pair's own
    demand (rolling, the base following), or of the control chain's scaled to the pair."""
    name = "control_allocator"

    def __init__(self, bus: CobotBus, params: ParamStore):
        self.bus = bus
        self.p = params
        self.mixer = Mixer(rotors(params), airmode=params["MC_AIRMODE"] > 0)
        self.pair = PairMixer(rotors(params))
        self.idle = [0.0] * self.mixer.motors
        bus.actuator_controls.publish(self.idle)

    def retune(self) -> None:
        self.mixer = Mixer(rotors(self.p), airmode=self.p["MC_AIRMODE"] > 0)
        self.pair = PairMixer(rotors(self.p))

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        state = bus.vehicle_state.latest
        armed = bus.vehicle_status.latest.armed
        turtle = bus.turtle.latest
        if turtle is not None and armed:  # turning over on the ground
            bus.actuator_controls.publish(turtle)
            return
        dock = bus.dock_status.latest
        docked = dock.state == mav.SS_DOCK_STATE_DOCKED
        demand = bus.pair_demand.latest
        if docked and armed and demand is not None:
            self._share(demand, dock.role == mav.SS_DOCK_ROLE_ACTIVE)
            return
        if bus.spool.latest is not Spool.FLYING or state is None:
            if bus.actuator_controls.latest is not self.idle:
                bus.actuator_controls.publish(self.idle)
            return
        torque = bus.torque_setpoint.latest
        collective = self._tilt_compensated(state, bus.attitude_target.latest)
        if docked:  # the top Cobot flying the pair
            thrust, pair_torque = flying_demand(collective, torque, self.p)
            self._share(PairDemand(thrust, pair_torque), dock.role == mav.SS_DOCK_ROLE_ACTIVE)
            return
        thrusts = self.mixer.mix(collective, torque[0], torque[1], torque[2])
        bus.actuator_controls.publish([thrust_to_output(t) for t in thrusts])
        self._saturation(self.mixer.saturation)

    def _share(self, demand: PairDemand, top: bool) -> None:
        forces = self.pair.pair_forces(demand.thrust, demand.torque)
        self.bus.actuator_controls.publish([thrust_to_output(t) for t in self.pair.share(forces, top)])
        t = demand.torque
        self._saturation((sign(t[0]), sign(t[1]), sign(t[2])) if self.pair.saturated else (0, 0, 0))

    def _saturation(self, saturation: tuple[int, int, int]) -> None:
        if saturation != self.bus.saturation.latest:
            self.bus.saturation.publish(saturation)

    def _tilt_compensated(self, state: VehicleState, target: AttitudeTarget) -> float:
        """The collective that gives the position controller's vertical thrust at the attitude the
        vehicle has now, not the one it is turning to: while it rotates between two tilted
        setpoints (a corner of an offboard square) it must not climb."""
        if target.vertical_thrust is None:
            return target.thrust
        up = q_rotate(state.q, Z_AXIS)[2]
        floor = math.cos(math.radians(self.p["MPC_TILTMAX_AIR"]))
        return min(target.vertical_thrust / max(up, floor), self.p["MPC_THR_MAX"])


class OutputInjection(Module):
    """What the motors deliver: the commanded outputs with the injected motor failures."""
    name = "output_injection"

    def __init__(self, bus: CobotBus, injector: FailureInjector):
        self.bus = bus
        self.injector = injector

    def update(self, now: int, dt: float) -> None:
        self.bus.actuator_outputs.publish(self.injector.apply_outputs(self.bus.actuator_controls.latest))


class FailureDetection(Module):
    name = "failure_detector"

    def __init__(self, bus: CobotBus, detector: FailureDetector):
        self.bus = bus
        self.detector = detector
        self._armed = False

    def update(self, now: int, dt: float) -> None:
        bus, fd = self.bus, self.detector
        armed = bus.vehicle_status.latest.armed
        if armed and not self._armed:
            fd.reset()  # PX4 latches failures until the next arming
        self._armed = armed
        state = bus.vehicle_state.latest
        if bus.spool.latest is Spool.FLYING and state is not None:
            fd.update(now, state.q, bus.actuator_controls.latest, bus.actuator_outputs.latest)
        failed = bus.failure.latest
        if failed.attitude is not fd.attitude_failed or failed.motor is not fd.motor_failed:
            bus.failure.publish(FailureStatus(fd.attitude_failed, fd.motor_failed))


class LandDetection(Module):
    name = "land_detector"

    def __init__(self, bus: CobotBus, detector: LandDetector):
        self.bus = bus
        self.detector = detector

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        state, status = bus.vehicle_state.latest, bus.vehicle_status.latest
        if state is None:
            return
        if bus.spool.latest is Spool.FLYING:
            target = bus.attitude_target.latest
            landed = self.detector.update(state, status.armed, target.thrust, target.vel_sp_z)
        else:
            landed = self.detector.update(state, status.armed, 0.0, 0.0)
        if landed is not bus.land_detected.latest:
            bus.land_detected.publish(landed)
        if landed:
            value = LandedState.ON_GROUND
        elif status.nav_state is NavState.AUTO_TAKEOFF:
            value = LandedState.TAKEOFF
        elif bus.nav_landing.latest:
            value = LandedState.LANDING
        else:
            value = LandedState.IN_AIR
        if value is not bus.landed_state.latest:
            bus.landed_state.publish(value)


class CommanderModule(Module):
    """Gathers what the commander decides on from the bus, runs it, and sets home (at the first
    valid estimate and where the vehicle arms, as PX4's commander does)."""
    name = "commander"

    def __init__(self, bus: CobotBus, params: ParamStore, commander: Commander, manual: ManualInput,
                 offboard: OffboardInput):
        self.bus = bus
        self.p = params
        self.commander = commander
        self.manual = manual
        self.offboard = offboard
        self._was_armed = False
        bus.mission_problem.subscribe(self._mission_checked)

    def _mission_checked(self, problem: str) -> None:
        self.commander.cond.mission = not problem

    def update(self, now: int, dt: float) -> None:
        state = self.bus.vehicle_state.latest
        if state is None:
            return
        if self.bus.home.latest is None and state.valid:
            self.set_home(state)
        self.refresh(now, state)
        cmd = self.commander
        cmd.update(now)
        if cmd.armed and not self._was_armed:
            self.set_home(state)
        self._was_armed = cmd.armed

    def set_home(self, state: VehicleState) -> None:
        self.bus.home.publish(Home(state.pos, state.lat, state.lon, state.alt, state.yaw))

    def refresh(self, now: int, state: VehicleState) -> None:
        """The commander's conditions and failsafe flags from the latest topics."""
        bus, p = self.bus, self.p
        c, f = self.commander.cond, self.commander.flags
        health = bus.estimator_health.latest
        c.imu = health.gyro and health.accel
        c.rates = health.gyro
        c.attitude = health.attitude
        c.altitude = health.altitude
        c.nav_fix = health.fix
        c.position = state.valid and health.position
        c.home = bus.home.latest is not None
        c.battery = bus.battery.latest
        c.landed = bus.land_detected.latest
        dock = bus.dock_status.latest
        docked = dock.state == mav.SS_DOCK_STATE_DOCKED
        c.docked_top = docked and dock.role == mav.SS_DOCK_ROLE_ACTIVE
        c.docked_base = docked and dock.role == mav.SS_DOCK_ROLE_BASE
        c.level = not (c.docked_top and c.landed) or q_rotate(state.q, Z_AXIS)[2] > LEVEL_FOR_TAKEOFF
        c.manual = self.manual.fresh(now)
        c.offboard = self.offboard.fresh(now)
        heartbeat = bus.gcs_heartbeat.latest
        f.gcs_connection_lost = heartbeat >= 0 and now - heartbeat > p["COM_DL_LOSS_T"] * 1e6
        f.manual_control_lost = not c.manual
        f.offboard_signal_lost = not c.offboard
        f.battery_warning = c.battery.warning if c.battery is not None and c.battery.remaining >= 0 else 0
        f.geofence_breached = self._outside_geofence(state)
        failed = bus.failure.latest
        f.fd_critical_failure = failed.attitude
        f.fd_motor_failure = failed.motor
        thermal = bus.thermal.latest
        f.too_cold = thermal is not None and thermal.cold

    def _outside_geofence(self, state: VehicleState) -> bool:
        """PX4's geofence cylinder around home: GF_MAX_HOR_DIST and GF_MAX_VER_DIST (0: off)."""
        home, p = self.bus.home.latest, self.p
        if home is None or not state.valid:
            return False
        hor, ver = p["GF_MAX_HOR_DIST"], p["GF_MAX_VER_DIST"]
        return (hor > 0 and math.dist(state.pos[:2], home.pos[:2]) > hor) or (ver > 0 and home.pos[2] - state.pos[2] > ver)
