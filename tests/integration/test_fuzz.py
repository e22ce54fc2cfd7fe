"""A flying Cobot fed random well-formed MAVLink messages with random fields keeps flying.

Every message type of the dialect is drawn, addressed to the Cobot, with random values of the
right types (NaN and infinities included for floats). Commands the Cobot implements are left
out: a random ARM_DISARM or LAND would be obeyed, as it should be."""

from __future__ import annotations

import math
import random
import time

import pytest

from fsw.core.mavlink import Codec, mav
from fsw.cobot.topics import NavState
from tests.integration.ground import Gcs, mode_is, node_status

pytestmark = pytest.mark.integration

SYSID = 1
MESSAGES = 3000
SEED = 3
IMPLEMENTED = {
    mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mav.MAV_CMD_NAV_LOITER_UNLIM, mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_DO_REPOSITION, mav.MAV_CMD_DO_PAUSE_CONTINUE,
    mav.MAV_CMD_MISSION_START, mav.MAV_CMD_DO_SET_MISSION_CURRENT, mav.MAV_CMD_DO_CHANGE_SPEED,
    mav.MAV_CMD_INJECT_FAILURE, mav.MAV_CMD_SS_COMM_CHAIN,
}
SKIPPED = {"HEARTBEAT"}  # a random GCS HEARTBEAT is harmless but would hide a data-link loss
FLOATS = [0.0, -1.0, 1e38, -1e38, math.nan, math.inf, -math.inf]


def random_value(rng: random.Random, ftype: str, length: int):
    if ftype == "char":
        return bytes(rng.randrange(32, 127) for _ in range(rng.randint(0, length or 1)))
    if length:
        return [random_value(rng, ftype, 0) for _ in range(length)]
    if ftype in ("float", "double"):
        return rng.choice(FLOATS) if rng.random() < 0.3 else rng.uniform(-1e4, 1e4)
    bits = int(ftype.rstrip("_t").lstrip("u").replace("int", "") or 8)
    if ftype.startswith("u"):
        return rng.randrange(0, 2 ** bits)
    return rng.randrange(-2 ** (bits - 1), 2 ** (bits - 1))


def random_messages(rng: random.Random, count: int) -> list[bytes]:
    codec = Codec(245, 190)
    classes = [c for c in mav.mavlink_map.values() if c.msgname not in SKIPPED]
    out = []
    while len(out) < count:
        cls = rng.choice(classes)
        values = {}
        for name, ftype, length in zip(cls.fieldnames, cls.fieldtypes, cls.array_lengths):
            values[name] = random_value(rng, ftype, length)
        if "target_system" in values:
            values["target_system"] = SYSID
        if "target_component" in values:
            values["target_component"] = rng.choice([0, 1])
        if "command" in values and cls.msgname in ("COMMAND_LONG", "COMMAND_INT") and values["command"] in IMPLEMENTED:
            continue
        try:
            out.append(codec.encode(cls(*[values[n] for n in cls.fieldnames])))
        except Exception:  # a value pymavlink cannot pack (struct range): draw again
            continue
    return out


async def test_random_messages_do_not_stop_a_flying_cobot(swarm):
    frames = random_messages(random.Random(SEED), MESSAGES)
    gcs = Gcs(SYSID)
    try:
        gcs.take_off()
        before = (await node_status(f"cobot-{SYSID}")).dropped
        for i, frame in enumerate(frames):  # through the ground station's own link
            gcs.send(lambda m, frame=frame: gcs.conn.write(frame))
            if i % 50 == 0:
                time.sleep(0.02)
        gcs.wait("HEARTBEAT", 10, mode_is(SYSID, NavState.AUTO_LOITER))
        hb = gcs.wait("HEARTBEAT", 10, lambda m: m.get_srcSystem() == SYSID)
        assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
        alt = gcs.wait("GLOBAL_POSITION_INT", 10, lambda m: m.get_srcSystem() == SYSID).relative_alt / 1000
        assert abs(alt - 2.5) < 0.6, alt
        status = await node_status(f"cobot-{SYSID}")
        assert status.dropped == before  # no frame raised in a handler
        gcs.land()
    finally:
        gcs.close()
