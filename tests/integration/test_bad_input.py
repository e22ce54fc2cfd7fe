"""Bad input over MAVLink is answered as PX4 answers it (an error code, or silence), never with a
crash: malformed mission items, a parameter of the wrong type, commands for other systems or
components. Cobot 3 (the one with the empty battery) takes them."""

from __future__ import annotations

import math
import time

import pytest

from fsw.core.keys import HOMEBASE_SYSID
from fsw.core.mavlink import mav
from tests.integration.conftest import LOW_BATTERY_SYSID
from tests.integration.ground import Gcs, node_status

pytestmark = pytest.mark.integration

SYSID = LOW_BATTERY_SYSID
FLIER = 5  # a Cobot that can fly, for what needs one in the air
HOME_LAT, HOME_LON = int(-14.5 * 1e7), int(-40.0 * 1e7)


MISSION_REQUESTS = ["MISSION_REQUEST_INT", "MISSION_REQUEST"]


def upload_one_bad_item(gcs: Gcs, **changes) -> int:
    """MISSION_COUNT 2, then the requested item 0 with `changes`: the MISSION_ACK type. As a ground
    station does over a radio that loses a frame now and then: the count is resent until item 0 is
    requested, the item again when the Cobot asks again, and the upload starts over if no answer
    comes (its ACK lost)."""
    item = dict(seq=0, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=mav.MAV_CMD_NAV_WAYPOINT, current=1,
                autocontinue=1, param1=0.0, param2=1.0, param3=0.0, param4=math.nan, x=HOME_LAT, y=HOME_LON, z=3.0)
    item.update(changes)

    def send_item(m):
        m.mission_item_int_send(SYSID, 1, item["seq"], item["frame"], item["command"], item["current"],
                                item["autocontinue"], item["param1"], item["param2"], item["param3"], item["param4"],
                                item["x"], item["y"], item["z"], mav.MAV_MISSION_TYPE_MISSION)

    def from_cobot(m):
        return m.get_srcSystem() == SYSID

    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        gcs.request(lambda m: m.mission_count_send(SYSID, 1, 2, mav.MAV_MISSION_TYPE_MISSION), MISSION_REQUESTS,
                    lambda m: from_cobot(m) and m.seq == 0)
        gcs.send(send_item)
        try:
            while (msg := gcs.wait(["MISSION_ACK", *MISSION_REQUESTS], 2, from_cobot)).get_type() != "MISSION_ACK":
                gcs.send(send_item)  # the item was lost: the Cobot asks for it again
        except AssertionError:
            continue  # no answer: the ACK was lost, start over
        return msg.type
    raise AssertionError("no MISSION_ACK for the bad item within 20 s")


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
    gcs.request(lambda m: m.mission_count_send(SYSID, 1, 1, mav.MAV_MISSION_TYPE_MISSION), MISSION_REQUESTS,
                lambda m: m.get_srcSystem() == SYSID)
    gcs.send(lambda m: m.mission_item_int_send(SYSID, 1, 7, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                               mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 1, 0, math.nan, HOME_LAT, HOME_LON,
                                               3.0, mav.MAV_MISSION_TYPE_MISSION))
    # PX4 ignores an item out of sequence and asks for the one it wants again
    again = gcs.wait(MISSION_REQUESTS, 5, lambda m: m.get_srcSystem() == SYSID)
    assert again.seq == 0
    gcs.send(lambda m: m.mission_request_list_send(SYSID, 1, mav.MAV_MISSION_TYPE_MISSION))


def test_parameter_of_the_wrong_type_is_refused_unchanged(gcs):
    text = gcs.request(lambda m: m.param_set_send(SYSID, 1, b"BAT1_N_CELLS", 7.0, mav.MAV_PARAM_TYPE_REAL32),
                       "STATUSTEXT", lambda m: "BAT1_N_CELLS" in m.text)
    assert "wrong type" in text.text
    value = gcs.request(lambda m: m.param_request_read_send(SYSID, 1, b"BAT1_N_CELLS", -1), "PARAM_VALUE",
                        lambda m: m.param_id == "BAT1_N_CELLS")
    assert value.param_type == mav.MAV_PARAM_TYPE_INT32


