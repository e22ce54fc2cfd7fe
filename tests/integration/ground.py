"""Helpers shared by integration tests: ground stations (MAVSDK, pymavlink, resending what the
radio may lose), hostile UDP traffic, the swarm's processes and a Zenoh view of its keys (node
status, the radio table, simulation time)."""

from __future__ import annotations

import asyncio
import math
import os
import random
import socket
import struct
import subprocess
import sys
import threading
import time
from contextlib import aclosing, asynccontextmanager
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from fsw.core.clock import SimClock  # noqa: E402
from fsw.core.dialect import shapeshifter  # noqa: E402
from fsw.core.keys import Keys  # noqa: E402
from fsw.core.mavlink import Codec, DatagramParser, mav, px4_custom_mode  # noqa: E402
from fsw.core.tlog import read_tlog  # noqa: E402
from fsw.core.transport import Transport  # noqa: E402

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


async def next_frames(key: str, accept=bool, timeout: float = 10.0) -> list:
    """The frames of the next put on `ss/titan/<key>` that `accept(frames)` takes, read from the
    swarm's Zenoh router."""
    loop = asyncio.get_running_loop()
    got: asyncio.Future = loop.create_future()
    parser = DatagramParser()

    def on_put(key: str, payload: bytes) -> None:
        msgs = parser.parse(payload)
        if not got.done() and accept(msgs):
            got.set_result(msgs)

    transport = Transport().open(loop)
    try:
        transport.subscribe(f"ss/titan/{key}", on_put)
        return await asyncio.wait_for(got, timeout)
    finally:
        transport.close()


def of_type(msgs: list, msg_id: int) -> list:
    return [m for m in msgs if m.get_msgId() == msg_id]


async def node_status(node: str, timeout: float = 10.0, with_links: bool = False):
    """The next SS_NODE_STATUS of `node`; with `with_links` its SS_LINK_STATS rows (sent in the
    same put) are attached as `.links`."""
    def accept(msgs) -> bool:
        return bool(of_type(msgs, mav.MAVLINK_MSG_ID_SS_NODE_STATUS)) and (
            not with_links or bool(of_type(msgs, mav.MAVLINK_MSG_ID_SS_LINK_STATS)))

    msgs = await next_frames(f"status/{node}", accept, timeout)
    (status,) = of_type(msgs, mav.MAVLINK_MSG_ID_SS_NODE_STATUS)
    status.links = of_type(msgs, mav.MAVLINK_MSG_ID_SS_LINK_STATS)
    return status


class SwarmClock(SimClock):
    """The swarm's simulation time (`fsw.core.clock.SimClock`) on a Zenoh session of its own, kept
    current by the event loop (so a thread doing blocking ground-station I/O can stamp what it
    receives with simulation time)."""

    def __init__(self, loop: asyncio.AbstractEventLoop):
        self._transport = Transport().open(loop)
        super().__init__(self._transport, Keys())

    def close(self) -> None:
        self._transport.close()


LOG_FLUSH_US = 1_000_000  # a Cobot writes its telemetry log out every simulated second


async def until_logged(read, within_sim_s: float, what: str, stall_s: float = 10.0):
    """`read()` (a reading of a telemetry log) once per simulated second until it is truthy, and
    its value; fails when `within_sim_s` of simulation time pass first, or when the swarm's
    clock stops for `stall_s` wall seconds."""
    clock = SwarmClock(asyncio.get_running_loop())
    try:
        assert await clock.next_tick(stall_s), "the simulation clock is not running"
        end = clock.usec + within_sim_s * 1e6
        while not (value := read()):
            assert clock.usec < end, f"{what}: not within {within_sim_s:g} simulated seconds"
            assert await clock.until(clock.usec + LOG_FLUSH_US, stall_s), "the simulation clock stopped"
        return value
    finally:
        clock.close()


def read_tlog_texts(run_dir: Path, sysid: int) -> list[str]:
    """The STATUSTEXTs Cobot `sysid` has sent so far, from its telemetry log."""
    log = read_tlog(run_dir / "logs" / f"cobot-{sysid}.tlog")
    return [r.msg.text for r in log.records if r.msg.get_type() == "STATUSTEXT" and r.msg.get_srcSystem() == sysid]


