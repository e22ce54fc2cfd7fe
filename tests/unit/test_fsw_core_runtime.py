"""The process runtime's heap settling before a stepping node's loop."""

import gc
import subprocess
import sys

from fsw.core.runtime import GC_YOUNG_THRESHOLD, YIELD_TO_SIM_NICE, settle_heap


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


def test_yielding_to_the_simulator_lowers_the_priority_of_the_process_and_of_its_later_threads():
    script = ("import os, threading\n"
              "from fsw.core.runtime import yield_to_simulator\n"
              "before = os.getpriority(os.PRIO_PROCESS, 0)\n"
              "yield_to_simulator()\n"
              "seen = []\n"
              "t = threading.Thread(target=lambda: seen.append(os.getpriority(os.PRIO_PROCESS, 0)))\n"
              "t.start(); t.join()\n"
              "print(before, os.getpriority(os.PRIO_PROCESS, 0), seen[0])\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    before, after, thread = map(int, out.split())
    assert after == thread == min(19, before + YIELD_TO_SIM_NICE) > before
