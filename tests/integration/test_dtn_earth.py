"""DTN from the cave to Earth and back, in a real swarm with its Earth station (`launch --earth`).

Cobots 1, 2, 4 and 5 start at the comm chain's stations (`--spawn`): cobot 1 15 m in front of the
lava tube's entrance, the others 40, 95 and 150 m in, each in radio range of the next only, so
cobot 5 reaches the Home-base over three relays. The link to Earth is declared short so that a
test waits minutes, not hours, of simulation time: 0.1 AU (a light time of 50 s), Earth's first
pass at 760 s for an hour at 64 kbit/s (the Home-base sends from one light time earlier).

The tests share one swarm. Each works from whatever time the swarm has reached: an uplink sent
before Earth's pass waits for it (some 760 simulated seconds when a test runs alone; after the
cave test, which ends in the pass, it goes at once).
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync
from pyd3tn import bundle7 as p7
from pyd3tn.mtcp import MTCPConnection

from fsw.core.geo import SOTRA_PATERA
from fsw.core.keys import Keys
from fsw.core.mavlink import mav
from fsw.core.params import ParamStore
from fsw.core.tlog import read_tlog
from fsw.core.transport import Transport
from fsw.dtn.bundle import ReasonCode, Status, decode_status_report
from fsw.dtn.contact_plan import AU_M, light_time_ms
from fsw.dtn.radio_cl import MISSION_EPOCH_MS
from sim_bridge.cave import Cave
from sim_bridge.params import ALL as SIM_PARAMS
from tests.integration.ground import (
    SwarmClock, fault, first, mavsdk_drone, next_frames, of_type, pid_of_cobot, until_logged, wait_text,
)

pytestmark = pytest.mark.integration

DISTANCE_AU = 0.1
LIGHT_MS = light_time_ms(DISTANCE_AU * AU_M)
PASS_FIRST_S, PASS_LENGTH_S, PASS_RATE = 760.0, 3600.0, 64_000.0
MTCP_PORT = 14224
DEPTHS = {1: -15.0, 2: 40.0, 4: 95.0, 5: 150.0}  # along the tube from its entrance, m
CAVE = Cave.from_params(ParamStore(SIM_PARAMS))
SPAWNS = [f"{k}={CAVE.world(d)[0]:.1f},{CAVE.world(d)[1]:.1f}" for k, d in DEPTHS.items()]
SWARM_ARGS = ["--speed", "0", "--process-per-cobot", "--earth", "--earth-mtcp", f"127.0.0.1:{MTCP_PORT}",
              "--earth-distance-au", str(DISTANCE_AU), "--pass-first", str(PASS_FIRST_S),
              "--pass-length", str(PASS_LENGTH_S), "--pass-rate", str(PASS_RATE),
              *[a for s in SPAWNS for a in ("--spawn", s)]]
BUNDLES = 1000
PARTITION_S = 600.0
STALL_S = 20.0


def ask(transport: Transport, node: str, request: dict, resend: int = 5) -> dict:
    """A request to a node's agent as `shapeshifter dtn` makes it, asked again if unanswered."""
    for _ in range(resend):
        answer = transport.ask(Keys().dtn(node), 5.0, json.dumps(request).encode())
        if answer is not None:
            return json.loads(answer)
    raise AssertionError(f"{node} did not answer {request['op']}")


async def dtn_status(node: str):
    msgs = await next_frames(f"status/{node}", lambda m: bool(of_type(m, mav.MAVLINK_MSG_ID_SS_DTN_STATUS)), 30)
    return of_type(msgs, mav.MAVLINK_MSG_ID_SS_DTN_STATUS)[0]


def records(run_dir: Path, service: str) -> list[dict]:
    return [json.loads(p.read_text()) for p in (run_dir / "earth" / service).glob("**/*.json")]


async def sim_until(clock: SwarmClock, seconds: float) -> None:
    assert await clock.until(int(seconds * 1e6), STALL_S), "the simulation clock stopped"


