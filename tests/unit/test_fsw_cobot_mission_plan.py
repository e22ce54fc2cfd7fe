"""QGroundControl plan files as the mission store's lists, checked as a MAVLink upload is; and
the Cobot's mission endpoint (dtn://cobot-K/mission) that loads one and answers with a bundle."""

import json
import math

import pytest

from fsw.cobot.dtn_services import CobotServices
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.mavlink_endpoint import MavlinkEndpoint
from fsw.cobot.mission import FENCE, MISSION, RALLY
from fsw.cobot.mission_plan import PlanError, load_plan
from fsw.cobot.mission_protocol import State
from fsw.cobot.params import ALL as FSW_PARAMS
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.params import ParamStore
from fsw.dtn.agent import Agent
from fsw.dtn.bundle import CreationTimestamp, decode_bundle, endpoint, make_bundle
from fsw.dtn.store import BundleStore

T0 = 800_000_000_000
LAT, LON = -9.4, 143.2  # near Sotra Patera


def waypoint(lat, lon, alt, command=mav.MAV_CMD_NAV_WAYPOINT, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT):
    return {"type": "SimpleItem", "autoContinue": True, "command": command, "frame": frame, "doJumpId": 1,
            "params": [0, 0, 0, None, lat, lon, alt]}


def plan_file(items=None, fence=None, rally=None) -> bytes:
    items = items if items is not None else [waypoint(LAT, LON, 5, mav.MAV_CMD_NAV_TAKEOFF),
                                             waypoint(LAT + 1e-4, LON, 5), waypoint(LAT, LON, 0, mav.MAV_CMD_NAV_LAND)]
    return json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                       "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "items": items,
                                   "plannedHomePosition": [LAT, LON, 0]},
                       "geoFence": fence or {"version": 2, "polygons": [], "circles": []},
                       "rallyPoints": {"version": 2, "points": rally or []}}).encode()


def test_a_plan_becomes_the_three_lists_as_an_upload_stores_them():
    fence = {"version": 2, "polygons": [{"inclusion": True, "version": 1,
                                         "polygon": [[LAT, LON], [LAT + 1e-3, LON], [LAT, LON + 1e-3]]}],
             "circles": [{"inclusion": False, "version": 1, "circle": {"center": [LAT, LON], "radius": 20}}]}
    lists = load_plan(plan_file(fence=fence, rally=[[LAT, LON + 1e-4, 10]]))
    mission = lists[MISSION]
    assert [i.command for i in mission] == [mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LAND]
    assert [i.seq for i in mission] == [0, 1, 2] and mission[0].current == 1
    assert mission[1].frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and mission[1].x == round((LAT + 1e-4) * 1e7)
    assert math.isnan(mission[0].param4)  # null in the file: NaN, as QGroundControl means it
    assert [(i.command, i.param1) for i in lists[FENCE]] == [(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 3)] * 3 + [
        (mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 20)]
    assert [(i.command, i.z, i.mission_type) for i in lists[RALLY]] == [(mav.MAV_CMD_NAV_RALLY_POINT, 10, RALLY)]


@pytest.mark.parametrize("data, result, item", [
    (b"{", mav.MAV_MISSION_ERROR, -1),
    (json.dumps({"fileType": "Mission"}).encode(), mav.MAV_MISSION_ERROR, -1),
    (plan_file([{"type": "ComplexItem", "complexItemType": "survey"}]), mav.MAV_MISSION_UNSUPPORTED, 0),
    (plan_file([waypoint(LAT, LON, 5), {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0]}]),
     mav.MAV_MISSION_ERROR, 1),
    (plan_file([waypoint(LAT, LON, 5, frame=mav.MAV_FRAME_BODY_FRD)]), mav.MAV_MISSION_UNSUPPORTED_FRAME, 0),
    (plan_file([waypoint(95.0, LON, 5)]), mav.MAV_MISSION_INVALID_PARAM5_X, 0),
    (plan_file([waypoint(LAT, LON, 5)] * 501), mav.MAV_MISSION_NO_SPACE, -1),
    (plan_file([waypoint(LAT, LON, 5, command=mav.MAV_CMD_NAV_RALLY_POINT)]), mav.MAV_MISSION_ERROR, 0),
])
def test_a_plan_that_an_upload_would_refuse_is_refused_with_the_same_result(data, result, item):
    with pytest.raises(PlanError) as refused:
        load_plan(data)
    assert (refused.value.result, refused.value.item) == (result, item)


class Cobot:
    """A Cobot's endpoint and services, and an agent that takes its answers."""

    def __init__(self):
        self.out = []
        params = ParamStore(FSW_PARAMS)
        fsw = FlightSoftware(params, lambda severity, text: None)
        self.endpoint = MavlinkEndpoint(3, fsw, params, self.out.append)
        self.services = CobotServices(self.endpoint, lambda: T0 + 1000)
        self.services.agent = Agent("cobot-3", BundleStore(":memory:", 1_000_000), lambda peer, frame: None,
                                    self.services.deliver)

    def uplink(self, payload: bytes, service="mission"):
        bundle = make_bundle(endpoint("earth", "ops"), endpoint("cobot-3", service), payload, CreationTimestamp(T0, 0),
                             3_600_000)
        self.services.deliver(bundle)

    def answers(self):
        agent = self.services.agent
        return [(h.destination, json.loads(self._payload(h.key))) for h in agent.held()]

    def _payload(self, key):
        return decode_bundle(self.services.agent.store.data(key)).payload

    def texts(self):
        parser = DatagramParser()
        return [m.text for frame in self.out for m in parser.parse(frame) if m.get_type() == "STATUSTEXT"]


def test_an_uplinked_plan_is_loaded_and_answered_to_its_sender():
    cobot = Cobot()
    cobot.uplink(plan_file(rally=[[LAT, LON, 10]]))
    assert len(cobot.endpoint.missions.items(MISSION)) == 3 and len(cobot.endpoint.missions.items(RALLY)) == 1
    assert cobot.answers() == [("dtn://earth/ops", {"result": "MAV_MISSION_ACCEPTED", "mission": 3, "fence": 0, "rally": 1})]
    assert cobot.texts() == ["DTN mission loaded: 3 mission, 0 fence, 1 rally"]


def test_a_refused_plan_leaves_the_mission_and_says_why():
    cobot = Cobot()
    cobot.uplink(plan_file())
    cobot.uplink(plan_file([waypoint(95.0, LON, 5)]))
    assert len(cobot.endpoint.missions.items(MISSION)) == 3  # the first plan's
    accepted, refused = sorted((answer for _, answer in cobot.answers()), key=lambda a: a["result"])
    assert accepted["result"] == "MAV_MISSION_ACCEPTED" and refused == {"result": "MAV_MISSION_INVALID_PARAM5_X", "list": "mission", "item": 0,
                      "reason": "mission item 0 (command 16): MAV_MISSION_INVALID_PARAM5_X"}
    assert "DTN mission refused: mission item 0" in "".join(cobot.texts())  # in 50-character chunks


def test_a_plan_is_refused_while_a_mavlink_transfer_is_under_way():
    cobot = Cobot()
    cobot.endpoint.mission.state = State.GETLIST
    cobot.uplink(plan_file())
    assert cobot.endpoint.missions.items(MISSION) == ()
    assert cobot.answers()[0][1]["result"] == "MAV_MISSION_DENIED"


def test_a_bundle_for_a_service_the_cobot_has_not_is_counted_and_unanswered():
    cobot = Cobot()
    cobot.uplink(b"x", service="nothing")
    assert cobot.services.unserved == 1 and cobot.answers() == []
