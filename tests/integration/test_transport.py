"""The Zenoh transport through a real router: an inbox keeps what other sessions put on its keys,
each publisher's samples in order (Zenoh orders per publisher, not across keys), and never the
session's own puts; unicast radio keys reach only their next hop."""

import asyncio
import contextlib
import socket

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


def test_inbox_takes_remote_floods_and_own_unicast_only():
    async def run():
        with two_sessions(asyncio.get_running_loop()) as (other, me):
            keys = Keys("inbox-test")
            inbox = me.inbox(keys.radio("*"), keys.radio_to("*", "cobot-2"))
            mine = me.publisher(keys.radio("cobot-2"))
            flood = other.publisher(keys.radio("cobot-1"))
            for_me = other.publisher(keys.radio_to("cobot-1", "cobot-2"))
            for_another = other.publisher(keys.radio_to("cobot-1", "cobot-3"))
            while not inbox.drain():  # the subscription has reached the other session
                flood.put(b"probe")
                await asyncio.sleep(0.01)
            mine.put(b"own")
            flood.put(b"flood 1")
            for_another.put(b"not for me")
            for_me.put(b"unicast 1")
            flood.put(b"flood 2")
            for_me.put(b"unicast 2")
            got = [p for p in await _collect_until(inbox, b"flood 2", b"unicast 2") if p != b"probe"]
            assert [p for p in got if p.startswith(b"flood")] == [b"flood 1", b"flood 2"]
            assert [p for p in got if p.startswith(b"unicast")] == [b"unicast 1", b"unicast 2"]
            assert len(got) == 4, got  # neither our own put nor the unicast for cobot-3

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
