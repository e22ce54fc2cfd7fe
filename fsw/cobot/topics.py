"""Typed messages of a Cobot's topic bus (the uORB topics of this flight software)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum

from fsw.core.bus import Topic
from fsw.core.mavlink import mav
from hil.contract import SensorStep

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


# The dataclasses built every step spell out their __init__: compiled with mypyc, the one a dataclass
# generates runs interpreted (0.33 us a call, this 0.04).
@dataclass(slots=True)
class VehicleState:
    """The estimator's output: local NED state around the local origin, plus global position."""
    time_usec: int
    pos: Vec
    vel: Vec
    q: Quat
    rates: Vec
    yaw: float
    lat: float
    lon: float
    alt: float
    valid: bool

    def __init__(self, time_usec: int, pos: Vec, vel: Vec, q: Quat, rates: Vec, yaw: float, lat: float, lon: float,
                 alt: float, valid: bool) -> None:
        self.time_usec = time_usec
        self.pos = pos
        self.vel = vel
        self.q = q
        self.rates = rates
        self.yaw = yaw
        self.lat = lat
        self.lon = lon
        self.alt = alt
        self.valid = valid


@dataclass(slots=True)
class Home:
    pos: Vec
    lat: float
    lon: float
    alt: float
    yaw: float


@dataclass(slots=True)
class Battery:
    voltage: float
    current: float  # A, negative while charging
    consumed_mah: float  # since boot: falls while charging
    remaining: float  # 0..1, -1 unknown
    warning: int  # MAV_BATTERY_CHARGE_STATE of the level (OK .. EMERGENCY), what the failsafe reads
    temperature: float  # degC, NaN unknown
    charging: bool

    def __init__(self, voltage: float, current: float, consumed_mah: float, remaining: float, warning: int,
                 temperature: float = float("nan"), charging: bool = False) -> None:
        self.voltage = voltage
        self.current = current
        self.consumed_mah = consumed_mah
        self.remaining = remaining
        self.warning = warning
        self.temperature = temperature
        self.charging = charging


@dataclass(slots=True)
class EstimatorHealth:
    """Each sensor flag: its data is fresh, at its rate, not stuck and passing its checks."""
    gyro: bool = False
    accel: bool = False
    mag: bool = False
    baro: bool = False
    fix: bool = False
    attitude: bool = False  # initialised and the gyro healthy: PX4 fails safe without it
    altitude: bool = False  # the fix or the barometer fused within EKF2_NOAID_TOUT
    position: bool = False  # the fix fused within EKF2_NOAID_TOUT (PX4's dead-reckoning limit)


class LandedState(IntEnum):
    ON_GROUND = mav.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mav.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mav.MAV_LANDED_STATE_TAKEOFF
    LANDING = mav.MAV_LANDED_STATE_LANDING


SS_MAIN_MODE = 16  # custom main mode of the Shapeshifter's own modes


class NavState(Enum):
    """PX4 navigation states this flight software flies."""
    MANUAL = "manual"
    ALTCTL = "altctl"
    POSCTL = "posctl"
    AUTO_READY = "auto ready"
    AUTO_TAKEOFF = "auto takeoff"
    AUTO_LOITER = "auto loiter"
    AUTO_MISSION = "auto mission"
    AUTO_RTL = "auto rtl"
    AUTO_LAND = "auto land"
    DESCEND = "descend"  # land without a position estimate (failsafe only)
    ACRO = "acro"
    OFFBOARD = "offboard"
    STABILIZED = "stabilized"
    ROLL = "roll"  # the dialect's: a docked pair rolling, driven through its top Cobot
    PAIR_FOLLOW = "pair follow"  # the dialect's: a docked base following its top Cobot's setpoint

    @property
    def px4_mode(self) -> tuple[int, int]:
        """(main, sub) mode of PX4's custom_mode; PX4 reports DESCEND as AUTO.LAND."""
        return PX4_MODES[self]


PX4_MODES: dict[NavState, tuple[int, int]] = {
    NavState.MANUAL: (1, 0),
    NavState.ALTCTL: (2, 0),
    NavState.POSCTL: (3, 0),
    NavState.AUTO_READY: (4, 1),
    NavState.AUTO_TAKEOFF: (4, 2),
    NavState.AUTO_LOITER: (4, 3),
    NavState.AUTO_MISSION: (4, 4),
    NavState.AUTO_RTL: (4, 5),
    NavState.AUTO_LAND: (4, 6),
    NavState.DESCEND: (4, 6),
    NavState.ACRO: (5, 0),
    NavState.OFFBOARD: (6, 0),
    NavState.STABILIZED: (7, 0),
    # Outside PX4's main modes (1..11; its external modes are AUTO sub modes), declared by the dialect
    NavState.ROLL: (SS_MAIN_MODE, 1),
    NavState.PAIR_FOLLOW: (SS_MAIN_MODE, 2),
}
# What a (main, sub) custom mode selects; DESCEND and PAIR_FOLLOW are never selected by a user.
SELECTABLE_MODES: dict[tuple[int, int], NavState] = {
    v: k for k, v in PX4_MODES.items() if k not in (NavState.DESCEND, NavState.PAIR_FOLLOW)}


