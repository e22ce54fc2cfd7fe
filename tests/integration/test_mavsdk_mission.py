"""A MAVSDK mission flown by a Cobot as by PX4 SITL: upload, download, fly with progress, pause
and resume, land; every MISSION_ITEM_REACHED is in the Cobot's telemetry log."""

from __future__ import annotations

import asyncio
import math
import os
import subprocess
import sys

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from fsw.core.tlog import read_tlog
from ground.demo import survey_plan
from tests.integration.ground import first, mavsdk_drone

pytestmark = pytest.mark.integration

SYSID = 1


def same_item(a: MissionItem, b: MissionItem) -> bool:
    return (abs(a.latitude_deg - b.latitude_deg) < 2e-7 and abs(a.longitude_deg - b.longitude_deg) < 2e-7
            and abs(a.relative_altitude_m - b.relative_altitude_m) < 1e-3 and a.vehicle_action == b.vehicle_action
            and a.is_fly_through == b.is_fly_through
            and (math.isnan(a.speed_m_s) and math.isnan(b.speed_m_s) or abs(a.speed_m_s - b.speed_m_s) < 1e-3))


async def test_six_waypoint_mission(swarm):
    async with mavsdk_drone(SYSID) as drone:
        telemetry, action, mission = TelemetryAsync(drone), ActionAsync(drone), MissionAsync(drone)
        await first(telemetry.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok
                    and h.is_armable, 60)
        home = await first(telemetry.subscribe_home(), lambda h: True, 10)
        plan = survey_plan(home.latitude_deg, home.longitude_deg, points=6)  # a hexagon; the third slows down, the last lands
        await mission.set_return_to_launch_after_mission(False)
        await mission.upload_mission(plan)
        downloaded = await mission.download_mission()
        assert len(downloaded.mission_items) == 6
        assert all(same_item(a, b) for a, b in zip(plan.mission_items, downloaded.mission_items))

        progress = []

        async def watch():
            async for p in mission.subscribe_mission_progress():
                progress.append((p.current, p.total))

        watcher = asyncio.ensure_future(watch())
        try:
            await action.arm()
            await mission.start_mission()
            await first(mission.subscribe_mission_progress(), lambda p: p.current >= 2, 120)
            await mission.pause_mission()  # HOLD, then resume where it was
            await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 10)
            paused_at = (await mission.mission_progress()).current
            await mission.start_mission()
            await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, 10)
            assert (await mission.mission_progress()).current == paused_at
            await first(mission.subscribe_mission_progress(), lambda p: p.current == p.total, 180)
            assert await mission.is_mission_finished()
            await first(telemetry.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND, 60)
            await first(telemetry.subscribe_armed(), lambda armed: not armed, 30)
        finally:
            watcher.cancel()
        assert progress[-1] == (6, 6)
        currents = [c for c, _ in progress]
        assert currents == sorted(currents)  # progress never went backwards

    # the Cobot's own log: a MISSION_ITEM_REACHED for every uploaded MAVLink item, in order
    await asyncio.sleep(1.0)  # the log is flushed every simulated second
    log = read_tlog(swarm["run_dir"] / "logs" / f"cobot-{SYSID}.tlog")
    sent = [r.msg for r in log.records if r.msg.get_srcSystem() == SYSID]
    counts = [m.count for m in sent if m.get_type() == "MISSION_COUNT"]  # the download's count
    reached = [m.seq for m in sent if m.get_type() == "MISSION_ITEM_REACHED"]
    assert counts and reached == list(range(counts[-1])), reached


def test_the_flight_log_reads_in_pymavlink_and_plots(swarm, tmp_path):
    """The Cobot's .tlog of the mission above, as a user reads it: pymavlink and `shapeshifter plot`."""
    tlog = swarm["run_dir"] / "logs" / f"cobot-{SYSID}.tlog"
    log = mavutil.mavlink_connection(str(tlog))
    types = set()
    while (msg := log.recv_match()) is not None:
        types.add(msg.get_type())
    assert {"HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED", "HIL_STATE_QUATERNION",
            "POSITION_TARGET_LOCAL_NED", "BATTERY_STATUS"} <= types
    out = subprocess.run([sys.executable, "-m", "fsw.cli", "plot", str(swarm["run_dir"]), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for kind in ("trajectory", "attitude", "battery", "modes"):
        png = tmp_path / f"cobot-{SYSID}-{kind}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
