"""The comm chain (MAV_CMD_SS_COMM_CHAIN) on the real swarm, as in the report's mesh experiment:
cobots 1, 2, 4 and 5 take stations 55 m apart from 15 m in front of the lava tube's entrance, so
that cobot 5, 150 m in and out of sight of the Home-base, reaches the ground through the other
three; the throughput measured across the chain is what relaying over shared air leaves of the
channel rate, a third.

It leaves its Cobots landed where they held (cobot 1 in front of the entrance, the others in the
tube); the swarm is this module's alone."""

from __future__ import annotations

import asyncio
import math
import select
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from fsw.cobot.topics import NavState
from fsw.core.geo import SOTRA_PATERA
from fsw.core.mavlink import mav
from fsw.core.params import ParamStore
from fsw.core.keys import HOMEBASE_SYSID
from sim_bridge.params import ALL as SIM_PARAMS
from sim_bridge.scene import build_scene
from tests.integration.ground import Gcs, SwarmClock, mode_is, next_frames, node_status, of_type

pytestmark = pytest.mark.integration

CHAIN = (1, 2, 4, 5)  # the Cobots of stations 1 (in front of the entrance) to 4 (the deepest)
DEEPEST = CHAIN[-1]
SPACING_M, APPROACH_M, ALTITUDE_M = 55.0, 15.0, 1.75
LAUNCH_GAP_M = 15.0  # the next Cobot sets off once the one before has flown this far: single file
REQUEST_PERIOD_US = 25_000  # PARAM_REQUEST_LIST this often: about 190 kB/s asked of a chain that carries about 90
STATIONS_SIM_S = 900  # simulation seconds for all four to reach their stations, single file (at --speed 3 the old 240 wall s)
SIM = ParamStore(SIM_PARAMS)


def depth(station: int) -> float:
    return (station - 1) * SPACING_M - APPROACH_M


def position(gcs: Gcs):
    return gcs.wait("GLOBAL_POSITION_INT", 10, lambda m: m.get_srcSystem() == gcs.sysid)


