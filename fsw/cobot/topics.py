"""Typed messages of a Cobot's topic bus (the uORB topics of this flight software)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum

from fsw.core.mavlink import mav

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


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


class LandedState(IntEnum):
    ON_GROUND = mav.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mav.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mav.MAV_LANDED_STATE_TAKEOFF
    LANDING = mav.MAV_LANDED_STATE_LANDING


class NavState(Enum):
    """PX4 navigation states this flight software flies (main, sub mode of custom_mode)."""
    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    AUTO_READY = (4, 1)
    AUTO_TAKEOFF = (4, 2)
    AUTO_LOITER = (4, 3)
    AUTO_MISSION = (4, 4)
    AUTO_RTL = (4, 5)
    AUTO_LAND = (4, 6)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)


@dataclass(slots=True)
class PositionSetpoint:
    """NaN on a position axis means velocity control on it."""
    pos: Vec
    vel: Vec
    yaw: float


@dataclass(slots=True)
class Status:
    armed: bool
    nav_state: NavState
    landed: LandedState
    arming_state: str
    reasons: list[str] = field(default_factory=list)
