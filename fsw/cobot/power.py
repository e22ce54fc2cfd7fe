"""Battery state as PX4 estimates it: load-compensated voltage at start, then coulomb counting,
with the warning levels BAT_LOW_THR, BAT_CRIT_THR and BAT_EMERGEN_THR."""

from __future__ import annotations

from fsw.core.mavlink import mav
from fsw.core.params import ParamStore
from fsw.cobot.topics import Battery
from hil.contract import BatteryReading


class BatteryEstimator:
    def __init__(self, params: ParamStore):
        self.p = params
        self.consumed_mah = 0.0
        self.initial: float | None = None
        self.last_time: int | None = None
        self.state = Battery(0.0, 0.0, 0.0, -1.0, mav.MAV_BATTERY_CHARGE_STATE_UNDEFINED)

    def voltage_soc(self, voltage: float, current: float) -> float:
        p = self.p
        r = max(p["BAT1_R_INTERNAL"], 0.0)
        cell = (voltage + current * r) / p["BAT1_N_CELLS"]
        span = p["BAT1_V_CHARGED"] - p["BAT1_V_EMPTY"]
        return min(max((cell - p["BAT1_V_EMPTY"]) / span, 0.0), 1.0) if span > 0 else 0.0

    def update(self, time_usec: int, reading: BatteryReading) -> Battery:
        if self.last_time is not None:
            self.consumed_mah += max(reading.current_a, 0.0) * (time_usec - self.last_time) / 3.6e6
        self.last_time = time_usec
        if self.initial is None:
            self.initial = self.voltage_soc(reading.voltage_v, reading.current_a)
        capacity = self.p["BAT1_CAPACITY"]
        if capacity > 0:
            remaining = max(self.initial - self.consumed_mah / capacity, 0.0)
        else:
            remaining = self.voltage_soc(reading.voltage_v, reading.current_a)
        self.state = Battery(reading.voltage_v, reading.current_a, self.consumed_mah, remaining, self.warning(remaining))
        return self.state

    def warning(self, remaining: float) -> int:
        p = self.p
        if remaining < p["BAT_EMERGEN_THR"]:
            return mav.MAV_BATTERY_CHARGE_STATE_EMERGENCY
        if remaining < p["BAT_CRIT_THR"]:
            return mav.MAV_BATTERY_CHARGE_STATE_CRITICAL
        if remaining < p["BAT_LOW_THR"]:
            return mav.MAV_BATTERY_CHARGE_STATE_LOW
        return mav.MAV_BATTERY_CHARGE_STATE_OK
