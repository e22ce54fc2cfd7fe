"""Docking flown by two Cobots' flight software on two pybullet Cobots (tests/pair_loop.py): the
command's answers, the whole manoeuvre, a failed latch, a dock pulled apart, and refusals."""

import math

import pytest

from fsw.core.mavlink import (
    RESULT_ACCEPTED, RESULT_FAILED, RESULT_IN_PROGRESS, RESULT_TEMPORARILY_REJECTED, mav,
)
from fsw.core.rotation import q_to_euler
from fsw.cobot.docking import DockState
from fsw.cobot.topics import NavState
from tests.pair_loop import PairLoop

DOCK, UNDOCK = mav.MAV_CMD_SS_DOCK, mav.MAV_CMD_SS_UNDOCK


@pytest.fixture
def loop():
    pair = PairLoop({"SYS_FAILURE_EN": 1})
    pair.run(3.0)
    yield pair
    pair.close()


def take_off(loop, sysid):
    c = loop.cobots[sysid]
    cmd = c.fsw.commander
    assert cmd.request_mode(NavState.AUTO_TAKEOFF).ok and cmd.request_arm(loop.time_usec).ok
    assert loop.run(20, until=lambda: cmd.nav_state is NavState.AUTO_LOITER)


def state(loop, sysid) -> DockState:
    return loop.cobots[sysid].fsw.docking.machine.state


def both(loop, wanted: DockState):
    return lambda: state(loop, 1) is wanted and state(loop, 2) is wanted


def texts(loop, sysid):
    return [text for _, text in loop.cobots[sysid].texts]


def roll_deg(loop, sysid):
    c = loop.cobots[sysid]
    return math.degrees(q_to_euler(c.vehicle.sense(loop.time_usec, 0.004).truth.q)[0])


def test_a_flying_cobot_docks_on_one_that_turns_over_then_both_undock(loop):
    take_off(loop, 2)
    acks = loop.command(2, DOCK, 1, 0)
    assert [a.result for a in acks] == [RESULT_IN_PROGRESS]
    assert loop.run(5, until=lambda: state(loop, 2) is DockState.APPROACH)
    assert [a.result for a in loop.acks(2)] == [RESULT_ACCEPTED]  # the partner agreed: the final answer
    assert loop.run(10, until=lambda: state(loop, 1) is DockState.WAIT_PARTNER)
    assert abs(roll_deg(loop, 1)) > 165  # on its back, docking face up
    assert loop.run(60, until=both(loop, DockState.DOCKED))
    assert "Docked with 2" in texts(loop, 1) and "Docked with 1" in texts(loop, 2)
    base, top = (loop.cobots[k].vehicle for k in (1, 2))
    assert base.dock.latched == 12 and top.dock.latched == 12
    # the pair landed as one; the base disarms when the top's setpoint goes idle, a moment after the top
    assert loop.run(30, until=lambda: not any(loop.cobots[k].fsw.commander.armed for k in (1, 2)))
    assert [a.result for a in loop.command(2, UNDOCK)] == [RESULT_ACCEPTED]
    assert loop.run(30, until=both(loop, DockState.IDLE))
    assert "Undocked from 2" in texts(loop, 1) and "Undocked from 1" in texts(loop, 2)
    assert abs(roll_deg(loop, 1)) < 12  # righted itself
    assert top.state[0][2] > 1.0 and base.state[0][2] < 0.15  # the flier climbed away


def test_the_lift_test_lifts_the_partner_along(loop):
    take_off(loop, 2)
    loop.command(2, DOCK, 1, 0)
    assert loop.run(60, until=lambda: state(loop, 2) is DockState.VERIFY)
    rest = loop.cobots[1].vehicle.state[0][2]
    assert loop.run(10, until=lambda: state(loop, 2) is DockState.DOCKED)
    assert loop.cobots[1].vehicle.state[0][2] > rest + 0.08
    assert loop.cobots[2].fsw.bus.dock_status.latest.joint_force > 0.7  # the base hung on the dock


