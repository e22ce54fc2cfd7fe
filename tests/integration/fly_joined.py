"""`python -m tests.integration.fly_joined SYSID`: MAVSDK, on the API port of Cobot SYSID where
this runs, arms it, takes off to MIS_TAKEOFF_ALT and lands it; exit status 0 when it has landed
disarmed. `test_join.py` runs it in the first machine's namespace for a Cobot hosted on the
second."""

from __future__ import annotations

import asyncio
import sys

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync

from tests.integration.ground import first, mavsdk_drone


async def fly(sysid: int) -> None:
    async with mavsdk_drone(sysid) as drone:
        action, telemetry = ActionAsync(drone), TelemetryAsync(drone)
        await first(telemetry.subscribe_health(), lambda h: h.is_global_position_ok and h.is_armable, 60)
        await action.arm()
        await action.takeoff()
        await first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.0, 60)
        print(f"cobot {sysid} airborne", flush=True)
        await action.land()
        await first(telemetry.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND, 90)
        await first(telemetry.subscribe_armed(), lambda armed: not armed, 30)
        print(f"cobot {sysid} landed and disarmed", flush=True)


if __name__ == "__main__":
    asyncio.run(fly(int(sys.argv[1])))
    sys.exit(0)
