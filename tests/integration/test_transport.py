"""The Zenoh transport through a real router: an inbox keeps what other sessions put on its keys,
each publisher's samples in order (Zenoh orders per publisher, not across keys), and never the
session's own puts; unicast radio keys reach only their next hop; a lockstep mailbox keeps the
newest step and lets go of its reader when interrupted, as a stepping node's SIGTERM does."""

import asyncio
import contextlib
import signal
import socket
import subprocess
import sys
import threading
import time

from fsw.core.keys import Keys
from fsw.core.transport import Transport

DEADLINE_S = 10.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _collect_until(inbox, *last: bytes) -> list[bytes]:
    got: list[bytes] = []
    loop = asyncio.get_running_loop()
    deadline = loop.time() + DEADLINE_S
    while not set(last) <= set(got):
        assert loop.time() < deadline, f"{last} never all arrived; got {got}"
        got += inbox.drain()
        await asyncio.sleep(0.01)
    return got


@contextlib.contextmanager
def two_sessions(loop):
    """Two client sessions on a router of their own."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    sessions = [Transport(endpoint, router=True).open(loop)]
    try:
        sessions += [Transport(endpoint).open(loop), Transport(endpoint).open(loop)]
        yield sessions[1:]
    finally:
        for s in reversed(sessions):
            s.close()


def test_inbox_takes_what_other_sessions_put_on_its_keys_only():
    async def run():
        with two_sessions(asyncio.get_running_loop()) as (other, me):
            keys = Keys("inbox-test")
            inbox = me.inbox(keys.radio("*"))
            mine = me.publisher(keys.radio("host-2"))
            theirs = other.publisher(keys.radio("host-1"))
            elsewhere = other.publisher(keys.status("host-1"))
            while not inbox.drain():  # the subscription has reached the other session
                theirs.put(b"probe")
                await asyncio.sleep(0.01)
            mine.put(b"own")
            theirs.put(b"step 1")
            elsewhere.put(b"not radio")
            theirs.put(b"step 2")
            got = [p for p in await _collect_until(inbox, b"step 2") if p != b"probe"]
            assert got == [b"step 1", b"step 2"]  # neither our own put nor another key

    asyncio.run(run())


def test_a_remote_only_latest_value_leaves_out_the_sessions_own_puts():
    """The fault keeper republishes the table it holds: it must not take its own republish back
    (a change crossing it on the wire would be undone for good)."""
    async def run():
        loop = asyncio.get_running_loop()
        with two_sessions(loop) as (writer, keeper):
            key = Keys("latest-test").ctl_faults
            held = keeper.latest(key, remote_only=True)
            everything = keeper.latest(key)
            republish, change = keeper.publisher(key), writer.publisher(key)
            deadline = loop.time() + DEADLINE_S
            while held.take() != b"change":  # the subscription has reached the writer
                assert loop.time() < deadline, "the writer's put never arrived"
                change.put(b"change")
                await asyncio.sleep(0.01)
            republish.put(b"stale")
            while everything.take() != b"stale":
                assert loop.time() < deadline, "the keeper's own put never came back to its session"
                await asyncio.sleep(0.01)
            assert held.take() != b"stale"  # (a late copy of the probing change may still come)

    asyncio.run(run())


def test_a_lockstep_mailbox_holds_the_newest_message_and_an_interrupt_frees_its_reader():
    async def run():
        with two_sessions(asyncio.get_running_loop()) as (sim, host):
            key = Keys("mailbox-test").hil_sensor("host-1")
            mailbox = host.lockstep_mailbox(key)
            step = sim.publisher(key, express=True)
            got: list = []
            reader = threading.Thread(target=lambda: got.append(mailbox.take()))
            reader.start()
            deadline = time.monotonic() + DEADLINE_S
            while reader.is_alive():  # until the subscription has reached the simulator's session
                assert time.monotonic() < deadline, "no step reached the mailbox"
                step.put(b"step 1")
                reader.join(0.01)
            assert got == [b"step 1"]
            step.put(b"step 2")
            step.put(b"step 3")
            while (newest := mailbox.take()) != b"step 3":  # a reader that fell behind skips to the newest
                assert newest in (b"step 1", b"step 2") and time.monotonic() < deadline
            reader = threading.Thread(target=lambda: got.append(mailbox.take()))
            reader.start()
            host.interrupt()
            reader.join(DEADLINE_S)
            assert not reader.is_alive() and got[-1] is None

    asyncio.run(run())


STOPPING_NODE = """
import signal, sys
from fsw.core.runtime import run_stepping_node

def main(transport, stop):
    mailbox = transport.lockstep_mailbox("stop-test/hil/host-1/sensor")
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})  # the signal must land on another thread
    print("blocked", flush=True)
    print("took", mailbox.take(), stop.is_set(), flush=True)
    return 0

sys.exit(run_stepping_node(main, sys.argv[1]))
"""


def test_a_stepping_node_blocked_in_its_mailbox_stops_on_sigterm():
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = Transport(endpoint, router=True).open()
    try:
        node = subprocess.Popen([sys.executable, "-c", STOPPING_NODE, endpoint], stdout=subprocess.PIPE, text=True)
        try:
            assert node.stdout.readline() == "blocked\n"
            node.send_signal(signal.SIGTERM)
            assert node.wait(timeout=DEADLINE_S) == 0
            assert node.stdout.read() == "took None True\n"
        finally:
            node.kill()
            node.wait()
    finally:
        router.close()
