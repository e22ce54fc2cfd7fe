"""Battery state as PX4 estimates it (lib/battery): load-compensated voltage at start, then
coulomb counting fused with the voltage estimate, weighted more the emptier the voltage says
the pack is (so a sagging or wrong voltage pulls the estimate down, as in PX4), with the
warning levels BAT_LOW_THR, BAT_CRIT_THR and BAT_EMERGEN_THR.

Unlike PX4's analog monitor, which takes a negative current for a bad reading, a Cobot's monitor
counts a charge: in a Home-base bay the current is negative, the charge consumed since boot
falls (below 0 once the pack holds more than it did at boot) and the pack reports CHARGING (BATTERY_STATUS charge_state 7, as
PX4's smart batteries do) while more than CHARGING_A flows in. The level warning the failsafe
reads stays the level's."""

from __future__ import annotations

from fsw.core.mavlink import mav
from fsw.core.params import ParamSpec, ParamStore, fparam, iparam
from fsw.cobot.topics import Battery
from hil.contract import BatteryReading


VOLTAGE_WEIGHT = 3e-2  # PX4 Battery::estimateStateOfCharge, per update
CHARGING_A = 0.02  # flowing in beyond this, the pack is charging (below it, a charger's trickle or noise)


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
        step_mah = 0.0
        if self.last_time is not None:
            step_mah = reading.current_a * (time_usec - self.last_time) / 3.6e6
            self.consumed_mah += step_mah
        self.last_time = time_usec
        by_voltage = self.voltage_soc(reading.voltage_v, reading.current_a)
        capacity = self.p["BAT1_CAPACITY"]
        if self.initial is None:
            self.initial = by_voltage
            remaining = by_voltage
        elif capacity > 0:
            weight = VOLTAGE_WEIGHT * (1.0 - by_voltage)
            remaining = (1.0 - weight) * self.state.remaining + weight * by_voltage - step_mah / capacity
            remaining = min(max(remaining, 0.0), 1.0)
        else:
            remaining = by_voltage
        self.state = Battery(reading.voltage_v, reading.current_a, self.consumed_mah, remaining, self.warning(remaining),
                             reading.temperature_c, reading.current_a < -CHARGING_A)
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


PARAMS: list[ParamSpec] = [
    iparam("BAT1_N_CELLS", 3, 1, 16, "", "Cells in series"),
    fparam("BAT1_CAPACITY", 2200.0, -1.0, 100000.0, "mAh", "Capacity"),
    fparam("BAT1_V_EMPTY", 3.5, 2.5, 4.5, "V", "Cell voltage when empty (under load)"),
    fparam("BAT1_V_CHARGED", 4.05, 3.0, 5.0, "V", "Cell voltage when full"),
    fparam("BAT1_R_INTERNAL", 0.05, -1.0, 0.2, "ohm", "Pack internal resistance"),
    fparam("BAT_LOW_THR", 0.15, 0.12, 0.5, "", "Low battery level"),
    fparam("BAT_CRIT_THR", 0.07, 0.05, 0.25, "", "Critical battery level"),
    fparam("BAT_EMERGEN_THR", 0.05, 0.03, 0.1, "", "Emergency battery level"),
]
