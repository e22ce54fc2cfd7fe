"""The morphology in a real swarm, driven by pymavlink as a ground station: Cobot 2 flies onto
Cobot 1, which turns over to lie face up; both report docked after the lift test; the pair lands
as one, rolls 20 m on the pad in ROLL through 30 % loss injected between the two Cobots (the
base follows the top's setpoint over that link), flies docked to a point 5 m away and lands;
they undock, Cobot 1 rights itself and both fly away. Every exchange goes over the simulated
radio (the Cobots' own as well), so the ground station resends as it would over a real link."""

from __future__ import annotations

import math
import time

import pytest

from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import mav
from fsw.cobot.topics import NavState
from tests.integration.ground import Gcs, fault, mode_is

DOCKED = mav.SS_DOCK_STATE_DOCKED
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
VELOCITY_ONLY = 0b110111000111
ROLL_SPEED = 0.4  # m/s


@pytest.fixture
def gcs(swarm):
    stations = {sysid: Gcs(sysid) for sysid in (1, 2)}
    yield stations
    for g in stations.values():
        g.close()


def dock_state(g: Gcs, state: int, timeout: float):
    return g.wait("SS_DOCK_STATUS", timeout, lambda m: m.get_srcSystem() == g.sysid and m.state == state)


def where(g: Gcs, origin: GeoOrigin | None = None):
    """The Cobot's (north, east) from its GLOBAL_POSITION_INT, around `origin` (or itself)."""
    msg = g.wait("GLOBAL_POSITION_INT", 30, lambda m: m.get_srcSystem() == g.sysid)
    lat, lon = msg.lat * 1e-7, msg.lon * 1e-7
    origin = origin or GeoOrigin(lat, lon, 0.0)
    north, east, _ = origin.to_local(lat, lon, 0.0)
    return origin, (north, east)


def roll_north(g: Gcs, metres: float, timeout: float) -> float:
    """Stream a northward velocity setpoint (as offboard control streams it) until the Cobot is
    `metres` north of where it started; how far it went."""
    origin, _ = where(g)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        g.send(lambda m: m.set_position_target_local_ned_send(0, g.sysid, 1, mav.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY,
                                                               0, 0, 0, ROLL_SPEED, 0, 0, 0, 0, 0, 0, 0))
        msg = g.conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.1)
        if msg is not None and msg.get_srcSystem() == g.sysid:
            north, _, _ = origin.to_local(msg.lat * 1e-7, msg.lon * 1e-7, 0.0)
            if north >= metres:
                return north
    raise AssertionError(f"did not roll {metres} m north within {timeout} s")


def take_off_docked(g: Gcs, timeout: float) -> None:
    """NAV_TAKEOFF, asked again while the pair still rolls back to lying top up (refused: it lies on its side)."""
    assert g.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    deadline = time.monotonic() + timeout
    while g.command(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7).result != mav.MAV_RESULT_ACCEPTED:
        assert time.monotonic() < deadline, "the docked pair never took off"
    g.wait("HEARTBEAT", 60, mode_is(g.sysid, NavState.AUTO_LOITER))


def test_dock_roll_fly_docked_undock_and_fly_away(swarm, gcs):
    base, flier = gcs[1], gcs[2]
    flier.take_off()
    ack = flier.command(mav.MAV_CMD_SS_DOCK, 1, 0)
    assert ack.result in (mav.MAV_RESULT_IN_PROGRESS, mav.MAV_RESULT_ACCEPTED)
    if ack.result == mav.MAV_RESULT_IN_PROGRESS:  # the partner's verdict follows
        final = flier.wait("COMMAND_ACK", 60, lambda m: m.command == mav.MAV_CMD_SS_DOCK and m.result != ack.result)
        assert final.result == mav.MAV_RESULT_ACCEPTED
    turned = dock_state(base, mav.SS_DOCK_STATE_WAIT_PARTNER, 120)
    assert turned.role == mav.SS_DOCK_ROLE_BASE and turned.partner == 2
    dock_state(flier, mav.SS_DOCK_STATE_VERIFY, 240)  # the lift test
    on_base = dock_state(base, DOCKED, 120)
    on_flier = dock_state(flier, DOCKED, 120)
    assert on_base.partner == 2 and on_flier.partner == 1
    assert on_base.magnets_engaged == 12 and on_flier.magnets_engaged == 12
    assert on_flier.strength == pytest.approx(180.0)
    flier.wait("HEARTBEAT", 120, lambda m: m.get_srcSystem() == 2 and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)

    fault("loss", "30", "--link", "cobot-1-cobot-2")
    try:
        roll = NavState.ROLL.px4_mode
        assert flier.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, *roll).result == mav.MAV_RESULT_ACCEPTED
        assert flier.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
        base.wait("HEARTBEAT", 30, mode_is(1, NavState.PAIR_FOLLOW))  # the base follows the top's setpoint
        assert roll_north(flier, 20.0, 240) >= 20.0
        following = base.wait("HEARTBEAT", 10, mode_is(1, NavState.PAIR_FOLLOW))
        assert following.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
        dock_state(flier, DOCKED, 10)  # rolled as one cylinder
    finally:
        fault("clear", "all")

    take_off_docked(flier, 120)
    origin, start = where(flier)
    lat, lon, _ = origin.to_global(start[0], start[1] + 5.0, 0.0)
    assert flier.command(mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, lat, lon, math.nan).result == mav.MAV_RESULT_ACCEPTED
    deadline = time.monotonic() + 120
    while math.dist(where(flier, origin)[1], (start[0], start[1] + 5.0)) > 0.5:
        assert time.monotonic() < deadline, "the docked pair did not reach the point 5 m east"
    flier.land()
    dock_state(base, DOCKED, 10)
    base.wait("HEARTBEAT", 60, lambda m: m.get_srcSystem() == 1 and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)

    assert flier.command(mav.MAV_CMD_SS_UNDOCK).result == mav.MAV_RESULT_ACCEPTED
    dock_state(base, mav.SS_DOCK_STATE_IDLE, 120)
    dock_state(flier, mav.SS_DOCK_STATE_IDLE, 120)
    level = base.wait("ATTITUDE", 60, lambda m: m.get_srcSystem() == 1 and abs(m.roll) < math.radians(12))
    assert abs(level.pitch) < math.radians(12)  # back on its rotors
    base.take_off()  # and both fly again
    flier.wait("GLOBAL_POSITION_INT", 60, lambda m: m.get_srcSystem() == 2 and m.relative_alt > 1000)
