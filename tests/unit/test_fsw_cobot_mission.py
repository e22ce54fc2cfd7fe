"""Mission items and their store: PX4's acceptance rules, atomic lists, current item, persistence."""

import json
import math
from dataclasses import replace

import pytest

from fsw.core.mavlink import mav
from fsw.cobot.mission import ALL, FENCE, MISSION, RALLY, MissionItem, MissionStore, validate_item

NAN = math.nan
LAT, LON = 473977420, 85455940


def wp(seq=0, **fields):
    """A waypoint as MAVSDK uploads it: relative altitude, hold time, acceptance radius, NaN yaw."""
    item = MissionItem(seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1,
                       0.5, 1.0, 0.0, NAN, LAT, LON, 10.0)
    return replace(item, **fields)


def do(command, p=(0.0, 0.0, 0.0, 0.0), x=0, y=0, z=NAN, seq=0):
    """A MAV_FRAME_MISSION item (no position)."""
    return MissionItem(seq, mav.MAV_FRAME_MISSION, command, 0, 1, *p, x, y, z)


def fence(command, param1, seq=0, mission_type=FENCE):
    return MissionItem(seq, mav.MAV_FRAME_GLOBAL_INT, command, 0, 1, param1, 0.0, 0.0, 0.0, LAT, LON, 0.0,
                       mission_type)


# --- validate_item -----------------------------------------------------------------------------

