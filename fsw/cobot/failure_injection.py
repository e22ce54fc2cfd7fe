"""MAV_CMD_INJECT_FAILURE: PX4's failure injection, applied to one Cobot's HIL step and outputs.

PX4 refuses the command (MAV_RESULT_DENIED) unless SYS_FAILURE_EN is set; then each failure
unit (FAILURE_UNIT) takes the failure types (FAILURE_TYPE) its apply-site implements and answers
UNSUPPORTED for the rest. FAILURE_TYPE_OK clears a unit; a new type replaces the unit's old one.
Param3 is the 1-based instance, 0 all; a Cobot has one of each sensor and CA_ROTORn_* motors.

Here the sensors are failed on the step as the flight software receives it (`apply_sensors`,
ground truth untouched), the motors on the outputs it answers (`apply_outputs`) and the docking
magnets on their power output (`apply_magnets`). Random
failures draw from one seeded generator, so a run is repeatable.
"""

from __future__ import annotations

import math
import random
from dataclasses import is_dataclass, replace
from typing import cast

from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_UNSUPPORTED, mav, Answer
from fsw.core.params import ParamSpec, ParamStore, iparam
from hil.contract import G_EARTH, SensorStep

GYRO = mav.FAILURE_UNIT_SENSOR_GYRO
ACCEL = mav.FAILURE_UNIT_SENSOR_ACCEL
MAG = mav.FAILURE_UNIT_SENSOR_MAG
BARO = mav.FAILURE_UNIT_SENSOR_BARO
GPS = mav.FAILURE_UNIT_SENSOR_GPS  # the navigation fix (HIL_GPS)
BATTERY = mav.FAILURE_UNIT_SYSTEM_BATTERY
MOTOR = mav.FAILURE_UNIT_SYSTEM_MOTOR
MAVLINK_SIGNAL = mav.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL
DOCK_LATCH = mav.FAILURE_UNIT_SS_DOCK_LATCH  # the dialect's unit: the docking magnets
SAMPLER_TUBE = mav.FAILURE_UNIT_SS_SAMPLER_TUBE  # the dialect's: the sampler's tube motor
SAMPLER_SEAL = mav.FAILURE_UNIT_SS_SAMPLER_SEAL  # the dialect's: the sampler's tip seal

OK = mav.FAILURE_TYPE_OK
OFF = mav.FAILURE_TYPE_OFF
STUCK = mav.FAILURE_TYPE_STUCK
GARBAGE = mav.FAILURE_TYPE_GARBAGE
WRONG = mav.FAILURE_TYPE_WRONG
SLOW = mav.FAILURE_TYPE_SLOW
INTERMITTENT = mav.FAILURE_TYPE_INTERMITTENT

_SENSOR_TYPES = frozenset({OFF, STUCK, GARBAGE, SLOW, INTERMITTENT})

# The failure types each unit takes (FAILURE_TYPE_OK clears any of them). WRONG only where PX4
# implements it: the GNSS (a position jump), the battery (it reads as nearly empty). PX4's motor
# WRONG corrupts ESC telemetry, which a Cobot does not have; DELAYED is not emulated.
SUPPORTED: dict[int, frozenset[int]] = {
    GYRO: _SENSOR_TYPES,
    ACCEL: _SENSOR_TYPES,
    MAG: _SENSOR_TYPES,
    BARO: _SENSOR_TYPES,
    GPS: _SENSOR_TYPES | {WRONG},
    BATTERY: frozenset({OFF, WRONG}),
    MOTOR: frozenset({OFF, STUCK}),
    MAVLINK_SIGNAL: frozenset({OFF}),
    DOCK_LATCH: frozenset({OFF, STUCK}),  # OFF: the magnets never hold (powered); STUCK: they never let go
    SAMPLER_TUBE: frozenset({STUCK}),  # the tube jams where it is
    SAMPLER_SEAL: frozenset({OFF}),  # the tip seal does not close
}

SLOW_DIVIDER = 5  # a slow sensor delivers one sample in five: IMU at 50 Hz, the fix at 2 Hz
INTERMITTENT_DROP = 0.5  # share of samples an intermittent sensor drops
WRONG_GPS_EAST_M = 100.0  # PX4's static-jump profile (SYS_FAIL_GPS_WRG 0): 100 m east

# Garbage spans the sensor's full scale (PX4 SITL's gyro and accel ranges), so it is wild.
_VECTOR_FULL_SCALE = {GYRO: math.radians(2000.0), ACCEL: 16 * G_EARTH, MAG: 4.0}
_GARBAGE_HPA = (0.0, 2000.0)
_GARBAGE_ALT_M = (-10_000.0, 10_000.0)
_GARBAGE_VEL_M_S = 50.0


