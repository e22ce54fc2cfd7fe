"""Docking in a real swarm, driven by pymavlink as a ground station: Cobot 2 flies onto Cobot 1,
which turns over to lie face up; both report docked; the pair lands as one; they undock, Cobot 1
rights itself and both fly away. Every exchange goes over the simulated radio (the request from
Cobot 2 to Cobot 1 as well), so the ground station resends as it would over a real link."""

from __future__ import annotations

import math

import pytest

from fsw.core.mavlink import mav
from tests.integration.ground import Gcs

DOCKED = mav.SS_DOCK_STATE_DOCKED


@pytest.fixture
def gcs(swarm):
    stations = {sysid: Gcs(sysid) for sysid in (1, 2)}
    yield stations
    for g in stations.values():
        g.close()


def dock_state(g: Gcs, state: int, timeout: float):
    return g.wait("SS_DOCK_STATUS", timeout, lambda m: m.get_srcSystem() == g.sysid and m.state == state)


def test_cobot_2_docks_on_cobot_1_then_both_undock_and_fly_away(swarm, gcs):
    base, flier = gcs[1], gcs[2]
    flier.take_off()
    ack = flier.command(mav.MAV_CMD_SS_DOCK, 1, 0)
    assert ack.result in (mav.MAV_RESULT_IN_PROGRESS, mav.MAV_RESULT_ACCEPTED)
    if ack.result == mav.MAV_RESULT_IN_PROGRESS:  # the partner's verdict follows
        final = flier.wait("COMMAND_ACK", 60, lambda m: m.command == mav.MAV_CMD_SS_DOCK and m.result != ack.result)
        assert final.result == mav.MAV_RESULT_ACCEPTED
    turned = dock_state(base, mav.SS_DOCK_STATE_WAIT_PARTNER, 120)
    assert turned.role == mav.SS_DOCK_ROLE_BASE and turned.partner == 2
    on_base = dock_state(base, DOCKED, 240)
    on_flier = dock_state(flier, DOCKED, 120)
    assert on_base.partner == 2 and on_flier.partner == 1
    assert on_base.magnets_engaged == 12 and on_flier.magnets_engaged == 12
    assert on_flier.strength == pytest.approx(180.0)
    flier.wait("HEARTBEAT", 120, lambda m: m.get_srcSystem() == 2 and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    assert flier.command(mav.MAV_CMD_SS_UNDOCK).result == mav.MAV_RESULT_ACCEPTED
    dock_state(base, mav.SS_DOCK_STATE_IDLE, 120)
    dock_state(flier, mav.SS_DOCK_STATE_IDLE, 120)
    level = base.wait("ATTITUDE", 60, lambda m: m.get_srcSystem() == 1 and abs(m.roll) < math.radians(12))
    assert abs(level.pitch) < math.radians(12)  # back on its rotors
    base.take_off()  # and both fly again
    flier.wait("GLOBAL_POSITION_INT", 60, lambda m: m.get_srcSystem() == 2 and m.relative_alt > 1000)