@pytest.mark.parametrize("item", [
    wp(),
    wp(frame=mav.MAV_FRAME_GLOBAL_INT),
    wp(frame=mav.MAV_FRAME_GLOBAL),  # a float frame in MISSION_ITEM_INT: PX4 reads x, y as 1e7 degrees
    wp(command=mav.MAV_CMD_NAV_TAKEOFF, x=0, y=0),  # lat/lon 0: "here"
    wp(command=mav.MAV_CMD_NAV_LAND),
    wp(command=mav.MAV_CMD_NAV_LOITER_TIME, param1=10.0),
    wp(command=mav.MAV_CMD_NAV_LOITER_UNLIM),
    do(mav.MAV_CMD_DO_CHANGE_SPEED, (1.0, 5.0, -1.0, 0.0)),
    do(mav.MAV_CMD_DO_JUMP, (0.0, -1.0, 0.0, 0.0)),
    do(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, (NAN, NAN, NAN, NAN), z=0.0),
    do(mav.MAV_CMD_NAV_DELAY, (2.0, -1.0, -1.0, -1.0), z=0.0),
    do(mav.MAV_CMD_IMAGE_START_CAPTURE, (0.0, 0.0, 1.0, NAN)),
    do(mav.MAV_CMD_IMAGE_STOP_CAPTURE, (0.0, NAN, NAN, NAN)),
    do(mav.MAV_CMD_VIDEO_START_CAPTURE, (0.0, NAN, NAN, NAN)),
    do(mav.MAV_CMD_VIDEO_STOP_CAPTURE, (0.0, NAN, NAN, NAN)),
    do(mav.MAV_CMD_DO_SET_CAM_TRIGG_DIST, (25.0, 0.0, 1.0, NAN)),
    do(mav.MAV_CMD_DO_MOUNT_CONFIGURE, (mav.MAV_MOUNT_MODE_MAVLINK_TARGETING, 0.0, 0.0, 1.0), z=2.0),
    do(mav.MAV_CMD_DO_MOUNT_CONTROL, (-45.0, 0.0, 30.0, NAN), z=mav.MAV_MOUNT_MODE_MAVLINK_TARGETING),
    do(mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, (-45.0, 30.0, NAN, NAN), x=12, z=0.0),
    do(mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, (-2.0, -2.0, -1.0, -1.0), z=0.0),
], ids=lambda item: f"{item.command}/{item.frame}")
def test_items_mavsdk_uploads_are_accepted(item):
    assert validate_item(item, 2) == mav.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize("item, count, result", [
    (wp(frame=mav.MAV_FRAME_LOCAL_NED), 1, mav.MAV_MISSION_UNSUPPORTED_FRAME),
    (wp(frame=mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT), 1, mav.MAV_MISSION_UNSUPPORTED_FRAME),
    (wp(command=31000), 1, mav.MAV_MISSION_UNSUPPORTED),
    (wp(frame=mav.MAV_FRAME_MISSION), 1, mav.MAV_MISSION_UNSUPPORTED),  # a waypoint needs a position
    (replace(do(mav.MAV_CMD_DO_CHANGE_SPEED, (1.0, 5.0, -1.0, 0.0)), frame=mav.MAV_FRAME_GLOBAL_INT), 1,
     mav.MAV_MISSION_UNSUPPORTED),
    (wp(x=900_000_001), 1, mav.MAV_MISSION_INVALID_PARAM5_X),
    (wp(y=-1_800_000_001), 1, mav.MAV_MISSION_INVALID_PARAM6_Y),
    (wp(z=NAN), 1, mav.MAV_MISSION_INVALID_PARAM7),
    (wp(command=mav.MAV_CMD_NAV_LOITER_TIME, param1=NAN), 1, mav.MAV_MISSION_INVALID_PARAM1),
    (wp(command=mav.MAV_CMD_NAV_LOITER_TIME, param1=-1.0), 1, mav.MAV_MISSION_INVALID_PARAM1),
    (do(mav.MAV_CMD_DO_JUMP, (NAN, 1.0, 0.0, 0.0)), 2, mav.MAV_MISSION_INVALID_PARAM1),
    (do(mav.MAV_CMD_DO_JUMP, (2.0, 1.0, 0.0, 0.0)), 2, mav.MAV_MISSION_INVALID_PARAM1),  # no item 2
    (do(mav.MAV_CMD_DO_JUMP, (0.5, 1.0, 0.0, 0.0)), 2, mav.MAV_MISSION_INVALID_PARAM1),
    (do(mav.MAV_CMD_DO_JUMP, (0.0, NAN, 0.0, 0.0)), 2, mav.MAV_MISSION_INVALID_PARAM2),
    (do(mav.MAV_CMD_DO_CHANGE_SPEED, (1.0, NAN, -1.0, 0.0)), 1, mav.MAV_MISSION_INVALID_PARAM2),
    (do(mav.MAV_CMD_NAV_DELAY, (NAN, -1.0, -1.0, -1.0)), 1, mav.MAV_MISSION_INVALID_PARAM1),
    (do(mav.MAV_CMD_DO_SET_ROI, (mav.MAV_ROI_LOCATION, 0.0, 0.0, 0.0)), 1, mav.MAV_MISSION_INVALID_PARAM1),
    (wp(command=mav.MAV_CMD_DO_SET_ROI, param1=mav.MAV_ROI_WPNEXT), 1, mav.MAV_MISSION_INVALID_PARAM1),
    (wp(seq=1), 1, mav.MAV_MISSION_INVALID_SEQUENCE),
    (wp(seq=-1), 1, mav.MAV_MISSION_INVALID_SEQUENCE),
    (fence(mav.MAV_CMD_NAV_RALLY_POINT, 0.0, mission_type=MISSION), 1, mav.MAV_MISSION_ERROR),
    (fence(mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 50.0, mission_type=MISSION), 1, mav.MAV_MISSION_ERROR),
    (fence(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 2.0), 1, mav.MAV_MISSION_ERROR),  # < 3 vertices
    (fence(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, NAN), 1, mav.MAV_MISSION_INVALID_PARAM1),
    (fence(mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 0.0), 1, mav.MAV_MISSION_INVALID_PARAM1),
    (wp(mission_type=FENCE), 1, mav.MAV_MISSION_UNSUPPORTED),
    (wp(mission_type=RALLY), 1, mav.MAV_MISSION_UNSUPPORTED),
])
def test_validation_errors(item, count, result):
    assert validate_item(item, count) == result


def test_fence_and_rally_items_accepted_in_their_lists():
    assert validate_item(fence(mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 3.0), 3) == mav.MAV_MISSION_ACCEPTED
    assert validate_item(fence(mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 50.0), 1) == mav.MAV_MISSION_ACCEPTED
    assert validate_item(fence(mav.MAV_CMD_NAV_RALLY_POINT, 0.0, mission_type=RALLY), 1) == mav.MAV_MISSION_ACCEPTED


# --- MissionStore ------------------------------------------------------------------------------

def mission(n=3, current=0):
    return [wp(seq=i, current=int(i == current), x=LAT + i * 1000) for i in range(n)]


@pytest.fixture
def changes():
    return []


@pytest.fixture
def store(changes):
    s = MissionStore()
    s.on_change(lambda mission_type, items_changed: changes.append((mission_type, items_changed)))
    return s


