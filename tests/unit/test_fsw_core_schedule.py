"""The schedule table: order, dividers, wake-ups by topic and the bounded dt of each module."""

import pytest

from fsw.core.bus import Topic
from fsw.core.schedule import Module, Schedule

STEP_US = 4000  # 250 Hz


class Recorder(Module):
    def __init__(self, name: str, log: list):
        self.name = name
        self.log = log

    def update(self, now: int, dt: float) -> None:
        self.log.append((self.name, now, round(dt, 6)))


def run(schedule: Schedule, steps: int, start: int = 0) -> None:
    for k in range(steps):
        schedule.run(start + k * STEP_US)


def test_modules_run_in_table_order_on_their_dividers():
    log: list = []
    s = Schedule(250, [(Recorder("fast", log), 1), (Recorder("slow", log), 5)])
    run(s, 11)
    assert [t for name, t, _ in log if name == "slow"] == [0, 20_000, 40_000]
    assert [name for name, t, _ in log if t == 20_000] == ["fast", "slow"]
    assert len([1 for name, _, _ in log if name == "fast"]) == 11


def test_a_module_runs_with_the_time_since_its_last_run():
    log: list = []
    s = Schedule(250, [(Recorder("slow", log), 5)])
    for t in (0, 4000, 8000, 12000, 16000, 20_000, 24_000, 28_000, 32_000, 36_000, 50_000):
        s.run(t)  # the last step came 14 ms late
    assert [(t, dt) for _, t, dt in log] == [(0, 0.02), (20_000, 0.02), (50_000, 0.03)]


def test_a_gap_beyond_twice_the_period_counts_as_one_period():
    log: list = []
    s = Schedule(250, [(Recorder("fast", log), 1)])
    s.run(0)
    s.run(1_000_000)  # the simulator stalled for a second
    assert [dt for _, _, dt in log] == [0.004, 0.004]


def test_a_topic_wakes_a_module_between_its_dividers():
    log: list = []
    s = Schedule(250, [(Recorder("first", log), 1), (Recorder("woken", log), 5)])
    topic: Topic[int] = Topic("t", 0)
    topic.subscribe(s.waker("woken"))
    run(s, 2)
    topic.publish(1)
    s.run(2 * STEP_US)
    s.run(3 * STEP_US)
    woken = [(t, dt) for name, t, dt in log if name == "woken"]
    assert woken == [(0, 0.02), (2 * STEP_US, 0.008)]  # once, at the step after the publication


def test_a_module_woken_by_itself_runs_in_the_next_pass():
    log: list = []

    class SelfWaking(Recorder):
        def update(self, now: int, dt: float) -> None:
            super().update(now, dt)
            if now == 0:
                topic.publish(1)

    topic: Topic[int] = Topic("t", 0)
    s = Schedule(250, [(SelfWaking("m", log), 5)])
    topic.subscribe(s.waker("m"))
    run(s, 3)
    assert [t for _, t, _ in log] == [0, STEP_US]


def test_the_table_lists_each_module_and_its_rate():
    s = Schedule(250, [(Recorder("a", []), 1), (Recorder("b", []), 5)])
    assert s.table() == [("a", 250.0), ("b", 50.0)]


def test_a_module_twice_or_a_zero_divider_is_refused():
    with pytest.raises(ValueError, match="twice"):
        Schedule(250, [(Recorder("a", []), 1), (Recorder("a", []), 5)])
    with pytest.raises(ValueError, match="divider"):
        Schedule(250, [(Recorder("a", []), 0)])