def _is_gcs_heartbeat(msg, sysid: int) -> bool:
    return msg.get_type() == "HEARTBEAT" and msg.type == mav.MAV_TYPE_GCS and msg.get_srcSystem() != sysid


def hears_ground_station(run_dir: Path, sysid: int, within_s: float) -> bool:
    """Whether Cobot `sysid` received a ground-station HEARTBEAT within `within_s` simulated
    seconds of the newest record of its telemetry log (which it writes out every simulated
    second). Armed before this test's ground station reaches it, a Cobot counts the data link's
    silence from an earlier test's, and fails safe at once."""
    records = read_tlog(run_dir / "logs" / f"cobot-{sysid}.tlog").records
    beats = [r.stamp_usec for r in records if _is_gcs_heartbeat(r.msg, sysid)]
    return bool(beats) and records[-1].stamp_usec - beats[-1] <= within_s * 1e6


def silences_before_data_link_loss(run_dir: Path, sysid: int) -> list[float]:
    """For each data-link-loss STATUSTEXT in Cobot `sysid`'s telemetry log, the simulated seconds
    since the last ground-station HEARTBEAT it had received (where the Cobot counts the delay:
    a ground station beats once a wall second, several simulated seconds at --speed 3)."""
    silences, last_heartbeat = [], None
    for record in read_tlog(run_dir / "logs" / f"cobot-{sysid}.tlog").records:
        msg = record.msg
        if _is_gcs_heartbeat(msg, sysid):
            last_heartbeat = record.stamp_usec
        elif msg.get_type() == "STATUSTEXT" and msg.get_srcSystem() == sysid and "data link lost" in msg.text:
            assert last_heartbeat is not None, "the Cobot never heard the ground station"
            silences.append((record.stamp_usec - last_heartbeat) / 1e6)
    return silences


def int_wire(value: int) -> float:
    """PX4's bytewise encoding of an INT32 parameter in PARAM_SET's float field."""
    return struct.unpack("<f", struct.pack("<i", value))[0]


def api_port(sysid: int) -> int:
    """The UDP port a ground script listens on for Cobot `sysid` (PX4 SITL: 14540 + instance)."""
    return 14539 + sysid


async def first(agen, pred, timeout: float):
    """The first item of a MAVSDK subscription that satisfies `pred`, within `timeout` s."""
    async def run():
        async with aclosing(agen) as it:
            async for item in it:
                if pred(item):
                    return item
    return await asyncio.wait_for(run(), timeout)


@asynccontextmanager
async def mavsdk_drone(sysid: int):
    """MAVSDK (as a ground station) connected to Cobot `sysid` on its API port."""
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://0.0.0.0:{api_port(sysid)}")
        drone = await mavsdk.first_autopilot(timeout_s=30)
        assert drone is not None, f"no autopilot on {api_port(sysid)}"
        assert await drone.get_system_id() == sysid
        yield drone


TAKEOFF_NEAR = 0.8  # of the takeoff altitude: a Cobot seen this high has climbed (it starts on the ground)


def mode_is(sysid: int, state):
    """A HEARTBEAT predicate: system `sysid` flies navigation state `state`."""
    word = px4_custom_mode(*state.px4_mode)
    return lambda hb: hb.get_srcSystem() == sysid and hb.custom_mode == word


def disarmed(sysid: int):
    return lambda hb: hb.get_srcSystem() == sysid and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


