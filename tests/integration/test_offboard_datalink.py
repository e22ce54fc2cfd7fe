"""Cobot 2 driven as PX4 SITL is: a MAVSDK offboard velocity square and the offboard-loss
failsafe when the stream stops; the data-link-loss failsafe when the ground station's HEARTBEAT
stops; MAVProxy (from PyPI, scripted) switching the mode, arming and taking off."""

from __future__ import annotations

import asyncio
import math
import subprocess
import sys
import time

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, VelocityNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

from fsw.core.mavlink import mav
from fsw.core.tlog import read_tlog
from fsw.cobot.topics import NavState
from tests.integration.ground import (
    Gcs, disarmed, first, hears_ground_station, int_wire, mavsdk_drone, mode_is, silences_before_data_link_loss,
    until_logged,
)

pytestmark = pytest.mark.integration

SYSID = 2
SPEED_MPS = 1.0
LEG_M = 3.0
LEGS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # north, east, south, west


def angle(a: tuple[float, float], b: tuple[float, float]) -> float:
    """The angle between two horizontal vectors."""
    dot = a[0] * b[0] + a[1] * b[1]
    return math.acos(max(-1.0, min(1.0, dot / (math.hypot(*a) * math.hypot(*b)))))


def relative_alt(gcs: Gcs) -> float:
    return gcs.wait("GLOBAL_POSITION_INT", 10, lambda m: m.get_srcSystem() == SYSID).relative_alt / 1000


async def test_offboard_velocity_square_then_offboard_loss(swarm):
    async with mavsdk_drone(SYSID) as drone:
        telemetry, action, offboard, param = TelemetryAsync(drone), ActionAsync(drone), OffboardAsync(drone), ParamAsync(drone)
        await param.set_param_int("COM_OBL_RC_ACT", 5)  # hold when the offboard stream is lost
        await first(telemetry.subscribe_health(), lambda h: h.is_local_position_ok and h.is_armable, 60)
        await action.arm()
        await action.takeoff()
        await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 60)
        await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await offboard.start()
        await first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 10)
        start = await first(telemetry.subscribe_position_velocity_ned(), lambda pv: True, 5)
        corners = [start.position]
        for north, east in LEGS:
            await offboard.set_velocity_ned(VelocityNedYaw(north * SPEED_MPS, east * SPEED_MPS, 0.0, 0.0))
            p0 = (await first(telemetry.subscribe_position_velocity_ned(), lambda pv: True, 5)).position

            def far(pv, p0=p0):
                return math.hypot(pv.position.north_m - p0.north_m, pv.position.east_m - p0.east_m) >= LEG_M

            corner = await first(telemetry.subscribe_position_velocity_ned(), far, 60)
            v = corner.velocity
            assert abs(math.hypot(v.north_m_s, v.east_m_s) - SPEED_MPS) < 0.3  # flying the commanded speed
            assert angle((v.north_m_s, v.east_m_s), (north, east)) < math.radians(15)  # in its direction
            corners.append(corner.position)
        # each side of the square runs the way its leg was commanded, and the square is flown level
        for (north, east), a, b in zip(LEGS, corners, corners[1:]):
            assert angle((b.north_m - a.north_m, b.east_m - a.east_m), (north, east)) < math.radians(35)
        assert max(abs(c.down_m - start.position.down_m) for c in corners) < 0.6
    # leaving MAVSDK stops the setpoint stream: after COM_OF_LOSS_T the Cobot holds
    gcs = Gcs(SYSID)
    try:
        gcs.wait("HEARTBEAT", 20, mode_is(SYSID, NavState.AUTO_LOITER))
        assert gcs.wait("HEARTBEAT", 5, lambda m: m.get_srcSystem() == SYSID).base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
        assert relative_alt(gcs) > 1.5
        gcs.land()  # the user takes over from the failsafe
    finally:
        gcs.close()
    await asyncio.sleep(1.0)
    texts = [r.msg.text for r in read_tlog(swarm["run_dir"] / "logs" / f"cobot-{SYSID}.tlog").records
             if r.msg.get_type() == "STATUSTEXT"]
    assert any(t.startswith("Failsafe activated: AUTO_LOITER") for t in texts), texts


