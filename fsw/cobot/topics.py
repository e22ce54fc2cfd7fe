"""Typed messages of a Cobot's topic bus (the uORB topics of this flight software)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum

from fsw.core.mavlink import mav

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
    current: float
    consumed_mah: float
    remaining: float  # 0..1, -1 unknown
    warning: int  # MAV_BATTERY_CHARGE_STATE

    def __init__(self, voltage: float, current: float, consumed_mah: float, remaining: float, warning: int) -> None:
        self.voltage = voltage
        self.current = current
        self.consumed_mah = consumed_mah
        self.remaining = remaining
        self.warning = warning


class LandedState(IntEnum):
    ON_GROUND = mav.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mav.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mav.MAV_LANDED_STATE_TAKEOFF
    LANDING = mav.MAV_LANDED_STATE_LANDING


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
}
# What a (main, sub) custom mode selects; DESCEND is never selected by a user.
SELECTABLE_MODES: dict[tuple[int, int], NavState] = {v: k for k, v in PX4_MODES.items() if k is not NavState.DESCEND}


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