def test_empty_store():
    s = MissionStore()
    assert [s.items(t) for t in (MISSION, FENCE, RALLY)] == [(), (), ()]
    assert s.current_seq == 0
    assert s.items(ALL) == ()


def test_replace_installs_and_announces(store, changes):
    assert store.replace(MISSION, mission(3, current=1))
    assert [i.seq for i in store.items(MISSION)] == [0, 1, 2]
    assert store.current_seq == 1  # the item the upload marked current
    assert changes == [(MISSION, True)]


def test_identical_upload_changes_nothing(store, changes):
    store.replace(MISSION, mission(3))
    store.set_current(2)
    changes.clear()
    assert not store.replace(MISSION, mission(3, current=1))  # only the current flag differs
    assert store.current_seq == 2 and changes == []


def test_upload_without_current_keeps_index_in_range(store):
    store.replace(MISSION, mission(5))
    store.set_current(4)
    store.replace(MISSION, [replace(i, current=0) for i in mission(5)][:2] + [wp(seq=2, z=20.0)])
    assert store.current_seq == 2  # PX4's navigator: the previous index, constrained to the new count


def test_set_current(store, changes):
    store.replace(MISSION, mission(3))
    changes.clear()
    assert store.set_current(2)
    assert store.current_seq == 2 and changes == [(MISSION, False)]
    assert not store.set_current(3) and not store.set_current(-1)
    assert store.current_seq == 2


def test_fence_and_rally_are_kept_separately(store, changes):
    store.replace(MISSION, mission(3, current=2))
    store.replace(FENCE, [fence(mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 50.0)])
    store.replace(RALLY, [fence(mav.MAV_CMD_NAV_RALLY_POINT, 0.0, mission_type=RALLY)])
    assert len(store.items(MISSION)) == 3 and store.current_seq == 2
    assert store.items(FENCE)[0].command == mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
    assert store.items(RALLY)[0].command == mav.MAV_CMD_NAV_RALLY_POINT
    store.clear(FENCE)
    assert store.items(FENCE) == () and len(store.items(RALLY)) == 1 and store.current_seq == 2
    assert changes[-1] == (FENCE, True)


def test_clear_all(store, changes):
    store.replace(MISSION, mission(3, current=2))
    store.replace(RALLY, [fence(mav.MAV_CMD_NAV_RALLY_POINT, 0.0, mission_type=RALLY)])
    changes.clear()
    store.clear(ALL)
    assert [store.items(t) for t in (MISSION, FENCE, RALLY)] == [(), (), ()]
    assert store.current_seq == 0
    assert changes == [(MISSION, True), (FENCE, True), (RALLY, True)]


def test_persistence_across_stores(tmp_path):
    path = tmp_path / "mission.json"
    first = MissionStore(path)
    first.replace(MISSION, mission(3) + [do(mav.MAV_CMD_DO_CHANGE_SPEED, (1.0, 5.0, -1.0, 0.0), seq=3)])
    first.replace(FENCE, [fence(mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 30.0)])
    first.set_current(1)
    second = MissionStore(path)
    assert second.current_seq == 1
    assert _bits(second.items(MISSION)) == _bits(first.items(MISSION))  # NaN survives the file
    assert second.items(FENCE) == first.items(FENCE)
    assert not list(tmp_path.glob("*.tmp"))


def _bits(items):
    return [repr(i) for i in items]


@pytest.mark.parametrize("content", [
    "{not json",
    "[]",
    json.dumps({"current_seq": 0}),
    json.dumps({"current_seq": 0, "items": {"0": [{"seq": 0}], "1": [], "2": []}}),
    json.dumps({"current_seq": 5, "items": {"0": [], "1": [], "2": []}}),
])
def test_unreadable_file_is_ignored(tmp_path, content):
    path = tmp_path / "mission.json"
    path.write_text(content)
    s = MissionStore(path)
    assert s.items(MISSION) == () and s.current_seq == 0


def test_file_with_an_invalid_item_is_ignored(tmp_path):
    path = tmp_path / "mission.json"
    MissionStore(path).replace(MISSION, mission(2))
    saved = json.loads(path.read_text())
    saved["items"]["0"][1]["frame"] = mav.MAV_FRAME_LOCAL_NED
    path.write_text(json.dumps(saved))
    assert MissionStore(path).items(MISSION) == ()
