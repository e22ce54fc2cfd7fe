"""Link faults injected with `shapeshifter fault` on a real swarm, as a user injects them: MAVSDK
still flies Cobot 2 through 30 % loss and the radio statistics show the loss; a partition of
Cobot 2 triggers its data-link-loss failsafe after COM_DL_LOSS_T and MAVSDK sees the link come
back; corrupted frames are dropped by their CRC and counted."""

from __future__ import annotations

import time

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.plugins.action import ActionError, ActionResult
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

from fsw.core.mavlink import mav
from fsw.core.keys import HOMEBASE_SYSID
from tests.integration.conftest import COBOTS
from tests.integration.ground import (
    Gcs, fault, first, hears_ground_station, mavsdk_drone, node_status, silences_before_data_link_loss, until_logged,
)

pytestmark = pytest.mark.integration

SYSID = 2
NODE = f"cobot-{SYSID}"


async def insist(call, attempts: int = 6):
    """An action over a lossy link, as a robust ground script sends it: MAVSDK gives up after
    three unanswered tries (command or COMMAND_ACK lost), so try again; PX4 answers a repeated
    command again, and these commands are idempotent."""
    for attempt in range(attempts):
        try:
            return await call()
        except ActionError as exc:
            if exc.result is not ActionResult.TIMEOUT or attempt == attempts - 1:
                raise


async def link_to_homebase(node: str, sysid: int) -> tuple[int, int]:
    """(lost, delivered) on the link between the node and the homebase, as both ends count what
    they heard from the other (SS_LINK_STATS): the Cobot's telemetry toward the homebase makes the
    sample large, whatever little the homebase has to send."""
    cobot = await node_status(node, with_links=True)
    homebase = await node_status("homebase", with_links=True)
    rows = [next(row for row in cobot.links if row.peer == HOMEBASE_SYSID),
            next(row for row in homebase.links if row.peer == sysid)]
    return sum(row.lost for row in rows), sum(row.delivered for row in rows)


async def test_mavsdk_flies_through_30_percent_loss_and_the_stats_show_it(swarm):
    before = await link_to_homebase(NODE, SYSID)
    fault("loss", "30", "--link", f"homebase-{NODE}")
    try:
        assert "30% loss" in fault("list")
        async with mavsdk_drone(SYSID) as drone:
            telemetry, action = TelemetryAsync(drone), ActionAsync(drone)
            await first(telemetry.subscribe_health(), lambda h: h.is_armable, 60)
            await insist(action.arm)
            await insist(action.takeoff)
            await first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.0, 90)
            await insist(action.land)
            await first(telemetry.subscribe_armed(), lambda armed: not armed, 120)
        after = await link_to_homebase(NODE, SYSID)
    finally:
        fault("clear", "all")
    lost, delivered = after[0] - before[0], after[1] - before[1]
    share = lost / (lost + delivered)
    assert 0.2 < share < 0.45, (lost, delivered)  # 30 % injected on top of the link's own loss


async def test_partition_triggers_the_data_link_loss_failsafe_and_the_link_comes_back(swarm):
    rest = ",".join(["homebase"] + [f"cobot-{k}" for k in range(1, COBOTS + 1) if k != SYSID])
    async with mavsdk_drone(SYSID) as drone:
        telemetry, action, param = TelemetryAsync(drone), ActionAsync(drone), ParamAsync(drone)
        await param.set_param_int("NAV_DLL_ACT", 1)  # hold
        loss_t = await param.get_param_float("COM_DL_LOSS_T")
        try:
            await first(telemetry.subscribe_health(), lambda h: h.is_armable, 60)
            # armed before this MAVSDK's heartbeats reach it, the Cobot would fail safe at once: the
            # ground station it heard last is an earlier test's, gone for longer than COM_DL_LOSS_T
            await until_logged(lambda: hears_ground_station(swarm["run_dir"], SYSID, loss_t / 4), 60,
                               "the Cobot hears this ground station")
            await action.arm()
            await action.takeoff()
            await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 90)
            earlier = len(silences_before_data_link_loss(swarm["run_dir"], SYSID))
            fault("partition", rest, NODE)
            # cut off, the Cobot counts COM_DL_LOSS_T of silence, then fails safe (Hold, in its log)
            await until_logged(lambda: len(silences_before_data_link_loss(swarm["run_dir"], SYSID)) > earlier, 3 * loss_t,
                               "a data-link-loss failsafe")
            silences = silences_before_data_link_loss(swarm["run_dir"], SYSID)
            # counted from the last ground-station heartbeat it heard, in simulation time (the log's
            # stamps): MAVSDK beats once a wall second, several simulated seconds at --speed 3
            assert loss_t <= silences[earlier] < loss_t + 1.0
            fault("clear", "all")
            await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 60)  # the link is back
            await action.land()
            await first(telemetry.subscribe_armed(), lambda armed: not armed, 120)
        finally:
            fault("clear", "all")
            await param.set_param_int("NAV_DLL_ACT", 0)


async def test_corrupted_frames_are_dropped_by_their_crc_and_counted(swarm):
    cobot_before = (await node_status(NODE)).dropped
    homebase_before = (await node_status("homebase")).dropped
    fault("corrupt", "2e-3", "--link", f"homebase-{NODE}")
    gcs = Gcs(SYSID)
    armed = gcs.wait("HEARTBEAT", 10, lambda m: m.get_srcSystem() == SYSID).base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    try:
        acks = 0
        for _ in range(200):
            gcs.send(lambda m: m.command_long_send(SYSID, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                                   mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
            time.sleep(0.01)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            msg = gcs.conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
            if msg is not None and msg.get_srcSystem() == SYSID:
                acks += 1
        hb = gcs.wait("HEARTBEAT", 10, lambda m: m.get_srcSystem() == SYSID)
    finally:
        fault("clear", "all")
        gcs.close()
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED == armed  # nothing corrupted became a command
    assert 0 < acks < 200
    assert (await node_status(NODE)).dropped > cobot_before  # bad CRCs on the way up
    assert (await node_status("homebase")).dropped > homebase_before  # and on the way down
