"""The transport's wake-up of a thread that waits on Zenoh arrivals (the sim's lockstep loop)."""

import threading

from fsw.core.transport import Wake


def test_a_wake_is_taken_once_however_often_it_was_set():
    wake = Wake()
    assert not wake.wait(0.0)
    wake.set()
    wake.set()
    assert wake.wait(0.0)
    assert not wake.wait(0.01)


def test_a_wake_set_by_another_thread_frees_its_waiter():
    wake = Wake()
    setter = threading.Timer(0.05, wake.set)
    setter.start()
    assert wake.wait(10.0)
    setter.join()


def test_a_deadline_already_past_does_not_block():
    assert not Wake().wait(-1.0)