class Gcs:
    """A pymavlink ground station on a Cobot's API port, sending its HEARTBEAT at 1 Hz (wall
    time) until `stop_heartbeat()`; what it receives is read with `wait`."""

    def __init__(self, sysid: int):
        self.sysid = sysid
        self.conn = mavutil.mavlink_connection(f"udpin:0.0.0.0:{api_port(sysid)}", source_system=255,
                                               source_component=190)
        # the Shapeshifter dialect, so that its own messages (SS_DOCK_STATUS...) are read too
        self.conn.mav = shapeshifter.MAVLink(self.conn, srcSystem=255, srcComponent=190)
        self.conn.mav.robust_parsing = True
        self._beat = threading.Event()
        self._beat.set()
        self._closed = threading.Event()
        self._lock = threading.Lock()
        self.wait("HEARTBEAT", 20, lambda m: m.get_srcSystem() == sysid)
        threading.Thread(target=self._heartbeats, daemon=True).start()

    def _heartbeats(self) -> None:
        while not self._closed.wait(1.0):
            if self._beat.is_set():
                self.send(lambda m: m.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))

    def send(self, fn) -> None:
        with self._lock:
            fn(self.conn.mav)

    def stop_heartbeat(self) -> None:
        self._beat.clear()

    def wait(self, types, timeout: float, pred=lambda m: True):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(type=types, blocking=True, timeout=0.5)
            if msg is not None and pred(msg):
                return msg
        raise AssertionError(f"no {types} matching within {timeout} s")

    def request(self, fn, types, pred, timeout: float = 10.0, resend_s: float = 2.0):
        """Send with `fn` and wait for the answer `pred` takes, sending again every `resend_s`
        (the radio may lose the request or its answer, so a ground station retries); the answer."""
        deadline = time.monotonic() + timeout
        while True:
            self.send(fn)
            try:
                return self.wait(types, min(resend_s, deadline - time.monotonic()), pred)
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise AssertionError(f"no {types} matching within {timeout} s") from None

    def command(self, command: int, *params: float, timeout: float = 10.0):
        """COMMAND_LONG to the Cobot's autopilot, resent until answered; its COMMAND_ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        return self.request(lambda m: m.command_long_send(self.sysid, 1, command, 0, *p), "COMMAND_ACK",
                            lambda m: m.command == command, timeout)

    def take_off(self) -> None:
        """Arm, NAV_TAKEOFF (to the default MIS_TAKEOFF_ALT), and wait until the Cobot holds
        there: loitering once it has climbed near that height. Not by waiting for AUTO_TAKEOFF:
        a climb can end within one heartbeat period, and a NAV_TAKEOFF resent because its answer
        was lost finds the Cobot up already (AUTO_TAKEOFF for a few milliseconds)."""
        from fsw.cobot.params import ALL
        from fsw.cobot.topics import NavState
        from fsw.core.params import ParamStore
        near_mm = TAKEOFF_NEAR * ParamStore(ALL)["MIS_TAKEOFF_ALT"] * 1000
        assert self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
        assert self.command(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7).result == mav.MAV_RESULT_ACCEPTED
        self.wait("GLOBAL_POSITION_INT", 60, lambda m: m.get_srcSystem() == self.sysid and m.relative_alt >= near_mm)
        self.wait("HEARTBEAT", 60, mode_is(self.sysid, NavState.AUTO_LOITER))

    def land(self) -> None:
        """NAV_LAND, and wait until the Cobot has landed and disarmed itself."""
        assert self.command(mav.MAV_CMD_NAV_LAND).result == mav.MAV_RESULT_ACCEPTED
        self.wait("HEARTBEAT", 120, disarmed(self.sysid))

    def close(self) -> None:
        self._closed.set()
        self.conn.close()


def fault(*args: str) -> str:
    """Run `shapeshifter fault ARGS` as a user would; its output."""
    out = subprocess.run([sys.executable, "-m", "fsw.cli", "fault", *args], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def pid_of_cobot(children: list[int], sysid: int) -> int:
    """The process that hosts Cobot `sysid` (alone, or with others)."""
    from fsw.core.cli_args import sysid_list
    for pid in children:
        args = [a.decode() for a in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")]
        if "fsw.cobot" in args and sysid in sysid_list(args[args.index("--sysid") + 1]):
            return pid
    raise AssertionError(f"no process for cobot {sysid}")


def wait_text(path: Path, needle: str, timeout: float) -> None:
    """Wait until a log file contains `needle`; the error shows the end of the file."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and needle in path.read_text(errors="replace"):
            return
        time.sleep(0.1)
    tail = path.read_text(errors="replace")[-3000:] if path.exists() else "(no file)"
    raise AssertionError(f"{needle!r} not in {path} within {timeout} s:\n{tail}")
