"""The Zenoh transport through a real router: an inbox keeps what other sessions put on its keys,
each publisher's samples in order (Zenoh orders per publisher, not across keys), and never the
session's own puts; unicast radio keys reach only their next hop; what one session offers, another
can ask for (as a host asks for the simulator's lockstep port); a stepping node blocked in its
lockstep link stops on SIGTERM."""

import asyncio
import contextlib
import signal
import socket
import subprocess
import sys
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


def test_what_a_session_offers_another_can_ask_for():
    async def run():
        with two_sessions(asyncio.get_running_loop()) as (sim, host):
            key = Keys("offer-test").sim_lockstep
            assert host.ask(key, 0.2) is None  # nothing offers it yet
            sim.offer(key, b"40123")
            deadline = time.monotonic() + DEADLINE_S
            while (answer := host.ask(key, 1.0)) is None:  # until the queryable has reached the router
                assert time.monotonic() < deadline, "the offer never answered"
            assert answer == b"40123"

    asyncio.run(run())


STOPPING_NODE = """
import signal, sys
from fsw.core.runtime import run_stepping_node

from hil.link import HostLink

def main(transport, stop):
    link = HostLink.connect(("127.0.0.1", int(sys.argv[2])), "host-1")
    transport.on_interrupt(link.close)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})  # the signal must land on another thread
    print("blocked", flush=True)
    print("took", link.take(), stop.is_set(), flush=True)
    return 0

sys.exit(run_stepping_node(main, sys.argv[1]))
"""


def test_a_stepping_node_blocked_in_its_lockstep_link_stops_on_sigterm():
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = Transport(endpoint, router=True).open()
    simulator = socket.create_server(("127.0.0.1", 0))  # accepts, never sends a step
    try:
        node = subprocess.Popen([sys.executable, "-c", STOPPING_NODE, endpoint, str(simulator.getsockname()[1])],
                                stdout=subprocess.PIPE, text=True)
        try:
            assert node.stdout.readline() == "blocked\n"
            node.send_signal(signal.SIGTERM)
            assert node.wait(timeout=DEADLINE_S) == 0
            assert node.stdout.read() == "took None True\n"
        finally:
            node.kill()
            node.wait()
    finally:
        simulator.close()
        router.close()