NAN3: Vec = (float("nan"), float("nan"), float("nan"))


@dataclass(slots=True)
class PositionSetpoint:
    """A trajectory setpoint, as PX4's trajectory_setpoint: NaN on a position axis means velocity
    control on it, NaN on a velocity axis too means acceleration control (`acc`), and `acc` is
    otherwise a feed-forward (NaN: none). A NaN yaw holds the heading; `yaw_rate` turns it."""
    pos: Vec
    vel: Vec
    yaw: float
    acc: Vec = NAN3
    yaw_rate: float = float("nan")

    def __init__(self, pos: Vec, vel: Vec, yaw: float, acc: Vec = NAN3, yaw_rate: float = float("nan")) -> None:
        self.pos = pos
        self.vel = vel
        self.yaw = yaw
        self.acc = acc
        self.yaw_rate = yaw_rate


@dataclass(slots=True)
class AttitudeSetpoint:
    """Attitude and normalized collective thrust (STABILIZED, MANUAL, offboard attitude)."""
    q: Quat
    thrust: float
    yaw_rate: float = 0.0  # feed-forward, rad/s

    def __init__(self, q: Quat, thrust: float, yaw_rate: float = 0.0) -> None:
        self.q = q
        self.thrust = thrust
        self.yaw_rate = yaw_rate


@dataclass(slots=True)
class RateSetpoint:
    """Body rates (FRD, rad/s) and normalized collective thrust (ACRO, offboard body rates)."""
    rates: Vec
    thrust: float

    def __init__(self, rates: Vec, thrust: float) -> None:
        self.rates = rates
        self.thrust = thrust


@dataclass(slots=True)
class Status:
    armed: bool
    nav_state: NavState
    landed: LandedState
    arming_state: str
    reasons: list[str] = field(default_factory=list)


@dataclass(slots=True)
class VehicleStatus:
    """The commander's output (PX4 vehicle_status): what the vehicle is doing and may do."""
    armed: bool
    nav_state: NavState
    terminated: bool
    booting: bool  # the sensors are not ready yet (MAV_STATE_BOOT)
    failsafe: bool  # a failsafe has taken control (MAV_STATE_CRITICAL)
    prearm_ok: bool

    def __init__(self, armed: bool, nav_state: NavState, terminated: bool, booting: bool, failsafe: bool,
                 prearm_ok: bool) -> None:
        self.armed = armed
        self.nav_state = nav_state
        self.terminated = terminated
        self.booting = booting
        self.failsafe = failsafe
        self.prearm_ok = prearm_ok


@dataclass(slots=True)
class AttitudeTarget:
    """What the attitude and rate loops are asked for (PX4 vehicle_attitude_setpoint, and
    vehicle_rates_setpoint when the mode commands body rates)."""
    q: Quat
    thrust: float
    yaw_rate_ff: float
    rates: Vec | None  # body rates of a rate mode (ACRO, offboard rates): no attitude loop
    vertical_thrust: float | None  # position-controlled modes: the vertical thrust to hold while tilting
    vel_sp_z: float  # the vertical velocity asked for (the land detector's "not descending")

    def __init__(self, q: Quat, thrust: float, yaw_rate_ff: float, rates: Vec | None, vertical_thrust: float | None,
                 vel_sp_z: float) -> None:
        self.q = q
        self.thrust = thrust
        self.yaw_rate_ff = yaw_rate_ff
        self.rates = rates
        self.vertical_thrust = vertical_thrust
        self.vel_sp_z = vel_sp_z


