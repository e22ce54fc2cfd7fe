"""The Zenoh transport through a real router: an inbox keeps what other sessions put on its keys,
each publisher's samples in order (Zenoh orders per publisher, not across keys), and never the
session's own puts; unicast radio keys reach only their next hop."""

import asyncio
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


def test_inbox_takes_remote_floods_and_own_unicast_only():
    async def run():
        endpoint = f"tcp/127.0.0.1:{_free_port()}"
        loop = asyncio.get_running_loop()
        sessions = [Transport(endpoint, router=True).open(loop)]
        try:
            sessions += [Transport(endpoint).open(loop), Transport(endpoint).open(loop)]
            other, me = sessions[1:]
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
        finally:
            for s in reversed(sessions):
                s.close()

    asyncio.run(run())