def test_a_failed_latch_is_retried_then_the_dock_is_aborted(loop):
    take_off(loop, 2)
    c2 = loop.cobots[2]
    assert loop.command(2, mav.MAV_CMD_INJECT_FAILURE, mav.FAILURE_UNIT_SS_DOCK_LATCH, mav.FAILURE_TYPE_OFF, 0)[0].result \
        == RESULT_ACCEPTED
    loop.command(2, DOCK, 1, 0)
    assert loop.run(150, until=lambda: "Docking aborted: latch timed out after 3 s" in texts(loop, 2))
    assert "Docking: latch timed out after 3 s, retrying (1 of 2)" in texts(loop, 2)
    assert "Docking: latch timed out after 3 s, retrying (2 of 2)" in texts(loop, 2)
    assert state(loop, 2) is DockState.IDLE
    assert loop.run(10, until=lambda: c2.fsw.bus.dock_setpoint.latest is None)  # it backed off, and holds
    assert c2.vehicle.state[0][2] - loop.cobots[1].vehicle.state[0][2] > 0.7
    assert loop.run(20, until=lambda: state(loop, 1) is DockState.IDLE)  # the base gave up too, upright again
    assert "Docking aborted: partner 2 gave up" in texts(loop, 1)
    assert abs(roll_deg(loop, 1)) < 12


def test_a_pull_beyond_the_magnets_force_separates_the_pair_and_both_say_so(loop):
    take_off(loop, 2)
    loop.command(2, DOCK, 1, 0)
    assert loop.run(60, until=both(loop, DockState.DOCKED))
    base = loop.cobots[1].vehicle
    for _ in range(100):  # 0.4 s of a 300 N snag on the base: far beyond the 180 N hold
        pos = base.state[0]
        loop.world.apply(base.body, pos, (0.0, 0.0, -300.0), (0.0, 0.0, 0.0))
        loop.step()
    assert loop.run(2, until=lambda: state(loop, 1) is not DockState.DOCKED and state(loop, 2) is not DockState.DOCKED)
    assert "Dock with 2 lost: pulled apart" in texts(loop, 1)
    assert "Dock with 1 lost: pulled apart" in texts(loop, 2)


def test_a_dock_with_a_flying_partner_is_refused_with_its_reason(loop):
    take_off(loop, 1)
    take_off(loop, 2)
    assert [a.result for a in loop.command(2, DOCK, 1, 0)] == [RESULT_IN_PROGRESS]
    loop.run(1.0)
    assert [a.result for a in loop.acks(2)] == [RESULT_TEMPORARILY_REJECTED]
    assert "Dock denied: flying" in texts(loop, 1) and "Dock denied: partner 1 refused" in texts(loop, 2)
    assert state(loop, 1) is DockState.IDLE and state(loop, 2) is DockState.IDLE


def test_a_dock_with_a_cobot_that_never_answers_fails(loop):
    take_off(loop, 2)
    assert [a.result for a in loop.command(2, DOCK, 3, 0)] == [RESULT_IN_PROGRESS]  # no Cobot 3 in this pair
    loop.run(5.0)
    assert [a.result for a in loop.acks(2)] == [RESULT_FAILED]
    assert "Dock denied: partner 3 does not answer (unknown or out of range)" in texts(loop, 2)


def test_a_dock_with_an_already_docked_partner_is_refused(loop):
    take_off(loop, 2)
    loop.command(2, DOCK, 1, 0)
    assert loop.run(60, until=both(loop, DockState.DOCKED))
    c1 = loop.cobots[1]
    answer = c1.fsw.docking.dock(3, 1, 3, (3, 1), loop.time_usec)  # Cobot 3 asks it to be its base
    assert answer.result == RESULT_TEMPORARILY_REJECTED and answer.reason == "Dock denied: docked with 2"


def test_a_repeated_dock_command_is_answered_the_same(loop):
    take_off(loop, 2)
    assert loop.command(2, DOCK, 1, 0)[0].result == RESULT_IN_PROGRESS
    assert loop.command(2, DOCK, 1, 0)[0].result == RESULT_IN_PROGRESS  # a ground station resending
    assert loop.run(5, until=lambda: state(loop, 2) is DockState.APPROACH)
    assert loop.command(2, DOCK, 1, 0)[0].result == RESULT_ACCEPTED
    assert loop.command(2, DOCK, 3, 0)[0].result == RESULT_TEMPORARILY_REJECTED


def test_a_dock_that_was_latched_before_the_flight_software_started_is_kept():
    """A restarted Cobot finds its dock latched: permanent magnets hold without power, and only
    a dock its own failed attempt left is released."""
    pair = PairLoop()
    try:
        base, top = pair.cobots[1].vehicle, pair.cobots[2].vehicle
        east, north, _ = base.state[0]
        pair.world.place(base.body, (east, north, 0.101), (0.0, 1.0, 0.0, 0.0))
        pair.world.place(top.body, (east, north, 0.302), (1.0, 0.0, 0.0, 0.0))
        pair.run(3.0)
        assert pair.docking.joints and not pair.cobots[2].fsw.magnets_powered()
        assert state(pair, 1) is DockState.IDLE and state(pair, 2) is DockState.IDLE
    finally:
        pair.close()
