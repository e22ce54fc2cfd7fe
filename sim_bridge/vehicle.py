"""One simulated Cobot: motors, rotor and drag forces, battery and sensors around a pybullet body.

The body is the report's hemicylindrical shell, its flat docking face at the bottom.
`apply_controls` turns the flight software's normalized motor commands into rotor speeds (first
order toward the DC motor's steady speed at the battery's voltage; a negative command spins the
motor backwards, the propeller then pushing the other way with SIM_PROP_REV of its thrust),
thrust and reaction torque at each rotor, body drag, and the electrical power the rotors,
avionics, heater, sampler and powered docking magnets draw: from the battery, or, latched in a
Home-base bay, from the bay's charger (`sim_bridge.homebase.feed`). Its two temperatures
(`sim_bridge.thermal`) follow from that heat every THERMAL_EVERY steps. `sense` builds the HIL
step from the body's state after pybullet has advanced it, with the electronics' temperature
(HIL_SENSOR), the battery's (BATTERY_STATUS), what the docking face's sensors read and, while
the sampler is powered, what its tip reads of the ground.
"""

from __future__ import annotations

import math

from fsw.core.geo import GeoOrigin
from fsw.core.params import ParamStore
from fsw.core.rotation import (
    Quat, Vec, enu_flu_to_ned_frd, enu_to_ned, flu_to_frd, norm, q_rotate, q_rotate_inv,
)
from hil.contract import (
    HEATER_CHANNEL, NUM_CONTROLS, PEM_CHANNEL, SAMPLER_CHANNEL, BatteryReading, DockSense, GroundSense, SensorStep, TruthState,
)
from sim_bridge.airframe import Airframe, electronics_power
from sim_bridge.battery import Battery
from sim_bridge.ground_map import GroundMap, tip_distance
from sim_bridge.homebase import Bay, charger_limits, feed
from sim_bridge.pem import PEM_COUNT, Dock, PemSpec
from sim_bridge.sensors import SensorSuite
from sim_bridge.thermal import CobotThermal, ThermalSpec
from sim_bridge.world import World

MOTORS = 4
STOPPED_RAD_S = 1e-3  # a motor commanded off that has slowed below this has stopped
THERMAL_EVERY = 25  # steps: 10 Hz at 250 Hz (the model is exact for any step; its time constants are hours)
KELVIN = 273.15