def _snapshot(value):
    """A copy of a sensor's value that later changes to the original cannot reach: tuples are
    immutable, a reading is rebuilt field by field (the compiled readings have no copy protocol)."""
    return replace(value) if is_dataclass(value) else value


def _name(enum: str, value: int) -> str:
    """PX4's short name of a FAILURE_UNIT or FAILURE_TYPE value ("gyro", "mavlink_signal", "off")."""
    entry = mav.enums[enum].get(value)
    if entry is None or entry.name.endswith("ENUM_END"):
        return f"#{value}"
    for prefix in ("FAILURE_UNIT_SENSOR_", "FAILURE_UNIT_SYSTEM_", "FAILURE_UNIT_SS_", "FAILURE_TYPE_"):
        if entry.name.startswith(prefix):
            return entry.name[len(prefix):].lower()
    return entry.name.lower()


class FailureInjector:
    def __init__(self, params: ParamStore, seed: int):
        self.p = params
        self.rng = random.Random(seed)
        self.motors = sum(1 for n in params.names() if n.startswith("CA_ROTOR") and n.endswith("_PX"))
        self._failures: dict[tuple[int, int], int] = {}  # (unit, instance) -> failure type
        self._last: dict[tuple[int, int], object] = {}  # last healthy value, what STUCK repeats
        self._healthy_outputs: list[float] | None = None  # the motor outputs of the last step without failures
        self._samples: dict[tuple[int, int], int] = {}  # samples seen since SLOW began
        self._healthy: SensorStep | None = None  # the last step seen while nothing had failed

    # --- command ---------------------------------------------------------------------------
    def command(self, raw_unit: float, raw_type: float, raw_instance: float) -> Answer:
        """Answer MAV_CMD_INJECT_FAILURE (param1 unit, param2 type, param3 instance)."""
        if not self.p["SYS_FAILURE_EN"]:
            return Answer(RESULT_DENIED, "Failure injection disabled")
        if not all(math.isfinite(v) for v in (raw_unit, raw_type, raw_instance)):
            return Answer(RESULT_DENIED, "Failure injection: unit, type and instance must be finite")
        unit, kind, instance = round(raw_unit), round(raw_type), round(raw_instance)
        unit_name, type_name = _name("FAILURE_UNIT", unit), _name("FAILURE_TYPE", kind)
        if unit not in SUPPORTED:
            return Answer(RESULT_UNSUPPORTED, f"Failure injection: no {unit_name} to fail")
        if kind != OK and kind not in SUPPORTED[unit]:
            return Answer(RESULT_UNSUPPORTED, f"Failure injection: {unit_name} {type_name} not supported")
        count = self.motors if unit == MOTOR else 1
        if not 0 <= instance <= count:
            return Answer(RESULT_UNSUPPORTED, f"Failure injection: no {unit_name} instance {instance}")
        for i in range(1, count + 1) if instance == 0 else (instance,):
            self._set((unit, i), kind)
        which = "all instances" if instance == 0 else f"instance {instance}"
        if kind == OK:
            return Answer(RESULT_ACCEPTED, f"Cleared: {unit_name}, {which}")
        return Answer(RESULT_ACCEPTED, f"Injected: {unit_name} {type_name}, {which}")

    def _set(self, key: tuple[int, int], kind: int) -> None:
        if self._healthy is not None:  # record the last healthy sample: what STUCK repeats
            self._apply(self._healthy)
            self._healthy = None
        if kind == OK:
            self._failures.pop(key, None)
        else:
            self._failures[key] = kind
        self._samples.pop(key, None)

    # --- state -----------------------------------------------------------------------------
    def active(self) -> list[str]:
        """The active failures, for STATUSTEXT, logs and the status table ("motor 2 off")."""
        out = []
        for (unit, instance), kind in sorted(self._failures.items()):
            which = f" {instance}" if unit == MOTOR else ""
            out.append(f"{_name('FAILURE_UNIT', unit)}{which} {_name('FAILURE_TYPE', kind)}")
        return out

    def failure_of(self, unit: int) -> int | None:
        """The FAILURE_TYPE injected on a single-instance unit (the sampler's), None when healthy."""
        return self._failures.get((unit, 1))

    @property
    def mavlink_signal_off(self) -> bool:
        """True while the node must neither send nor receive radio MAVLink."""
        return self._failures.get((MAVLINK_SIGNAL, 1)) == OFF

    # --- apply -----------------------------------------------------------------------------
    def apply_sensors(self, step: SensorStep) -> SensorStep:
        """The step as the failed sensors deliver it: a new SensorStep, the input untouched (the
        same object while nothing has failed, which costs nothing at 250 Hz)."""
        if not self._failures:
            self._healthy = step
            return step
        return self._apply(step)

    def _apply(self, step: SensorStep) -> SensorStep:
        imu = step.imu
        baro = None if imu.abs_pressure_hpa is None else (imu.abs_pressure_hpa, imu.pressure_alt)
        pressure, pressure_alt = self._sensor(BARO, baro) or (None, None)
        imu = replace(imu, gyro=self._sensor(GYRO, imu.gyro), accel=self._sensor(ACCEL, imu.accel),
                      mag=self._sensor(MAG, imu.mag), abs_pressure_hpa=pressure, pressure_alt=pressure_alt)
        return replace(step, imu=imu, fix=self._sensor(GPS, step.fix), battery=self._sensor(BATTERY, step.battery))

    def apply_outputs(self, controls: list[float]) -> list[float]:
        """The motor outputs as the failed motors take them: off is 0, stuck holds its last output
        (the same list while nothing has failed)."""
        if not self._failures:
            self._healthy_outputs = controls  # what a motor that sticks next holds
            return controls
        if self._healthy_outputs is not None:
            self._last.update(((MOTOR, i + 1), v) for i, v in enumerate(self._healthy_outputs))
            self._healthy_outputs = None
        out = list(controls)
        for i, value in enumerate(controls):
            key = (MOTOR, i + 1)
            kind = self._failures.get(key)
            if kind is None:
                self._last[key] = value
            elif kind == OFF:
                out[i] = 0.0
            else:
                out[i] = cast(float, self._last.setdefault(key, value))
        return out

    def apply_magnets(self, powered: bool) -> bool:
        """The docking magnets' power as the failed latch takes it: OFF keeps them powered (they
        never hold), STUCK unpowered (they never release)."""
        kind = self._failures.get((DOCK_LATCH, 1)) if self._failures else None
        if kind == OFF:
            return True
        if kind == STUCK:
            return False
        return powered

    def _sensor(self, unit: int, value):
        """One sensor's value this step (None: no data), through its failure if it has one."""
        key = (unit, 1)
        kind = self._failures.get(key)
        if value is None:
            return None
        if kind is None:
            self._last[key] = _snapshot(value)
            return value
        if kind == OFF:
            return None
        if kind == STUCK:
            return _snapshot(self._last.setdefault(key, _snapshot(value)))
        if kind == SLOW:
            seen = self._samples.get(key, 0)
            self._samples[key] = seen + 1
            return value if seen % SLOW_DIVIDER == 0 else None
        if kind == INTERMITTENT:
            return None if self.rng.random() < INTERMITTENT_DROP else value
        if kind == GARBAGE:
            return self._garbage(unit, value)
        return self._wrong(unit, value)

    def _garbage(self, unit: int, value):
        u = self.rng.uniform
        if unit == BARO:
            return u(*_GARBAGE_HPA), u(*_GARBAGE_ALT_M)
        if unit == GPS:
            vel = tuple(u(-_GARBAGE_VEL_M_S, _GARBAGE_VEL_M_S) for _ in range(3))
            return replace(value, lat_deg=u(-90.0, 90.0), lon_deg=u(-180.0, 180.0), alt_m=u(*_GARBAGE_ALT_M),
                           vel_ned=vel)
        scale = _VECTOR_FULL_SCALE[unit]
        return tuple(u(-scale, scale) for _ in range(3))

    def _wrong(self, unit: int, value):
        if unit == GPS:
            lat, lon, _ = GeoOrigin(value.lat_deg, value.lon_deg, value.alt_m).to_global(0.0, WRONG_GPS_EAST_M, 0.0)
            return replace(value, lat_deg=lat, lon_deg=lon)
        return replace(value, voltage_v=self.p["BAT1_V_EMPTY"] * self.p["BAT1_N_CELLS"])


PARAMS: list[ParamSpec] = [
    # Failure injection (PX4 SYS_FAILURE_EN). PX4 reads it at boot; here every command reads it.
    iparam("SYS_FAILURE_EN", 0, 0, 1, "", "Allow MAV_CMD_INJECT_FAILURE (failures can easily cause crashes)"),
]
