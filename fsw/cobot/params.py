"""Parameters of a Cobot's flight software, named as PX4 names them.

Defaults are PX4's where the physics allows; where Titan changes the answer (a gravity of
1.352 m/s^2 and an air 4.4 times denser than Earth's give the baseline Cobot a thrust to weight
ratio near 50), the default is re-tuned for the Cobot and the description says so.
"""

from __future__ import annotations

from fsw.core.params import ParamSpec, iparam
from fsw.cobot import commander, dock_control, docking, estimator, failsafe, failure_detector, failure_injection
from fsw.cobot import land_detector, manual_control, navigator, power, sampler, thermal_control
from fsw.cobot.control import allocation, attitude, pair, position, rate, roll
from fsw.dtn import radio_cl

SYSTEM = [
    iparam("MAV_SYS_ID", 1, 1, 250, "", "MAVLink system id"),
    iparam("SYS_AUTOSTART", 4001, 0, 9999999, "", "Airframe (4001: generic quadcopter)"),
]

# Each module declares its parameters beside its code; a Cobot's store holds them all.
ALL: list[ParamSpec] = (allocation.PARAMS + rate.PARAMS + attitude.PARAMS + position.PARAMS + navigator.PARAMS
                        + failsafe.PARAMS + failure_detector.PARAMS + commander.PARAMS + land_detector.PARAMS
                        + SYSTEM + power.PARAMS + estimator.PARAMS + failure_injection.PARAMS + manual_control.PARAMS
                        + docking.PARAMS + dock_control.PARAMS + pair.PARAMS + roll.PARAMS
                        + radio_cl.PARAMS + thermal_control.PARAMS + sampler.PARAMS)
