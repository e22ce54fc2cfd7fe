"""MAVSDK (the real one from PyPI) flies a Cobot of a real swarm as it flies PX4 SITL."""

from __future__ import annotations

import asyncio
import time
from contextlib import aclosing

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync

from tests.integration.conftest import COBOTS
from tests.integration.ground import Sprayer, first, mavsdk_drone, node_status

pytestmark = pytest.mark.integration


async def test_takeoff_hold_land_autodisarm(swarm):
    """The flight of the foundation issue, with hostile datagrams hitting every UDP port throughout."""
    sprayer = Sprayer()
    before = (await node_status("homebase")).dropped
    sprayer.start()
    try:
        await _fly()
    finally:
        sprayer.stop()
    assert sprayer.sent > 1000
    after = (await node_status("homebase")).dropped
    assert after - before >= sprayer.sent // 2  # every datagram carried at least one broken frame


async def _fly():
    async with mavsdk_drone(1) as drone:
        action, telemetry, param = ActionAsync(drone), TelemetryAsync(drone), ParamAsync(drone)
        takeoff_alt = await param.get_param_float("MIS_TAKEOFF_ALT")
        assert takeoff_alt == pytest.approx(2.5)
        await first(telemetry.subscribe_health(),
                    lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 60)
        await action.arm()
        await action.takeoff()
        await first(telemetry.subscribe_position(), lambda p: abs(p.relative_altitude_m - takeoff_alt) < 0.5, 60)
        # hold for 5 s of simulation time (wall time here is shorter, the swarm runs faster)
        samples = []
        async with aclosing(telemetry.subscribe_position()) as positions:
            async for p in positions:
                samples.append(p.relative_altitude_m)
                if len(samples) >= 26:  # GLOBAL_POSITION_INT at 5 Hz of sim time: 26 samples span 5 s
                    break
        assert all(abs(a - takeoff_alt) < 0.5 for a in samples), samples
        await action.land()
        await first(telemetry.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND, 90)
        await first(telemetry.subscribe_armed(), lambda armed: not armed, 30)


async def test_systems_on_gcs_link(swarm):
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection("udpin://0.0.0.0:14550")
        ids: set[int] = set()
        deadline = time.monotonic() + 20
        expected = {*range(1, COBOTS + 1), 200}
        while time.monotonic() < deadline and len(ids) < len(expected):
            for system in await mavsdk.get_systems():
                if await system.is_connected():
                    ids.add(await system.get_system_id())
            await asyncio.sleep(0.2)
        assert ids == expected
