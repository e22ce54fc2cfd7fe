"""Helpers shared by integration tests: hostile UDP traffic and a Zenoh view of node status."""

from __future__ import annotations

import asyncio
import random
import socket
import threading

from fsw.core.mavlink import Codec, DatagramParser, mav
from fsw.core.transport import Transport

UDP_PORTS = (14580, 14581, 14582, 18570)


def hostile_datagrams(seed: int, count: int) -> list[bytes]:
    """Random bytes, truncated frames and frames with bad CRCs, including a forced disarm of
    every cobot that would drop it from the sky if it were ever parsed into a command."""
    rng = random.Random(seed)
    codec = Codec(255, 190)
    out: list[bytes] = []
    for i in range(count):
        kind = i % 3
        if kind == 0:
            out.append(rng.randbytes(rng.randint(1, 300)))
        else:
            frame = bytearray(codec.encode(codec.mav.command_long_encode(
                0, 0, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0)))
            if kind == 1:
                frame = frame[: rng.randint(1, len(frame) - 1)]
            else:
                frame[-1] ^= 0x5A  # bad CRC
            out.append(bytes(frame))
    return out


class Sprayer(threading.Thread):
    """Sends hostile datagrams to every gateway port, bounded in count, until stopped."""

    def __init__(self, seed: int = 7, count: int = 3000, period_s: float = 0.005):
        super().__init__(daemon=True)
        self.datagrams = hostile_datagrams(seed, count)
        self.period_s = period_s
        self.sent = 0
        self._stop_event = threading.Event()

    def run(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for data in self.datagrams:
                if self._stop_event.is_set():
                    break
                for port in UDP_PORTS:
                    s.sendto(data, ("127.0.0.1", port))
                    self.sent += 1
                self._stop_event.wait(self.period_s)

    def stop(self) -> None:
        self._stop_event.set()
        self.join(5)


async def node_status(node: str, timeout: float = 10.0):
    """The next SS_NODE_STATUS of `node`, read from the swarm's Zenoh router."""
    loop = asyncio.get_running_loop()
    got: asyncio.Future = loop.create_future()
    parser = DatagramParser()

    def on_status(key: str, payload: bytes) -> None:
        for msg in parser.parse(payload):
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_NODE_STATUS and not got.done():
                got.set_result(msg)

    transport = Transport().open(loop)
    try:
        transport.subscribe(f"ss/titan/status/{node}", on_status)
        return await asyncio.wait_for(got, timeout)
    finally:
        transport.close()
