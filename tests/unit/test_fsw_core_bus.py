"""Topic: latest value, generation counter, synchronous callbacks in subscription order."""

from fsw.core.bus import Topic


def test_initial_value_and_generation():
    t = Topic("x", 5)
    assert t.name == "x" and t.latest == 5 and t.generation == 0


def test_publish_updates_latest_and_generation():
    t = Topic("x", None)
    t.publish(1)
    t.publish(2)
    assert t.latest == 2 and t.generation == 2
    t.publish(2)  # the same value again still counts as a publication
    assert t.generation == 3


def test_callbacks_synchronous_in_order():
    t = Topic("x", 0)
    seen = []
    t.subscribe(lambda v: seen.append(("a", v, t.latest)))
    t.subscribe(lambda v: seen.append(("b", v)))
    t.publish(7)
    # latest is already updated when callbacks run
    assert seen == [("a", 7, 7), ("b", 7)]


def test_callback_can_publish_on_another_topic():
    a, b = Topic("a", 0), Topic("b", 0)
    a.subscribe(lambda v: b.publish(v * 2))
    a.publish(21)
    assert b.latest == 42 and b.generation == 1