def set_dll_act(gcs: Gcs, action: int) -> None:
    """PARAM_SET NAV_DLL_ACT, resent until its PARAM_VALUE shows the value (the radio may lose either)."""
    gcs.request(lambda m: m.param_set_send(SYSID, 1, b"NAV_DLL_ACT", int_wire(action), mav.MAV_PARAM_TYPE_INT32),
                "PARAM_VALUE", lambda m: m.param_id == "NAV_DLL_ACT" and m.param_value == int_wire(action))


def test_data_link_loss_lands_after_com_dl_loss_t(swarm):
    gcs = Gcs(SYSID)
    try:
        set_dll_act(gcs, 3)
        loss_t = 10.0  # COM_DL_LOSS_T default
        asyncio.run(until_logged(lambda: hears_ground_station(swarm["run_dir"], SYSID, loss_t / 4), 60,
                                 "the Cobot hears this ground station"))
        gcs.take_off()
        earlier = len(silences_before_data_link_loss(swarm["run_dir"], SYSID))
        gcs.stop_heartbeat()
        gcs.wait("HEARTBEAT", 60, mode_is(SYSID, NavState.AUTO_LAND))
        asyncio.run(until_logged(lambda: len(silences_before_data_link_loss(swarm["run_dir"], SYSID)) > earlier, 5,
                                 "the data-link-loss STATUSTEXT in the log"))  # sent as the mode changed
        silences = silences_before_data_link_loss(swarm["run_dir"], SYSID)
        # counted from the last ground-station heartbeat the Cobot heard, in simulation time
        assert loss_t <= silences[earlier] < loss_t + 1.0, silences
        gcs.wait("HEARTBEAT", 120, disarmed(SYSID))
    finally:
        set_dll_act(gcs, 0)
        gcs.close()


def test_mavproxy_switches_mode_arms_and_takes_off(swarm):
    """MAVProxy on the GCS link (14550), scripted and non-interactive as against PX4 SITL.

    Its `--cmd` runs before the link is up (an udpin link can send only after it has received),
    so each command repeats once a second. MAVProxy's `mode NAME` cannot set a PX4 mode (it
    passes PX4's mode tuple where pymavlink wants the name), so the switch to TAKEOFF is the
    DO_SET_MODE command long, exactly what `mode TAKEOFF` would send."""
    cmd = [sys.executable, "-m", "MAVProxy.mavproxy", "--master=udpin:0.0.0.0:14550", f"--target-system={SYSID}",
           "--target-component=1", "--non-interactive", "--default-modules=cmdlong,arm,link,misc",
           "--cmd=repeat add 1 long DO_SET_MODE 1 4 2; repeat add 1 arm throttle; repeat add 1 takeoff 3"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            cwd=swarm["run_dir"])
    gcs = Gcs(SYSID)
    try:
        deadline = time.monotonic() + 90
        while not (gcs.wait("HEARTBEAT", 10, lambda m: m.get_srcSystem() == SYSID).base_mode
                   & mav.MAV_MODE_FLAG_SAFETY_ARMED and relative_alt(gcs) > 2.0):
            assert time.monotonic() < deadline, "MAVProxy did not arm and take off the Cobot"
    finally:
        proc.terminate()
        try:
            out = proc.communicate(timeout=20)[0].decode(errors="replace")
        finally:
            if proc.poll() is None:
                proc.kill()
        gcs.land()
        gcs.close()
    for ack in ("DO_SET_MODE: ACCEPTED", "COMPONENT_ARM_DISARM: ACCEPTED", "NAV_TAKEOFF: ACCEPTED"):
        assert f"Got COMMAND_ACK: {ack}" in out, out[-2000:]
