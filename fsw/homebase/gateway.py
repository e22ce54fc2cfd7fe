"""UDP <-> swarm gateway, laid out as PX4 SITL lays out its links.

Cobot instance i (system id i+1) has an API link from local port 14580+i to 127.0.0.1:14540+i
(MAVSDK, pymavlink scripts); every system, the Home-base included, is on the GCS link from local
port 18570 to 127.0.0.1:14550 (QGroundControl, MAVProxy). Datagrams from ground control are
parsed, malformed ones counted and dropped, and the valid frames go out on the homebase's radio
(to the targeted Cobot, or to all: mavlink-router's rules); frames from a Cobot go to its API
link and to the GCS link. API links open for the Cobots the swarm starts with and for every
Cobot that joins later (a host on another machine). A link that answered from another address
(a ground station on another port or host) is answered there from then on.

A frame that reaches the ground side from one of the swarm's own systems is the swarm's own
telemetry come back, and is counted and dropped, never relayed again: PX4's port layout makes
that happen beyond ten Cobots (instance 10's API link sends to 14550, where the GCS link's
ground station listens, and may echo) and beyond forty (instance i + 40's API link sends to
14580 + i, which is instance i's API link itself); relayed, each such frame would go to every
Cobot as a broadcast.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Callable, Container, Iterable

from fsw.core.keys import HOMEBASE_SYSID
from fsw.core.mavlink import DatagramParser, MAVLinkMessage, frame_target
from fsw.core.ports import API_LOCAL_BASE, API_REMOTE_BASE, GCS_LOCAL_PORT, GCS_REMOTE_PORT
from fsw.core.radio import BROADCAST

log = logging.getLogger("gateway")


class UdpLink(asyncio.DatagramProtocol):
    """One UDP socket with a default remote address, learning the address that talks to it."""

    def __init__(self, name: str, remote: tuple[str, int], on_frames: Callable[["UdpLink", list[MAVLinkMessage]], None]):
        self.name = name
        self.remote = remote
        self.on_frames = on_frames
        self.parser = DatagramParser()
        self.transport: asyncio.DatagramTransport | None = None
        self.sent = 0
        self.send_errors = 0

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr) -> None:
        msgs = self.parser.parse(data)
        if msgs:
            self.remote = (addr[0], addr[1])
            self.on_frames(self, msgs)

    def error_received(self, exc: Exception) -> None:
        self.send_errors += 1  # nobody listening yet (ICMP port unreachable): normal before a GCS starts

    def send(self, data: bytes) -> None:
        if self.transport is not None:
            self.transport.sendto(data, self.remote)
            self.sent += 1

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()


def radio_destination(msg: MAVLinkMessage, cobots: Container[int]) -> int | None:
    """Where a ground frame goes on the radio, by mavlink-router's rules: a message targeted at a
    Cobot's system goes to that Cobot, one for every system (0, or no target) to all, one for the
    homebase itself or for an unknown system nowhere."""
    system, _ = frame_target(msg)
    if system == 0:
        return BROADCAST
    if system in cobots:
        return system
    return None


class Gateway:
    def __init__(self, to_swarm: Callable[[bytes, int], None], on_local: Callable[[UdpLink, MAVLinkMessage], None],
                 *, bind_host: str = "0.0.0.0", remote_host: str = "127.0.0.1", port_offset: int = 0):
        self.to_swarm = to_swarm
        self.on_local = on_local
        self.bind_host = bind_host
        self.remote_host = remote_host
        self.port_offset = port_offset
        self.api: dict[int, UdpLink] = {}
        self.cobots: set[int] = set()  # the Cobots known to be in the swarm
        self.gcs: UdpLink | None = None
        self.looped = 0  # frames from the swarm's own systems that came back from the ground side

    async def open(self, cobots: Iterable[int]) -> None:
        """The GCS link and the API links of `cobots` (system ids)."""
        loop = asyncio.get_running_loop()
        self.gcs = UdpLink("gcs", (self.remote_host, GCS_REMOTE_PORT + self.port_offset), self.from_ground)
        await loop.create_datagram_endpoint(lambda: self.gcs, local_addr=(self.bind_host, GCS_LOCAL_PORT + self.port_offset))
        for sysid in cobots:
            await self.add_cobot(sysid)
        log.info("GCS link %d -> %d; API links of cobots %s", GCS_LOCAL_PORT + self.port_offset,
                 GCS_REMOTE_PORT + self.port_offset, sorted(self.api))

    async def add_cobot(self, sysid: int) -> None:
        """Open the API link of Cobot `sysid` (instance sysid - 1) unless it is open."""
        self.cobots.add(sysid)  # routed to, even if its API link cannot open
        if sysid in self.api:
            return
        i = sysid - 1
        link = UdpLink(f"api-{i}", (self.remote_host, API_REMOTE_BASE + i + self.port_offset), self.from_ground)
        await asyncio.get_running_loop().create_datagram_endpoint(
            lambda: link, local_addr=(self.bind_host, API_LOCAL_BASE + i + self.port_offset))
        self.api[sysid] = link

    def from_ground(self, link: UdpLink, msgs: list[MAVLinkMessage]) -> None:
        by_dst: dict[int, list[bytes]] = {}
        for msg in msgs:
            source = msg.get_srcSystem()
            if source in self.cobots or source == HOMEBASE_SYSID:
                if not self.looped:
                    log.warning("%s: frames of system %d came back from the ground side: dropped (counted)",
                                link.name, source)
                self.looped += 1
                continue
            dst = radio_destination(msg, self.cobots)
            if dst is not None:
                by_dst.setdefault(dst, []).append(msg.get_msgbuf())
            self.on_local(link, msg)
        for dst, frames in by_dst.items():
            self.to_swarm(b"".join(frames), dst)

    def from_cobot(self, sysid: int, frames: bytes) -> None:
        api = self.api.get(sysid)
        if api is not None:
            api.send(frames)
        self.to_gcs(frames)

    def to_gcs(self, frames: bytes) -> None:
        if self.gcs is not None:
            self.gcs.send(frames)

    @property
    def dropped(self) -> int:
        links = list(self.api.values()) + ([self.gcs] if self.gcs else [])
        return sum(link.parser.dropped for link in links) + self.looped

    def close(self) -> None:
        for link in self.api.values():
            link.close()
        if self.gcs is not None:
            self.gcs.close()