@pytest.mark.parametrize("system,component", [(99, 1), (SYSID, 99)])
def test_command_for_another_system_or_component_gets_silence(gcs, system, component):
    gcs.send(lambda m: m.command_long_send(system, component, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                           mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        msg = gcs.conn.recv_match(type=["COMMAND_ACK", "AUTOPILOT_VERSION"], blocking=True, timeout=0.2)
        assert msg is None or msg.get_srcSystem() != SYSID, msg


def homebase_command(gcs: Gcs, command: int, *params: float):
    """A command to the Home-base (system 200) on this Cobot's API link, resent until answered:
    its MAV_RESULT and, when refused, the STATUSTEXT of its reason ('' when accepted)."""
    p = list(params) + [0.0] * (7 - len(params))
    ack = gcs.request(lambda m: m.command_long_send(HOMEBASE_SYSID, 0, command, 0, *p), "COMMAND_ACK",
                      lambda m: m.get_srcSystem() == HOMEBASE_SYSID and m.command == command)
    if ack.result == mav.MAV_RESULT_ACCEPTED:
        return ack.result, ""
    return ack.result, gcs.wait("STATUSTEXT", 5, lambda m: m.get_srcSystem() == HOMEBASE_SYSID).text


@pytest.mark.parametrize("command,params,result,reason", [
    (mav.MAV_CMD_SS_CHARGE, (2, 1), mav.MAV_RESULT_TEMPORARILY_REJECTED, "bay 2 is empty"),
    (mav.MAV_CMD_SS_LAB_RUN, (SYSID, 7, 0), mav.MAV_RESULT_DENIED, "no sample 300007 in the lab"),
    (mav.MAV_CMD_SS_BAY_RELEASE, (9,), mav.MAV_RESULT_DENIED, "bay"),
    (mav.MAV_CMD_SS_SAMPLE_HANDOVER, (1, 1, 2, 0), mav.MAV_RESULT_DENIED, "not latched in bay 1"),
])
def test_the_homebase_refuses_what_names_nothing_real_with_the_reason(gcs, command, params, result, reason):
    got, text = homebase_command(gcs, command, *params)
    assert got == result and reason in text, text


def test_a_bay_request_when_all_bays_are_taken_is_refused_with_the_reason(gcs):
    for cobot in (1, 2, 4, 5):  # the swarm's four bays, for four Cobots
        assert homebase_command(gcs, mav.MAV_CMD_SS_BAY_REQUEST, cobot, 0)[0] == mav.MAV_RESULT_ACCEPTED
    result, text = homebase_command(gcs, mav.MAV_CMD_SS_BAY_REQUEST, SYSID, 0)
    assert result == mav.MAV_RESULT_TEMPORARILY_REJECTED and "no free bay" in text, text
    for bay in range(1, 5):  # nothing latched: each assignment is released again
        assert homebase_command(gcs, mav.MAV_CMD_SS_BAY_RELEASE, bay)[0] == mav.MAV_RESULT_ACCEPTED


def test_a_sample_command_while_flying_is_refused_with_the_reason(swarm):
    flier = Gcs(FLIER)
    try:
        flier.take_off()
        ack = flier.command(mav.MAV_CMD_SS_SAMPLE, 1)
        assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
        text = flier.wait("STATUSTEXT", 5, lambda m: m.get_srcSystem() == FLIER and "Sample" in m.text)
        assert text.text == "Sample denied: airborne, land on the ground"
        sampler = flier.wait("SS_SAMPLER_STATUS", 5, lambda m: m.get_srcSystem() == FLIER)
        assert sampler.state == mav.SS_SAMPLER_STATE_STOWED and sampler.samples == 0  # nothing changed
        flier.land()
    finally:
        flier.close()


async def test_bad_input_raised_nothing(gcs):
    assert (await node_status(f"cobot-{SYSID}")).dropped == 0
