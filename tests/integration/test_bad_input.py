"""Bad input over MAVLink is answered as PX4 answers it (an error code, or silence), never with a
crash: malformed mission items, a parameter of the wrong type, commands for other systems or
components. Cobot 3 (the one with the empty battery) takes them."""

from __future__ import annotations

import math
import time

import pytest

from fsw.core.mavlink import mav
from tests.integration.conftest import LOW_BATTERY_SYSID
from tests.integration.ground import Gcs, node_status

pytestmark = pytest.mark.integration

SYSID = LOW_BATTERY_SYSID
HOME_LAT, HOME_LON = int(-14.5 * 1e7), int(-40.0 * 1e7)


def upload_one_bad_item(gcs: Gcs, **changes) -> int:
    """MISSION_COUNT 2, then the requested item 0 with `changes`: the MISSION_ACK type."""
    item = dict(seq=0, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=mav.MAV_CMD_NAV_WAYPOINT, current=1,
                autocontinue=1, param1=0.0, param2=1.0, param3=0.0, param4=math.nan, x=HOME_LAT, y=HOME_LON, z=3.0)
    item.update(changes)
    gcs.send(lambda m: m.mission_count_send(SYSID, 1, 2, mav.MAV_MISSION_TYPE_MISSION))
    gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST"], 5, lambda m: m.get_srcSystem() == SYSID and m.seq == 0)
    gcs.send(lambda m: m.mission_item_int_send(SYSID, 1, item["seq"], item["frame"], item["command"], item["current"],
                                               item["autocontinue"], item["param1"], item["param2"], item["param3"],
                                               item["param4"], item["x"], item["y"], item["z"],
                                               mav.MAV_MISSION_TYPE_MISSION))
    return gcs.wait("MISSION_ACK", 5, lambda m: m.get_srcSystem() == SYSID).type


@pytest.fixture(scope="module")
def gcs(swarm):
    g = Gcs(SYSID)
    yield g
    g.close()


@pytest.mark.parametrize("changes,expected", [
    ({"frame": mav.MAV_FRAME_BODY_FRD}, mav.MAV_MISSION_UNSUPPORTED_FRAME),
    ({"x": 2_000_000_000}, mav.MAV_MISSION_INVALID_PARAM5_X),
    ({"z": math.nan}, mav.MAV_MISSION_INVALID_PARAM7),
    ({"command": 60000}, mav.MAV_MISSION_UNSUPPORTED),
])
def test_malformed_mission_item_is_refused_with_its_code(gcs, changes, expected):
    assert upload_one_bad_item(gcs, **changes) == expected


def test_out_of_range_item_sequence_is_not_stored(gcs):
    gcs.send(lambda m: m.mission_count_send(SYSID, 1, 1, mav.MAV_MISSION_TYPE_MISSION))
    gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST"], 5, lambda m: m.get_srcSystem() == SYSID)
    gcs.send(lambda m: m.mission_item_int_send(SYSID, 1, 7, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                               mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 1, 0, math.nan, HOME_LAT, HOME_LON,
                                               3.0, mav.MAV_MISSION_TYPE_MISSION))
    # PX4 ignores an item out of sequence and asks for the one it wants again
    again = gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST"], 5, lambda m: m.get_srcSystem() == SYSID)
    assert again.seq == 0
    gcs.send(lambda m: m.mission_request_list_send(SYSID, 1, mav.MAV_MISSION_TYPE_MISSION))


def test_parameter_of_the_wrong_type_is_refused_unchanged(gcs):
    gcs.send(lambda m: m.param_set_send(SYSID, 1, b"BAT1_N_CELLS", 7.0, mav.MAV_PARAM_TYPE_REAL32))
    text = gcs.wait("STATUSTEXT", 5, lambda m: "BAT1_N_CELLS" in m.text)
    assert "wrong type" in text.text
    value = gcs.wait("PARAM_VALUE", 5, lambda m: m.param_id == "BAT1_N_CELLS")
    assert value.param_type == mav.MAV_PARAM_TYPE_INT32


@pytest.mark.parametrize("system,component", [(99, 1), (SYSID, 99)])
def test_command_for_another_system_or_component_gets_silence(gcs, system, component):
    gcs.send(lambda m: m.command_long_send(system, component, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                           mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        msg = gcs.conn.recv_match(type=["COMMAND_ACK", "AUTOPILOT_VERSION"], blocking=True, timeout=0.2)
        assert msg is None or msg.get_srcSystem() != SYSID, msg


async def test_bad_input_raised_nothing(gcs):
    assert (await node_status(f"cobot-{SYSID}")).dropped == 0
