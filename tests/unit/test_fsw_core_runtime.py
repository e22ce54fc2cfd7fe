"""The process runtime's heap settling before a stepping node's loop."""

import gc

from fsw.core.runtime import GC_YOUNG_THRESHOLD, settle_heap


def test_settled_heap_is_frozen_and_collects_young_objects_less_often():
    threshold = gc.get_threshold()
    try:
        settle_heap()
        assert gc.get_freeze_count() > 0
        assert gc.get_threshold()[0] == GC_YOUNG_THRESHOLD
        cycle: list = []
        cycle.append(cycle)
        del cycle
        assert gc.collect() >= 1  # a cycle made after it is still collected
    finally:
        gc.unfreeze()
        gc.set_threshold(*threshold)
