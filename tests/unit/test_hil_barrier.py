"""Lockstep barrier: joins, waits, stale answers, timeouts, rejoin, removal."""

import pytest

from hil.barrier import LockstepBarrier


def test_timeout_must_be_positive():
    with pytest.raises(ValueError):
        LockstepBarrier(0)
    with pytest.raises(ValueError):
        LockstepBarrier(-1.0)


def test_empty_barrier_completes_at_once():
    b = LockstepBarrier(1.0)
    b.begin_step(4000, now=0.0)
    assert b.complete and b.step_time == 4000 and b.deadline == 1.0


def test_join_on_first_answer_from_next_step():
    b = LockstepBarrier(1.0)
    b.begin_step(0, now=0.0)
    assert b.answer(1, 0) is True  # joined
    assert b.members == {1}
    assert b.complete  # not waited for in the step it joined
    assert b.answer(1, 0) is False  # a member's answer is not a join
    b.begin_step(4000, now=0.01)
    assert not b.complete


def test_waits_for_every_member():
    b = LockstepBarrier(1.0)
    for s in (1, 2, 3):
        b.answer(s, 0)
    b.begin_step(4000, now=0.0)
    assert not b.complete
    b.answer(2, 4000)
    b.answer(3, 4000)
    assert not b.complete
    b.answer(1, 4000)
    assert b.complete


def test_stale_answers_ignored():
    b = LockstepBarrier(1.0)
    b.answer(1, 0)
    b.begin_step(8000, now=0.0)
    assert b.answer(1, 4000) is False  # the previous step's answer, late
    assert not b.complete
    assert b.answer(1, 12000) is False  # from the future: not this step either
    assert not b.complete
    b.answer(1, 8000)
    assert b.complete


def test_expire_drops_silent_members_after_timeout():
    b = LockstepBarrier(0.5)
    for s in (3, 1, 2):
        b.answer(s, 0)
    b.begin_step(4000, now=10.0)
    b.answer(2, 4000)
    assert b.expire(10.49) == []  # before the deadline
    assert b.members == {1, 2, 3}
    assert b.expire(10.5) == [1, 3]  # sorted
    assert b.members == {2}
    assert b.complete
    assert b.expire(11.0) == []  # nothing left to drop


def test_expire_nothing_when_complete():
    b = LockstepBarrier(0.5)
    b.answer(1, 0)
    b.begin_step(4000, now=0.0)
    b.answer(1, 4000)
    assert b.expire(100.0) == []
    assert b.members == {1}


def test_dropped_member_rejoins():
    b = LockstepBarrier(0.5)
    b.answer(1, 0)
    b.begin_step(4000, now=0.0)
    assert b.expire(1.0) == [1]
    b.begin_step(8000, now=1.0)
    assert b.complete  # no longer waited for
    assert b.answer(1, 4000) is True  # any answer, even a stale one, rejoins
    assert b.members == {1}
    b.begin_step(12000, now=1.1)
    assert not b.complete
    b.answer(1, 12000)
    assert b.complete


def test_remove():
    b = LockstepBarrier(1.0)
    b.answer(1, 0)
    b.answer(2, 0)
    b.begin_step(4000, now=0.0)
    b.answer(2, 4000)
    b.remove(1)
    assert b.complete and b.members == {2}
    b.remove(99)  # unknown: no error
    b.begin_step(8000, now=0.1)
    assert not b.complete
    b.remove(2)
    assert b.complete and b.members == set()


def test_deadline_moves_with_each_step():
    b = LockstepBarrier(2.0)
    b.begin_step(0, now=5.0)
    assert b.deadline == 7.0
    b.begin_step(4000, now=6.0)
    assert b.deadline == 8.0


def test_a_vehicle_that_appeared_is_waited_for_at_its_first_step_and_joins_with_its_answer():
    b = LockstepBarrier(0.5)
    b.expect(4)
    b.begin_step(0, now=0.0)
    assert not b.complete  # no step passes before it can answer
    assert b.answer(4, 0) is True  # its first answer joins it, and counts for this step
    assert b.complete and b.members == {4}
    b.expect(4)  # a member appearing again (its host restarted elsewhere) is a member still
    b.begin_step(4000, now=0.01)
    b.answer(4, 4000)
    assert b.complete


def test_a_vehicle_that_appeared_and_stays_silent_is_no_member_to_drop_and_not_waited_for_again():
    b = LockstepBarrier(0.5)
    b.answer(1, 0)
    b.expect(2)
    b.begin_step(4000, now=10.0)
    b.answer(1, 4000)
    assert not b.complete
    assert b.expire(10.5) == []  # never a member: nothing to cut
    assert b.members == {1}
    b.begin_step(8000, now=10.6)
    b.answer(1, 8000)
    assert b.complete  # not waited for any more; it joins when it answers
    assert b.answer(2, 8000) is True and b.members == {1, 2}


def test_a_vehicle_that_appeared_and_vanished_is_not_waited_for():
    b = LockstepBarrier(0.5)
    b.expect(3)
    b.remove(3)
    b.begin_step(0, now=0.0)
    assert b.complete