IDLE_TARGET = AttitudeTarget((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, None, None, 0.0)


class Spool(Enum):
    """Whether the rotors turn (PX4's takeoff handling): disarmed, armed and idle on the ground
    until the setpoint asks to climb, or flying."""
    DISARMED = "disarmed"
    GROUND_IDLE = "ground idle"
    FLYING = "flying"


@dataclass(slots=True)
class DockStatus:
    """The docking module's output (SS_DOCK_STATUS): its machine's state, and what it holds."""
    state: int  # SS_DOCK_STATE
    role: int  # SS_DOCK_ROLE
    partner: int
    engaged: int  # magnets holding a seated dock
    joint_force: float  # N, positive pulling apart; NaN when not latched
    strength: float  # N the engaged magnets hold
    gap: float  # m to the partner's face, NaN when none is in reach
    retries_left: int


@dataclass(frozen=True)
class ThermalState:
    """What the thermal control read and commanded (SS_THERMAL_STATUS)."""
    electronics_c: float
    battery_c: float
    duty: float  # the heater's
    cold: bool  # the too-cold condition


IDLE_DOCK = DockStatus(0, 0, 0, 0, float("nan"), 0.0, float("nan"), 0)


@dataclass(slots=True)
class PairDemand:
    """What a docked pair asks of its rotors, in the pair's frame and units (control/pair.py):
    collective (0 rolling) and torques, before each Cobot takes its own rotors' share."""
    thrust: float
    torque: Vec

    def __init__(self, thrust: float, torque: Vec) -> None:
        self.thrust = thrust
        self.torque = torque


@dataclass(slots=True)
class FailureStatus:
    """The failure detector's output (PX4 failure_detector_status)."""
    attitude: bool
    motor: bool


Setpoint = PositionSetpoint | AttitudeSetpoint | RateSetpoint


class CobotBus:
    """Every topic of one Cobot's flight software, named as PX4's uORB topics where PX4 has one.
    A module publishes the topics it owns and reads the others' latest values. Values are new
    objects, except the estimator's health flags, which it updates in place every step."""

    def __init__(self) -> None:
        self.sensors: Topic[SensorStep | None] = Topic("sensor_combined", None)  # after failure injection
        self.vehicle_state: Topic[VehicleState | None] = Topic("vehicle_local_position", None)
        self.estimator_health: Topic[EstimatorHealth] = Topic("estimator_status_flags", EstimatorHealth())
        self.battery: Topic[Battery | None] = Topic("battery_status", None)
        self.home: Topic[Home | None] = Topic("home_position", None)
        self.vehicle_status: Topic[VehicleStatus] = Topic(
            "vehicle_status", VehicleStatus(False, NavState.AUTO_LOITER, False, True, False, False))
        self.gcs_heartbeat: Topic[int] = Topic("telemetry_status", -1)  # time of the last GCS HEARTBEAT, -1 none
        self.setpoint: Topic[Setpoint | None] = Topic("trajectory_setpoint", None)
        self.nav_landing: Topic[bool] = Topic("navigator_landing", False)  # the flown auto mode is landing
        self.mission_problem: Topic[str] = Topic("mission_result", "no mission")  # '' when it can be flown
        self.spool: Topic[Spool] = Topic("takeoff_status", Spool.DISARMED)
        self.attitude_target: Topic[AttitudeTarget] = Topic("vehicle_attitude_setpoint", IDLE_TARGET)
        self.rates_setpoint: Topic[Vec] = Topic("vehicle_rates_setpoint", (0.0, 0.0, 0.0))
        self.torque_setpoint: Topic[Vec] = Topic("vehicle_torque_setpoint", (0.0, 0.0, 0.0))
        # per axis, the sign of a torque the last allocation could not give (0: none)
        self.saturation: Topic[tuple[int, int, int]] = Topic("control_allocator_status", (0, 0, 0))
        self.actuator_controls: Topic[list[float]] = Topic("actuator_motors", [])  # commanded
        self.actuator_outputs: Topic[list[float]] = Topic("actuator_outputs", [])  # delivered (after injection)
        self.failure: Topic[FailureStatus] = Topic("failure_detector_status", FailureStatus(False, False))
        self.land_detected: Topic[bool] = Topic("vehicle_land_detected", True)
        self.dock_status: Topic[DockStatus] = Topic("dock_status", IDLE_DOCK)
        self.thermal: Topic[ThermalState | None] = Topic("heater_status", None)
        # the docking manoeuvre's setpoint, flown in AUTO_LOITER instead of the hold point (None: none)
        self.dock_setpoint: Topic[PositionSetpoint | None] = Topic("dock_setpoint", None)
        self.turtle: Topic[list[float] | None] = Topic("turtle_outputs", None)  # motor outputs turning it over
        self.magnets_powered: Topic[bool] = Topic("dock_magnets", False)  # powered: released
        self.bay_magnets: Topic[bool] = Topic("bay_magnets", False)  # powered by the bay module: leaving a bay
        self.landed_state: Topic[LandedState] = Topic("landed_state", LandedState.ON_GROUND)
        # a docked pair's demand when the pair's own control flies it (rolling, the base following)
        self.pair_demand: Topic[PairDemand | None] = Topic("pair_demand", None)

    @property
    def now(self) -> int:
        """Simulation time of the step being flown (0 before the first)."""
        s = self.sensors.latest
        return s.time_usec if s is not None else 0
