"""Thermal control: the heater's thermostat and the too-cold condition.

The thermostat holds the electronics cavity at SS_HTR_TEMP with a PI controller on the heater's
duty cycle, as PX4's heater driver holds an IMU at HEATERn_TEMP (proportional and integral gains
on the error; the integral runs only while the duty is not saturated the way the error pushes it,
and stays within the duty's range, so a cold start at full heat does not overshoot the set-point). The heater draws from the battery (or, in a bay, from the charger) what the
simulator's SIM_HEATER_MAX at that duty is.

The too-cold condition holds while the colder of the two temperatures (cavity, battery) is below
SS_COLD_TEMP, and clears once both are SS_COLD_HYST above it, so a thermostat cycle cannot
toggle it. Its action is SS_COLD_ACT, with COM_WIND_MAX_ACT's values (0 none, 1 warning, 2 hold,
3 return, 4 terminate, 5 land); any value above warning also blocks arming while it holds, as
COM_GNSSLOSS_ACT does, so a Cobot cannot leave a bay before it is warm.
"""

from __future__ import annotations

import math

from fsw.core.params import ParamSpec, ParamStore, fparam, iparam
from fsw.core.schedule import Module
from fsw.cobot.topics import CobotBus, ThermalState

PARAMS: list[ParamSpec] = [
    fparam("SS_HTR_MAX", 15.0, 0.0, 100.0, "W", "Thermostat: the heater's power at full duty (the hardware's, for telemetry)"),
    fparam("SS_HTR_TEMP", 5.0, -40.0, 60.0, "degC", "Thermostat: the electronics cavity's set-point"),
    fparam("SS_HTR_P", 0.5, 0.0, 10.0, "1/K", "Thermostat: heater duty per kelvin below the set-point"),
    fparam("SS_HTR_I", 0.005, 0.0, 1.0, "1/(K s)", "Thermostat: heater duty per kelvin-second below the set-point"),
    fparam("SS_COLD_TEMP", -10.0, -150.0, 50.0, "degC", "Too cold below this (the colder of the cavity and the battery)"),
    fparam("SS_COLD_HYST", 2.0, 0.0, 20.0, "K", "Too cold clears this far above SS_COLD_TEMP"),
    iparam("SS_COLD_ACT", 1, 0, 5, "", "Too-cold action: 0 none, 1 warning, 2 hold, 3 return, 4 terminate, 5 land "
           "(above warning also blocks arming)"),
]


class Thermostat:
    """PI control of the heater's duty on the cavity's temperature."""

    def __init__(self, params: ParamStore):
        self.p = params
        self.integral = 0.0  # duty
        self.duty = 0.0

    def update(self, temperature_c: float, dt: float) -> float:
        if not math.isfinite(temperature_c):
            self.duty = 0.0  # no reading: no heat rather than full heat on a broken sensor
            return self.duty
        p = self.p
        error = p["SS_HTR_TEMP"] - temperature_c
        proportional = p["SS_HTR_P"] * error
        unclamped = proportional + self.integral
        # conditional integration: not while the duty is saturated the way the error pushes it
        if not (unclamped >= 1.0 and error > 0.0 or unclamped <= 0.0 and error < 0.0):
            self.integral = min(max(self.integral + p["SS_HTR_I"] * error * dt, 0.0), 1.0)
        self.duty = min(max(proportional + self.integral, 0.0), 1.0)
        return self.duty


class ColdCondition:
    """Too cold, with hysteresis: set below the threshold, cleared above it plus the margin."""

    def __init__(self, params: ParamStore):
        self.p = params
        self.cold = False

    def update(self, *temperatures_c: float) -> bool:
        known = [t for t in temperatures_c if math.isfinite(t)]
        if not known:
            return self.cold
        coldest, limit = min(known), self.p["SS_COLD_TEMP"]
        if self.cold:
            self.cold = coldest < limit + self.p["SS_COLD_HYST"]
        else:
            self.cold = coldest < limit
        return self.cold


class ThermalControl(Module):
    """Reads the cavity's (HIL_SENSOR) and the battery's (BATTERY_STATUS) temperatures, drives the
    heater and raises the too-cold condition (bus `thermal`; the heater's duty leaves in the actuator frame)."""
    name = "thermal_control"

    def __init__(self, bus: CobotBus, params: ParamStore):
        self.bus = bus
        self.thermostat = Thermostat(params)
        self.cold = ColdCondition(params)

    def update(self, now: int, dt: float) -> None:
        bus = self.bus
        sensed, battery = bus.sensors.latest, bus.battery.latest
        if sensed is None:
            return
        electronics = sensed.imu.temperature_c
        battery_c = battery.temperature if battery is not None else math.nan
        duty = self.thermostat.update(electronics, dt)
        bus.thermal.publish(ThermalState(electronics, battery_c, duty, self.cold.update(electronics, battery_c)))