async def test_a_thousand_bundles_from_150_m_into_the_cave_reach_earth_once_through_a_partition_and_a_relay_killed(swarm):
    run_dir: Path = swarm["run_dir"]
    clock = SwarmClock(asyncio.get_running_loop())
    transport = Transport().open()
    try:
        assert await clock.next_tick(STALL_S)
        fault("partition", "cobot-5", "homebase,cobot-1,cobot-2,cobot-3,cobot-4", "--duration", str(PARTITION_S))
        heals_s = clock.seconds + PARTITION_S
        assert heals_s + 30 < PASS_FIRST_S - LIGHT_MS / 1000, "the swarm started too late for the declared pass"

        def send(i: int) -> dict:
            return ask(transport, "cobot-5", {"op": "send", "to": "dtn://earth/science", "service": "lab",
                                              "payload": base64.b64encode(b"sample %04d" % i).decode()})
        with ThreadPoolExecutor(16) as pool:
            answers = list(pool.map(send, range(BUNDLES)))
        assert all(a["ok"] for a in answers) and len({a["id"] for a in answers}) == BUNDLES
        await sim_until(clock, heals_s - 5)
        assert (await dtn_status("cobot-4")).stored == 0  # cut off: nothing left cobot 5
        assert (await dtn_status("cobot-5")).stored == BUNDLES

        # the partition heals: the relay next to cobot 5 is killed while the bundles cross it
        while (held := (await dtn_status("cobot-4")).stored) < BUNDLES // 5:
            assert clock.seconds < heals_s + 120, "the bundles never reached the first relay"
        pid = pid_of_cobot(swarm["children"], 4)
        cmdline = [a.decode() for a in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0") if a]
        os.kill(pid, signal.SIGKILL)
        wait_text(run_dir / "launcher.out", "cobot-4 exited with status -9", 15)
        with open(run_dir / "logs" / "cobot-4.restarted.out", "wb") as out:
            swarm["extra"].append(subprocess.Popen(cmdline, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL))
        restarted = await dtn_status("cobot-4")
        assert restarted.stored >= held  # everything it had acknowledged was still in its store

        end_s = PASS_FIRST_S + 240
        while len(got := records(run_dir, "science")) < BUNDLES:
            assert clock.seconds < end_s, f"{len(got)} of {BUNDLES} bundles at Earth by {end_s:g} s"
            await sim_until(clock, clock.seconds + 5)
    finally:
        transport.close()
        clock.close()
    assert sorted((run_dir / "earth" / r["file"]).read_bytes() for r in got) == [b"sample %04d" % i for i in range(BUNDLES)]
    assert min(r["arrived_ms"] - r["created_ms"] for r in got) >= LIGHT_MS  # none faster than light
    heal_ms = MISSION_EPOCH_MS + heals_s * 1000
    assert min(r["arrived_ms"] for r in got) >= heal_ms + LIGHT_MS
    earth = await dtn_status("earth")
    assert earth.delivered == BUNDLES  # exactly once: a duplicate would be acknowledged, not delivered


def plan_at(depth: float, hop_m: float) -> bytes:
    """A QGroundControl plan from the station at `depth`: take off to 2 m, fly `hop_m` out of the
    tube, land."""
    def item(command: int, along: float, alt: float) -> dict:
        east, north, _ = CAVE.world(along)
        lat, lon, _ = SOTRA_PATERA.to_global(north, east, 0.0)
        return {"type": "SimpleItem", "autoContinue": True, "command": command, "frame": mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                "doJumpId": 1, "params": [0, 0, 0, None, lat, lon, alt]}
    items = [item(mav.MAV_CMD_NAV_TAKEOFF, depth, 2.0), item(mav.MAV_CMD_NAV_WAYPOINT, depth - hop_m, 2.0),
             item(mav.MAV_CMD_NAV_LAND, depth - hop_m, 0.0)]
    return json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                       "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "items": items},
                       "geoFence": {"version": 2, "polygons": [], "circles": []},
                       "rallyPoints": {"version": 2, "points": []}}).encode()


async def answer_at_earth(run_dir: Path, service: str, source: str) -> dict:
    """The answer from `source` to dtn://earth/<service>: Earth sends in its pass, the answer comes
    back a light time later and more, after the radio's hops."""
    clock = SwarmClock(asyncio.get_running_loop())
    try:
        assert await clock.next_tick(STALL_S)
        within_s = 2 * LIGHT_MS / 1000 + 180
        end = max(clock.seconds, PASS_FIRST_S) + within_s
        while not (found := list((run_dir / "earth" / service / source).glob("*.bin"))):
            assert clock.seconds < end, f"no answer from {source} at Earth within {within_s:g} simulated s"
            await sim_until(clock, clock.seconds + 2)
        return json.loads(found[0].read_bytes())
    finally:
        clock.close()


