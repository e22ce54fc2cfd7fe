"""StateMachine: table rows, refusal of events without a row, change callback."""

from enum import Enum

from fsw.core.fsm import StateMachine


class S(Enum):
    A = 1
    B = 2
    C = 3


class E(Enum):
    GO = 1
    BACK = 2
    STAY = 3


TABLE = {(S.A, E.GO): S.B, (S.B, E.GO): S.C, (S.B, E.BACK): S.A, (S.C, E.STAY): S.C}


def make():
    changes = []
    sm = StateMachine("test", TABLE, S.A, lambda old, new, ev: changes.append((old, new, ev)))
    return sm, changes


def test_rows_are_the_table():
    sm, _ = make()
    assert sorted(sm.rows(), key=str) == sorted([(s, e, n) for (s, e), n in TABLE.items()], key=str)


def test_every_row_transitions():
    for state, event, nxt in make()[0].rows():
        sm, changes = make()
        sm.state = state
        assert sm.allows(event)
        assert sm.handle(event) is True
        assert sm.state is nxt
        assert changes == ([] if nxt is state else [(state, nxt, event)])


def test_events_without_row_refused_and_unchanged():
    for state in S:
        for event in E:
            if (state, event) in TABLE:
                continue
            sm, changes = make()
            sm.state = state
            assert not sm.allows(event)
            assert sm.handle(event) is False
            assert sm.state is state and changes == []


def test_self_loop_accepted_without_callback():
    sm, changes = make()
    sm.state = S.C
    assert sm.handle(E.STAY) and sm.state is S.C and changes == []


def test_sequence_and_no_callback():
    sm = StateMachine("plain", TABLE, S.A)
    assert sm.handle(E.GO) and sm.handle(E.BACK) and sm.state is S.A


def test_table_is_copied():
    table = dict(TABLE)
    sm = StateMachine("copy", table, S.A)
    table[(S.A, E.STAY)] = S.C
    assert not sm.allows(E.STAY)
