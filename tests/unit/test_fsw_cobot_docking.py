"""The docking machine: every row of both tables, time-outs, retries and aborts with reasons."""

import pytest

from fsw.cobot.docking import (
    ACTIVE_TABLE, BASE_TABLE, BASE_TIMEOUT_S, RETRIED, TIMEOUT_S, Docking, DockEvent, DockRole, DockState,
)

S, E = DockState, DockEvent
SECOND = 1_000_000


def machine(retries: int = 2):
    texts: list[tuple[int, str]] = []
    return Docking(retries, lambda sev, text: texts.append((sev, text))), texts


@pytest.mark.parametrize("role, table", [(DockRole.ACTIVE, ACTIVE_TABLE), (DockRole.BASE, BASE_TABLE)])
def test_every_row_of_each_table(role, table):
    for (state, event), target in table.items():
        d, _ = machine()
        d.start(role, 2, 0)
        d.machine.state = state  # the row under test
        assert d.handle(event, 5), (role, state, event)
        assert d.state is target, (role, state, event)


@pytest.mark.parametrize("role, table", [(DockRole.ACTIVE, ACTIVE_TABLE), (DockRole.BASE, BASE_TABLE)])
def test_an_event_without_a_row_changes_nothing(role, table):
    for state in DockState:
        for event in DockEvent:
            if (state, event) in table:
                continue
            d, _ = machine()
            d.start(role, 2, 0)
            d.machine.state = state
            assert not d.handle(event, 5) and d.state is state


def test_the_active_cobot_flies_onto_its_partner_and_docks():
    d, _ = machine()
    assert d.start(DockRole.ACTIVE, 1, 0) == "" and d.state is S.APPROACH
    for event, state in ((E.AT_POINT, S.ALIGN), (E.ALIGNED, S.DESCEND), (E.CONTACT, S.LATCH),
                         (E.SEATED, S.VERIFY), (E.LIFTED, S.DOCKED)):
        assert d.handle(event, 1) and d.state is state
    assert d.undock(2) == "" and d.state is S.RELEASE
    d.handle(E.RELEASED, 3)
    d.handle(E.SEPARATED, 4)
    assert d.state is S.IDLE


def test_the_base_turns_over_waits_and_rights_itself_after_undocking():
    d, _ = machine()
    d.start(DockRole.BASE, 2, 0)
    assert d.state is S.TURN_OVER
    for event in (E.TURNED, E.CONTACT, E.SEATED, E.LIFTED, E.UNDOCK, E.RELEASED, E.SEPARATED):
        assert d.handle(event, 1), event
    assert d.state is S.RIGHT
    d.handle(E.RIGHTED, 2)
    assert d.state is S.IDLE


def test_a_machine_already_docking_refuses_a_second_start_and_an_undock_needs_a_dock():
    d, _ = machine()
    d.start(DockRole.ACTIVE, 1, 0)
    assert d.start(DockRole.ACTIVE, 3, 0) == "already approach" and d.partner == 1
    assert d.undock(0) == "not docked (approach)"


def test_a_failed_latch_retries_from_the_alignment_then_aborts_with_the_reason():
    d, texts = machine(retries=2)
    d.start(DockRole.ACTIVE, 1, 0)
    for attempt in (1, 2):
        d.machine.state = S.LATCH
        d.fail("latch failed", attempt)
        assert d.state is S.ALIGN
        assert texts[-1] == (4, f"Docking: latch failed, retrying ({attempt} of 2)")
    d.machine.state = S.LATCH
    d.fail("latch failed", 3)
    assert d.state is S.IDLE and d.reason == "latch failed"
    assert texts[-1] == (4, "Docking aborted: latch failed")


def test_the_base_waits_again_after_a_failed_lift_test():
    d, _ = machine(retries=1)
    d.start(DockRole.BASE, 2, 0)
    d.machine.state = S.VERIFY
    d.fail("partner did not come along", 1)
    assert d.state is S.WAIT_PARTNER
    d.machine.state = S.VERIFY
    d.fail("partner did not come along", 2)
    assert d.state is S.RIGHT  # gave up: it rights itself


def test_every_timed_state_fails_after_its_time_out():
    for role, table, limits in ((DockRole.ACTIVE, ACTIVE_TABLE, TIMEOUT_S), (DockRole.BASE, BASE_TABLE, BASE_TIMEOUT_S)):
        states = {s for s, _ in table} & set(limits)
        for state in states:
            d, texts = machine(retries=0)
            d.start(role, 2, 0)
            d.machine.state = state
            d.entered_at = 0
            d.tick(int(limits[state] * SECOND))
            assert d.state is state, (role, state)  # not yet: at the limit
            d.tick(int(limits[state] * SECOND) + 1)
            assert d.state is not state, (role, state)
            assert f"{state.value} timed out" in texts[-1][1]


def test_the_base_waits_longer_in_contact_than_its_partner():
    assert BASE_TIMEOUT_S[S.LATCH] > TIMEOUT_S[S.LATCH] and BASE_TIMEOUT_S[S.VERIFY] > TIMEOUT_S[S.VERIFY]


def test_only_the_contact_latch_and_lift_test_are_retried():
    assert RETRIED == {S.DESCEND, S.LATCH, S.VERIFY}
    d, texts = machine(retries=5)
    d.start(DockRole.ACTIVE, 1, 0)
    d.fail("partner out of sight", 1)  # in APPROACH
    assert d.state is S.IDLE and texts[-1] == (4, "Docking aborted: partner out of sight")


def test_a_release_that_fails_leaves_the_pair_docked():
    d, texts = machine()
    d.start(DockRole.ACTIVE, 1, 0)
    d.machine.state = S.RELEASE
    d.fail("magnets still holding", 1)
    assert d.state is S.DOCKED and texts[-1] == (4, "Undocking failed: magnets still holding, still docked")


def test_abort_and_pull_apart_say_why():
    d, texts = machine()
    d.start(DockRole.ACTIVE, 1, 0)
    assert d.abort("commanded", 1) and d.state is S.IDLE and texts[-1] == (4, "Docking aborted: commanded")
    assert not d.abort("again", 2)  # nothing to abort
    d.machine.state = S.DOCKED
    assert d.pulled_apart(3) and d.state is S.IDLE and texts[-1] == (4, "Dock with 1 lost: pulled apart")


def test_entering_a_state_restarts_its_clock():
    d, _ = machine()
    d.start(DockRole.ACTIVE, 1, 7)
    assert d.entered_at == 7
    d.handle(E.AT_POINT, 9)
    assert d.entered_at == 9