def world_of(msg) -> tuple[float, float, float]:
    """World (east, north, up) of a GLOBAL_POSITION_INT: the simulator's origin is Sotra Patera."""
    north, east, up = SOTRA_PATERA.to_local(msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
    return east, north, up


def holds(gcs: Gcs, cave, station: int) -> bool:
    m = position(gcs)
    along, across = cave.local(*world_of(m)[:2])
    return (abs(along - depth(station)) < 1.0 and abs(across) < 1.0 and math.hypot(m.vx, m.vy) < 20
            and abs(m.relative_alt * 1e-3 - ALTITUDE_M) < 0.5)


def send_to_station(gcs: Gcs, cave, station: int) -> None:
    east, north, _ = cave.world(0.0)
    lat, lon, _ = SOTRA_PATERA.to_global(north, east, 0.0)
    ack = gcs.command(mav.MAV_CMD_SS_COMM_CHAIN, station, SPACING_M, ALTITUDE_M, cave.heading, lat, lon, APPROACH_M)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    text = gcs.wait("STATUSTEXT", 10, lambda m: m.get_srcSystem() == gcs.sysid and m.text.startswith("Comm chain"))
    assert text.text == f"Comm chain: station {station} at {depth(station):.0f} m"


def fly_away(gcs: Gcs, metres: float) -> None:
    start = world_of(position(gcs))
    deadline = time.monotonic() + 60
    while math.dist(world_of(position(gcs))[:2], start[:2]) < metres:
        assert time.monotonic() < deadline, f"cobot {gcs.sysid} did not set off"


def heartbeat_gaps(gcs: Gcs, clock: SwarmClock, seconds: float) -> list[float]:
    """Simulation seconds between arrivals of the Cobot's HEARTBEATs during `seconds` of
    simulation time (the first gap counted from the start), however fast the swarm runs."""
    arrivals = [clock.usec]
    wall_deadline = time.monotonic() + 10 * seconds  # only a stalled swarm gets here
    while clock.usec < arrivals[0] + seconds * 1e6:
        assert time.monotonic() < wall_deadline, "the simulation clock stalled"
        msg = gcs.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if msg is not None and msg.get_srcSystem() == gcs.sysid:
            arrivals.append(clock.usec)
    return [(b - a) * 1e-6 for a, b in zip(arrivals, arrivals[1:])]


def throughput(gcs: Gcs, clock: SwarmClock, seconds: float) -> float:
    """Bit/s of the datagrams (the Cobot's frames) reaching its ground link over `seconds` of
    simulation time, after one second to fill the queues, while the ground asks for the whole
    parameter list faster than a link can carry it. Read off the socket: no parser to lag behind."""
    sock = gcs.conn.port
    now = clock.usec
    start, end, next_request, received = now + 1_000_000, now + 1_000_000 + int(seconds * 1e6), now, 0
    while (now := clock.usec) < end:
        if now >= next_request:
            gcs.send(lambda m: m.param_request_list_send(gcs.sysid, 1))
            next_request = now + REQUEST_PERIOD_US
        if select.select([sock], [], [], 0.005)[0]:
            data = sock.recv(65536)
            if clock.usec >= start:
                received += len(data)
    return received * 8 / seconds


async def test_a_cobot_150_m_into_the_tube_stays_connected_through_three_relays(swarm):
    scene = build_scene(SIM, 1.0 / SIM["SIM_RATE"])
    cave = scene.cave
    gcs = {sysid: Gcs(sysid) for sysid in CHAIN}
    clock = SwarmClock(asyncio.get_running_loop())
    pool = ThreadPoolExecutor(len(CHAIN))
    try:
        await asyncio.to_thread(lambda: list(pool.map(Gcs.take_off, gcs.values())))
        for station in range(len(CHAIN), 0, -1):  # the deepest first: nobody flies past a Cobot holding
            g = gcs[CHAIN[station - 1]]
            send_to_station(g, cave, station)
            if station > 1:
                await asyncio.to_thread(fly_away, g, LAUNCH_GAP_M)
        # a deadline in simulation time, so a slow machine is no failure; the wall bound only catches a stalled sim
        sim_deadline, wall_deadline = clock.usec + STATIONS_SIM_S * 1_000_000, time.monotonic() + 900
        for station, sysid in enumerate(CHAIN, start=1):
            while not await asyncio.to_thread(holds, gcs[sysid], cave, station):
                assert clock.usec < sim_deadline and time.monotonic() < wall_deadline, (
                    f"cobot {sysid} never held station {station}")
            gcs[sysid].wait("HEARTBEAT", 10, mode_is(sysid, NavState.AUTO_LOITER))
        deep = gcs[DEEPEST]

        # out of sight of the Home-base, linked only to its neighbour in the simulator's table
        east, north, up = world_of(position(deep))
        antenna = (east, north, up + SIM["SIM_SIZE_Z"] / 2)
        homebase = (0.0, 0.0, scene.terrain.height_at(0.0, 0.0) + SIM["SIM_RADIO_HB_H"])
        assert cave.contains(antenna) and scene.world.line_of_sight([(homebase, antenna)]) == [False]
        links = of_type(await next_frames("sim/links"), mav.MAVLINK_MSG_ID_SS_RADIO_LINK)
        table = {(m.node_a, m.node_b): m for m in links}
        assert [pair for pair in table if DEEPEST in pair] == [(CHAIN[2], DEEPEST)]
        hops = [(CHAIN[0], HOMEBASE_SYSID)] + list(zip(CHAIN, CHAIN[1:]))
        assert all(table[hop].los and table[hop].loss < 0.02 for hop in hops), table
        assert [pair for pair in table if HOMEBASE_SYSID in pair and set(pair) & set(CHAIN[1:])] == []
        # and what its radio hears: only that neighbour, while the Home-base does not hear it at all
        heard = (await node_status(f"cobot-{DEEPEST}", with_links=True)).links
        assert {row.peer for row in heard if row.rx_rate > 0} == {CHAIN[2]}
        homebase_rows = {row.peer: row for row in (await node_status("homebase", with_links=True)).links}
        assert homebase_rows[CHAIN[0]].rx_rate > 0
        assert DEEPEST not in homebase_rows or homebase_rows[DEEPEST].rx_rate == 0

        # yet the ground keeps hearing it, and it answers
        gaps = await asyncio.to_thread(heartbeat_gaps, deep, clock, 10.0)
        assert len(gaps) >= 8 and max(gaps) < 3.0, gaps
        value = await asyncio.to_thread(
            deep.request, lambda m: m.param_request_read_send(DEEPEST, 1, b"MIS_TAKEOFF_ALT", -1), "PARAM_VALUE",
            lambda m: m.param_id == "MIS_TAKEOFF_ALT")
        assert value.param_value == pytest.approx(2.5)

        # the throughput across the chain: the air is shared, and a relay shares it with both its
        # neighbours, so a frame passing costs its airtime three times over: a third of the channel
        rate = await asyncio.to_thread(throughput, deep, clock, 5.0)
        assert 0.2 * SIM["SIM_RADIO_BW"] < rate < SIM["SIM_RADIO_BW"] / 3, rate

        await asyncio.to_thread(lambda: list(pool.map(Gcs.land, gcs.values())))  # in place, in the tube
    finally:
        pool.shutdown()
        clock.close()
        for g in gcs.values():
            g.close()
        scene.world.close()