async def test_a_mission_uplinked_from_earth_reaches_its_cobot_is_answered_and_flown(swarm, tmp_path):
    plan = tmp_path / "hop.plan"
    plan.write_bytes(plan_at(DEPTHS[1], 4.0))
    out = subprocess.run([sys.executable, "-m", "fsw.cli", "dtn", "send", "--from", "earth", "--service", "ops",
                          "dtn://cobot-1/mission", str(plan), "--wait", "10"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.startswith("dtn://earth/ops ")
    answer = await answer_at_earth(swarm["run_dir"], "ops", "cobot-1")
    assert answer == {"result": "MAV_MISSION_ACCEPTED", "mission": 3, "fence": 0, "rally": 0}
    async with mavsdk_drone(1) as drone:
        telemetry, action, mission = TelemetryAsync(drone), ActionAsync(drone), MissionAsync(drone)
        items = await MissionRawAsync(drone).download_mission()
        assert [i.command for i in items] == [mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LAND]
        await first(telemetry.subscribe_health(), lambda h: h.is_armable, 60)
        await action.arm()
        await mission.start_mission()
        await first(telemetry.subscribe_in_air(), lambda in_air: in_air, 60)
        await first(telemetry.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND, 120)
        await first(telemetry.subscribe_armed(), lambda armed: not armed, 60)
    # take-off, the hop out of the tube and the landing, each MISSION_ITEM_REACHED once
    await until_logged(lambda: reached_items(swarm["run_dir"], 1) == [0, 1, 2], 10, "the items reached")


def reached_items(run_dir: Path, sysid: int) -> list[int]:
    log = read_tlog(run_dir / "logs" / f"cobot-{sysid}.tlog")
    return [r.msg.seq for r in log.records if r.msg.get_type() == "MISSION_ITEM_REACHED" and r.msg.get_srcSystem() == sysid]


def test_a_dtn_daemon_on_mtcp_sends_through_earth_to_a_cobot_and_gets_its_answer_back(swarm):
    """pyD3TN's MTCP client as a DTN daemon beside Earth: it has no mission clock, so its bundle
    carries creation time 0 and a bundle age block (RFC 9171 4.2.2)."""
    with MTCPConnection("127.0.0.1", MTCP_PORT, timeout=600) as conn:
        conn.send_bundle(bytes(p7.create_bundle7("dtn://gs1/ops", "dtn://cobot-2/mission", plan_at(DEPTHS[2], 2.0),
                                                 creation_timestamp=0, sequence_number=1, bundle_age=0, lifetime=24 * 3600)))
        answer = p7.Bundle.parse(conn.recv_bundle())
    assert str(answer.primary_block.source) == "dtn://cobot-2/mission"
    assert json.loads(answer.payload_block.data) == {"result": "MAV_MISSION_ACCEPTED", "mission": 3, "fence": 0, "rally": 0}


def dtn_send(*args: str) -> str:
    """`shapeshifter dtn send ARGS` as a user runs it: the bundle id it prints."""
    out = subprocess.run([sys.executable, "-m", "fsw.cli", "dtn", "send", "--wait", "10", *args], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout.split("  ")[0]


async def report_at_earth(run_dir: Path, reporters: tuple[str, ...], subject: str):
    """The status report one of `reporters` sent Earth about bundle `subject` (its id as `dtn send`
    printed it)."""
    def found():
        for path in (p for r in reporters for p in (run_dir / "earth" / "reports" / r).glob("*.bin")):
            report = decode_status_report(path.read_bytes())
            if f"{report.subject.source} {report.subject.creation.time} {report.subject.creation.sequence}" == subject:
                return report
        return None
    return await until_logged(found, max(0.0, PASS_FIRST_S - LIGHT_MS / 1000) + 2 * LIGHT_MS / 1000 + 180,
                              f"a report from {' or '.join(reporters)}")


async def test_a_full_store_refuses_and_an_expired_bundle_is_deleted_each_with_a_report_to_earth(swarm, tmp_path):
    # cobot 3's store full but for 4 KiB: room for the report of its refusal, not for the bundle
    full = (await dtn_status("cobot-3")).stored_bytes // 1024 + 4
    async with mavsdk_drone(3) as drone:
        await ParamAsync(drone).set_param_int("SS_DTN_QUOTA", full)  # KiB, at once
    big, small = tmp_path / "big.bin", tmp_path / "small.bin"
    big.write_bytes(bytes(8000))
    small.write_bytes(b"too late")
    # for a Cobot this swarm has not: every node keeps it for a contact that never comes and offers
    # its copy to its contacts, cobot 3 among them (a bundle for cobot 3 itself is delivered, not stored)
    refused = dtn_send("--from", "earth", "--service", "ops", "--report", "dtn://cobot-9/science", str(big))
    expired = dtn_send("--from", "earth", "--service", "ops", "--report", "--lifetime", str(LIGHT_MS / 2000),
                       "dtn://cobot-1/science", str(small))  # it lives half a light time
    report = await report_at_earth(swarm["run_dir"], ("cobot-3",), refused)
    assert report.reason == ReasonCode.DEPLETED_STORAGE and report.items[Status.DELETED].asserted
    # deleted where its lifetime ran out: at the homebase a light time later, or at Earth when the
    # test runs before Earth's pass (the bundle then waits for it in Earth's store)
    report = await report_at_earth(swarm["run_dir"], ("homebase", "earth"), expired)
    assert report.reason == ReasonCode.LIFETIME_EXPIRED and report.items[Status.DELETED].asserted
    assert (await dtn_status("cobot-3")).refused >= 1