class SimVehicle:
    fixed = False  # a body that moves (the docking model's Docker)

    def __init__(self, sysid: int, world: World, airframe: Airframe, params: ParamStore,
                 origin: GeoOrigin, spawn: Vec, soc: float, ground: GroundMap):
        self.sysid = sysid
        self.world = world
        self.af = airframe
        self.origin = origin
        length, width, height = airframe.size
        self.body = world.add_shell(airframe.mass, length, width, height, spawn, params["SIM_FRICTION"])
        self.battery = Battery(int(params["SIM_BAT_CELLS"]), params["SIM_BAT_CAP"], params["SIM_BAT_R"], soc)
        self.electronics_w = electronics_power(params)
        self.heater_max_w = params["SIM_HEATER_MAX"]
        self.sampler_w = params["SIM_SMP_W"]
        self.thermal = CobotThermal(ThermalSpec.from_params(params))
        self.bay_temp = params["SIM_HB_BAY_T"]
        self.ground = ground
        self.charger = charger_limits(params)
        self.bay: Bay | None = None  # the Home-base bay it is latched in, set by the bridge
        self.heater = 0.0  # duty cycle
        self.sampler_on = False
        self._heat = [0.0, 0.0, 0.0]  # J since the last thermal step: electronics, battery, heater
        self._heat_steps = 0
        self.sensors = SensorSuite(params, origin, seed=int(params["SIM_SEED"]) * 1000 + sysid)
        self.nav_period = 1.0 / params["SIM_NAV_RATE"]
        self.omega = [0.0] * MOTORS
        self.controls = [0.0] * MOTORS
        self.armed = False
        self.pem_powered = False  # the docking magnets: powered releases them
        self.pem_w = Dock(PemSpec(), [True] * PEM_COUNT).power_w()  # what its magnets draw powered
        self.reverse = params["SIM_PROP_REV"]
        self.dock: DockSense | None = None  # what the docking face reads, set by the docking model each step
        self.partner: SimVehicle | None = None  # docked to, set by the docking model
        self.rotor_power = 0.0
        self._prev_vel: Vec = (0.0, 0.0, 0.0)
        self._next_nav = 0.0
        self._next_battery = 0.0
        self.state = world.state(self.body)

    def cut_motors(self) -> None:
        self.controls = [0.0] * MOTORS
        self.armed = False

    def set_controls(self, controls: list[float], armed: bool) -> None:
        self.armed = armed
        self.controls = [min(max(c, -1.0), 1.0) if armed and math.isfinite(c) else 0.0 for c in controls[:MOTORS]]
        if len(controls) == NUM_CONTROLS:  # the auxiliary outputs (a whole frame's) work whether armed or not
            self.pem_powered = controls[PEM_CHANNEL] >= 0.5
            heater = controls[HEATER_CHANNEL]
            self.heater = min(max(heater, 0.0), 1.0) if math.isfinite(heater) else 0.0
            self.sampler_on = controls[SAMPLER_CHANNEL] >= 0.5

    def apply_controls(self, dt: float) -> None:
        af = self.af
        pos, q_enu_flu, vel, _ = self.state
        voltage = self.battery.voltage
        alpha = min(dt / af.tau_motor, 1.0)
        vel_b = q_rotate_inv(q_enu_flu, vel)  # FLU
        axial = vel_b[2]  # climbing along the thrust axis: air enters the disk from above
        edgewise = math.hypot(vel_b[0], vel_b[1])
        thrust = tx = ty = tz = power = 0.0  # FLU body
        omega, controls = self.omega, self.controls
        for i in range(MOTORS):
            u = controls[i]
            target = af.motor_speed(u, voltage) if u >= 0.0 else -af.motor_speed(-u, voltage)
            w = omega[i] + (target - omega[i]) * alpha
            if abs(w) < STOPPED_RAD_S and target == 0.0:
                w = 0.0
            omega[i] = w
            if w == 0.0:
                continue
            f = af.k_t * w * w if w > 0.0 else -self.reverse * af.k_t * w * w
            x_frd, y_frd = af.rotor_xy[i]
            thrust += f
            tx -= y_frd * f  # the rotor at FLU (x, -y, 0) pushing up along z
            ty -= x_frd * f
            tz -= af.spin[i] * af.k_tau * f  # FRD z is down, FLU z is up
            power += af.rotor_power(f, axial, edgewise) if f > 0.0 else af.rotor_power(-f, -axial, edgewise)
        thrust_w = q_rotate(q_enu_flu, (0.0, 0.0, thrust))
        torque_w = q_rotate(q_enu_flu, (tx, ty, tz))
        drag, at = self._drag(pos, q_enu_flu, vel, vel_b)
        if at is pos:
            self.world.apply(self.body, pos, (thrust_w[0] + drag[0], thrust_w[1] + drag[1], thrust_w[2] + drag[2]), torque_w)
        else:
            self.world.apply(self.body, pos, thrust_w, torque_w)
            self.world.apply(self.body, at, drag, (0.0, 0.0, 0.0))
        self.rotor_power = power
        self._power(power, dt)

    def _power(self, rotor_w: float, dt: float) -> None:
        """This step's electrical loads, from the bay's charger or the battery, and their heat."""
        inside_w = self.electronics_w + (self.pem_w if self.pem_powered else 0.0) + (self.sampler_w if self.sampler_on else 0.0)
        heater_w = self.heater * self.heater_max_w
        load_w = rotor_w + inside_w + heater_w
        bay, battery = self.bay, self.battery
        if bay is not None:
            bay.flow = flow = feed(battery, bay.granted_now, load_w, dt, self.charger, bay.books)
            bay.full = flow.full  # a level: a top-up after the pack drained is charging again
            pack_w = flow.pack_heat_w
        else:
            battery.draw(load_w, dt)
            pack_w = battery.current * battery.current * battery.r
        heat = self._heat
        heat[0] += inside_w * dt
        heat[1] += pack_w * dt
        heat[2] += heater_w * dt
        self._heat_steps += 1
        if self._heat_steps >= THERMAL_EVERY:
            span = self._heat_steps * dt
            self.thermal.step(span, heat[0] / span, heat[1] / span, heat[2] / span,
                              self.bay_temp if bay is not None else None)
            self._heat, self._heat_steps = [0.0, 0.0, 0.0], 0

    def _drag(self, pos: Vec, q_enu_flu: Quat, vel: Vec, vel_b: Vec) -> tuple[Vec, Vec]:
        """The body's drag and where it acts: its centre; docked, half the pair's (the two shells
        one cylinder) at the pair's centre, the other half on the partner."""
        af, partner = self.af, self.partner
        cobots, at = 1, pos
        if partner is not None:
            other_pos, other_vel = partner.state[0], partner.state[2]
            at = ((pos[0] + other_pos[0]) / 2, (pos[1] + other_pos[1]) / 2, (pos[2] + other_pos[2]) / 2)
            vel = ((vel[0] + other_vel[0]) / 2, (vel[1] + other_vel[1]) / 2, (vel[2] + other_vel[2]) / 2)
            vel_b = q_rotate_inv(q_enu_flu, vel)
            cobots = 2
        speed = norm(vel)
        if speed <= 1e-6:
            return (0.0, 0.0, 0.0), at
        k = -0.5 * af.cd * af.rho * af.drag_area(vel_b[2] / speed, cobots) * speed / cobots
        return (k * vel[0], k * vel[1], k * vel[2]), at

    def refresh(self) -> None:
        """Read the body's state without sensing (a vehicle whose flight software is gone)."""
        self.state = self.world.state(self.body)

    def sense(self, time_usec: int, dt: float) -> SensorStep:
        self.state = self.world.state(self.body)
        pos, q_enu_flu, vel, ang = self.state
        q = enu_flu_to_ned_frd(q_enu_flu)
        rates = flu_to_frd(q_rotate_inv(q_enu_flu, ang))
        vel_ned = enu_to_ned(vel)
        prev = self._prev_vel
        accel_ned = ((vel_ned[0] - prev[0]) / dt, (vel_ned[1] - prev[1]) / dt, (vel_ned[2] - prev[2]) / dt)
        self._prev_vel = vel_ned
        east, north, up = pos
        lat, lon, alt = self.origin.to_global(north, east, up)
        truth = TruthState(q, rates, lat, lon, alt, vel_ned, accel_ned)
        imu = self.sensors.imu(q, rates, accel_ned, alt, dt)
        imu.temperature_c = self.thermal.t_elec - KELVIN
        t = time_usec * 1e-6
        fix = None
        if t >= self._next_nav:
            self._next_nav = t + self.nav_period
            fix = self.sensors.nav_fix(north, east, up, vel_ned, self.nav_period)
        battery = None
        if t >= self._next_battery:
            self._next_battery = t + self.nav_period
            battery = BatteryReading(self.battery.voltage, self.battery.current, self.thermal.t_bat - KELVIN)
        ground = None
        if self.sampler_on:
            g = self.ground
            ground = GroundSense(tip_distance(up, g.height_at(east, north), self.af.size[2] / 2), g.kind_at(east, north))
        return SensorStep(time_usec, imu, truth, fix, battery, self.dock, ground)
