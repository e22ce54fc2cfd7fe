"""Cobot 4, in a swarm of one process per Cobot: a MAVSDK motor-off injection ends in the
configured outcome (flight termination), and parameters and the mission survive a restart of the
Cobot's process, which rejoins the swarm."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
from pathlib import Path

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync, FailureType, FailureUnit
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.plugins.mission import MissionError, MissionResult
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from fsw.core.tlog import FLUSH_INTERVAL_USEC
from tests.integration.ground import SwarmClock, first, mavsdk_drone, pid_of_cobot, read_tlog_texts, wait_text

pytestmark = pytest.mark.integration
SWARM_ARGS = ["--process-per-cobot"]

SYSID = 4


async def test_motor_off_terminates_when_configured(swarm):
    async with mavsdk_drone(SYSID) as drone:
        telemetry, action, param = TelemetryAsync(drone), ActionAsync(drone), ParamAsync(drone)
        await param.set_param_int("SYS_FAILURE_EN", 1)
        await param.set_param_int("COM_ACT_FAIL_ACT", 4)  # terminate on a motor failure
        failure = FailureAsync(drone)  # it reads SYS_FAILURE_EN when it is created
        await first(telemetry.subscribe_health(), lambda h: h.is_armable, 60)
        await action.arm()
        await action.takeoff()
        await first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.0, 60)
        await failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 1)
        await first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m < 0.4, 60)  # it falls
    # what it said, from its flight log: a STATUSTEXT is sent once, and the radio may lose it; the
    # log reaches the file within FLUSH_INTERVAL_USEC of simulation time
    clock = SwarmClock(asyncio.get_running_loop())
    try:
        assert await clock.next_tick(10), "no simulation clock"
        deadline = clock.usec + 3 * FLUSH_INTERVAL_USEC
        texts = read_tlog_texts(swarm["run_dir"], SYSID)
        while "Flight termination active" not in texts:
            assert clock.usec < deadline, texts
            assert await clock.until(clock.usec + FLUSH_INTERVAL_USEC // 2, 10), "the simulation clock stalled"
            texts = read_tlog_texts(swarm["run_dir"], SYSID)
    finally:
        clock.close()
    assert any(t.startswith("Injected: motor off") for t in texts), texts
    assert any("motor failure" in t for t in texts), texts


async def test_params_and_mission_survive_a_restart(swarm):
    run_dir: Path = swarm["run_dir"]
    async with mavsdk_drone(SYSID) as drone:
        param, mission, telemetry = ParamAsync(drone), MissionAsync(drone), TelemetryAsync(drone)
        await param.set_param_float("MPC_XY_CRUISE", 1.4)
        await param.set_param_int("COM_ACT_FAIL_ACT", 4)
        home = await first(telemetry.subscribe_home(), lambda h: True, 10)
        plan = MissionPlan([MissionItem(latitude_deg=home.latitude_deg + 2e-5, longitude_deg=home.longitude_deg,
                                        relative_altitude_m=4.0, is_fly_through=True)])
        for attempt in range(3):  # MAVSDK gives up on wall-clock time-outs: a ground script uploads again
            try:
                await mission.upload_mission(plan)
                break
            except MissionError as exc:
                if exc.result is not MissionResult.TIMEOUT or attempt == 2:
                    raise
    pid = pid_of_cobot(swarm["children"], SYSID)
    cmdline = [a.decode() for a in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0") if a]
    os.kill(pid, signal.SIGTERM)
    wait_text(run_dir / "launcher.out", f"cobot-{SYSID} exited with status 0", 15)
    with open(run_dir / "logs" / f"cobot-{SYSID}.restarted.out", "wb") as out:
        proc = subprocess.Popen(cmdline, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    swarm["extra"].append(proc)  # it stays in the swarm; the fixture's teardown stops it
    async with mavsdk_drone(SYSID) as drone:
        param, mission, telemetry = ParamAsync(drone), MissionAsync(drone), TelemetryAsync(drone)
        assert await param.get_param_float("MPC_XY_CRUISE") == pytest.approx(1.4)
        assert await param.get_param_int("COM_ACT_FAIL_ACT") == 4
        items = (await mission.download_mission()).mission_items
        assert len(items) == 1 and items[0].relative_altitude_m == pytest.approx(4.0)
        # a fresh process: armable (after the motor-off test, its termination is gone)
        await first(telemetry.subscribe_health(), lambda h: h.is_armable, 60)
