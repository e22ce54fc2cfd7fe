"""Mission, geofence and rally lists: what PX4 accepts into them, and how they are kept.

`validate_item` answers an uploaded item the way PX4's MavlinkMissionManager does
(src/modules/mavlink/mavlink_mission.cpp, parse_mavlink_mission_item and the per-type checks of
handle_mission_item_both): which frame goes with which command, and which commands it stores. PX4
stores NaN and out-of-range values and lets its mission feasibility checker fail the mission
later; here they are refused at upload with the MAV_MISSION_INVALID_* code naming the field,
so that a bad mission never becomes the stored one.

`MissionStore` keeps the three lists and the current mission item. A list only changes as a
whole, after a complete upload or a clear (PX4 writes an upload into the inactive one of two
dataman slots and switches over at the end), and it is persisted atomically.
"""

from __future__ import annotations

import json
import math
import os
import struct
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Callable, Iterable

from fsw.core.mavlink import mav

MISSION = mav.MAV_MISSION_TYPE_MISSION
FENCE = mav.MAV_MISSION_TYPE_FENCE
RALLY = mav.MAV_MISSION_TYPE_RALLY
ALL = mav.MAV_MISSION_TYPE_ALL  # only MISSION_CLEAR_ALL takes it
MISSION_TYPES = (MISSION, FENCE, RALLY)

# PX4 dataman capacities: CONFIG_NUM_MISSION_ITMES_SUPPORTED (500, the smallest board setting),
# DM_KEY_FENCE_POINTS_MAX (64), DM_KEY_SAFE_POINTS_MAX (32) in src/modules/dataman/dataman.h.
MAX_ITEMS = {MISSION: 500, FENCE: 64, RALLY: 32}

INT_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
GLOBAL_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT}) | INT_FRAMES

FENCE_COMMANDS = frozenset({
    mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    mav.MAV_CMD_NAV_FENCE_RETURN_POINT,
})
_POLYGON_COMMANDS = frozenset({
    mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
})
_ROI_COMMANDS = frozenset({mav.MAV_CMD_NAV_ROI, mav.MAV_CMD_DO_SET_ROI})

# Commands PX4 parses with a global frame (they carry a position) ...
POSITION_COMMANDS = frozenset({
    mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_UNLIM, mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_LAND,
    mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LOITER_TO_ALT, mav.MAV_CMD_NAV_ROI, mav.MAV_CMD_DO_SET_ROI,
    mav.MAV_CMD_DO_SET_ROI_LOCATION, mav.MAV_CMD_NAV_VTOL_TAKEOFF, mav.MAV_CMD_NAV_VTOL_LAND,
    mav.MAV_CMD_CONDITION_GATE, mav.MAV_CMD_NAV_RALLY_POINT, mav.MAV_CMD_COMPONENT_ARM_DISARM,
    mav.MAV_CMD_DO_AUTOTUNE_ENABLE,
}) | FENCE_COMMANDS
# ... and with MAV_FRAME_MISSION (no position). Most are stored and not acted on; MAVSDK's mission
# plugin emits DO_CHANGE_SPEED, NAV_DELAY, the camera, mount and gimbal-manager items and RTL.
MISSION_FRAME_COMMANDS = frozenset({
    mav.MAV_CMD_DO_JUMP, mav.MAV_CMD_NAV_ROI, mav.MAV_CMD_DO_SET_ROI, mav.MAV_CMD_DO_WINCH, mav.MAV_CMD_DO_GRIPPER,
    mav.MAV_CMD_DO_CHANGE_SPEED, mav.MAV_CMD_DO_SET_HOME, mav.MAV_CMD_DO_LAND_START, mav.MAV_CMD_DO_TRIGGER_CONTROL,
    mav.MAV_CMD_DO_DIGICAM_CONTROL, mav.MAV_CMD_DO_MOUNT_CONFIGURE, mav.MAV_CMD_DO_MOUNT_CONTROL,
    mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, mav.MAV_CMD_SET_CAMERA_FOCUS, mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
    mav.MAV_CMD_IMAGE_START_CAPTURE, mav.MAV_CMD_IMAGE_STOP_CAPTURE, mav.MAV_CMD_VIDEO_START_CAPTURE,
    mav.MAV_CMD_VIDEO_STOP_CAPTURE, mav.MAV_CMD_DO_CONTROL_VIDEO, mav.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
    mav.MAV_CMD_OBLIQUE_SURVEY, mav.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL, mav.MAV_CMD_SET_CAMERA_MODE,
    mav.MAV_CMD_SET_CAMERA_SOURCE, mav.MAV_CMD_DO_VTOL_TRANSITION, mav.MAV_CMD_NAV_DELAY,
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET, mav.MAV_CMD_DO_SET_ROI_NONE,
    mav.MAV_CMD_CONDITION_DELAY, mav.MAV_CMD_CONDITION_DISTANCE, mav.MAV_CMD_DO_SET_ACTUATOR,
    mav.MAV_CMD_DO_AUTOTUNE_ENABLE, mav.MAV_CMD_COMPONENT_ARM_DISARM,
})

# Which commands each list takes. PX4 refuses these in a mission with MAV_MISSION_ERROR; that
# fence and rally lists take only their own commands is ours (PX4 stores any command there).
_NOT_IN_MISSION = (FENCE_COMMANDS - {mav.MAV_CMD_NAV_FENCE_RETURN_POINT}) | {mav.MAV_CMD_NAV_RALLY_POINT}
_LIST_COMMANDS = {
    FENCE: FENCE_COMMANDS,
    RALLY: frozenset({mav.MAV_CMD_NAV_RALLY_POINT}),
}

# Parameters a command cannot do without: (index 1..4, test of a finite value given the item
# count). A NaN or a failed test is refused with MAV_MISSION_INVALID_PARAM<index>.
_PARAM_RULES: dict[int, tuple[tuple[int, Callable[[float, int], bool]], ...]] = {
    mav.MAV_CMD_NAV_LOITER_TIME: ((1, lambda v, n: v >= 0),),
    mav.MAV_CMD_DO_JUMP: ((1, lambda v, n: v == int(v) and 0 <= v < n), (2, lambda v, n: v == int(v) and v >= -1)),
    mav.MAV_CMD_DO_CHANGE_SPEED: ((2, lambda v, n: True),),
    mav.MAV_CMD_NAV_DELAY: ((1, lambda v, n: True),),
    mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: ((1, lambda v, n: True),),
    mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: ((1, lambda v, n: True),),
    mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: ((1, lambda v, n: v > 0),),
    mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: ((1, lambda v, n: v > 0),),
}
_INVALID_PARAM = {1: mav.MAV_MISSION_INVALID_PARAM1, 2: mav.MAV_MISSION_INVALID_PARAM2,
                  3: mav.MAV_MISSION_INVALID_PARAM3, 4: mav.MAV_MISSION_INVALID_PARAM4}

MAX_LAT_E7 = 900_000_000
MAX_LON_E7 = 1_800_000_000


@dataclass(frozen=True)
class MissionItem:
    """One stored item, as MISSION_ITEM_INT carries it.

    For a global frame x and y are latitude and longitude in degrees * 1e7 and the frame is the
    *_INT one, whichever message brought the item; otherwise x and y are the integer param5/6.
    """
    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = MISSION


def validate_item(item: MissionItem, count: int) -> int:
    """The MAV_MISSION_RESULT for item `item.seq` of an upload of `count` items of its type."""
    if not 0 <= item.seq < count:
        return mav.MAV_MISSION_INVALID_SEQUENCE
    if item.frame in GLOBAL_FRAMES:
        accepted = POSITION_COMMANDS
        roi_modes = (mav.MAV_ROI_LOCATION, mav.MAV_ROI_NONE)
    elif item.frame == mav.MAV_FRAME_MISSION:
        accepted = MISSION_FRAME_COMMANDS
        roi_modes = (mav.MAV_ROI_NONE, mav.MAV_ROI_WPNEXT, mav.MAV_ROI_WPINDEX)
    else:
        return mav.MAV_MISSION_UNSUPPORTED_FRAME
    if item.command not in accepted:
        return mav.MAV_MISSION_UNSUPPORTED
    if item.command in _ROI_COMMANDS and not (math.isfinite(item.param1) and int(item.param1) in roi_modes):
        return mav.MAV_MISSION_INVALID_PARAM1
    result = _list_check(item)
    if result == mav.MAV_MISSION_ACCEPTED:
        result = _param_check(item, count)
    if result == mav.MAV_MISSION_ACCEPTED and item.frame in GLOBAL_FRAMES:
        result = _position_check(item)
    return result


def _list_check(item: MissionItem) -> int:
    if item.mission_type == MISSION:
        return mav.MAV_MISSION_ERROR if item.command in _NOT_IN_MISSION else mav.MAV_MISSION_ACCEPTED
    if item.command not in _LIST_COMMANDS.get(item.mission_type, ()):
        return mav.MAV_MISSION_UNSUPPORTED
    if item.command in _POLYGON_COMMANDS and math.isfinite(item.param1) and item.param1 + 0.5 < 3:
        return mav.MAV_MISSION_ERROR  # PX4: "Fence: too few vertices"
    return mav.MAV_MISSION_ACCEPTED


def _param_check(item: MissionItem, count: int) -> int:
    values = (item.param1, item.param2, item.param3, item.param4)
    for index, test in _PARAM_RULES.get(item.command, ()):
        value = values[index - 1]
        if not (math.isfinite(value) and test(value, count)):
            return _INVALID_PARAM[index]
    return mav.MAV_MISSION_ACCEPTED


def _position_check(item: MissionItem) -> int:
    if abs(item.x) > MAX_LAT_E7:
        return mav.MAV_MISSION_INVALID_PARAM5_X
    if abs(item.y) > MAX_LON_E7:
        return mav.MAV_MISSION_INVALID_PARAM6_Y
    if not math.isfinite(item.z):
        return mav.MAV_MISSION_INVALID_PARAM7
    return mav.MAV_MISSION_ACCEPTED


def _content(items: Iterable[MissionItem]) -> list[bytes]:
    """What PX4's mission CRC covers: everything but seq, current and mission_type."""
    return [struct.pack("<BHBffffiif", i.frame, i.command, i.autocontinue, i.param1, i.param2, i.param3,
                        i.param4, i.x, i.y, i.z) for i in items]


def _current_after_upload(items: tuple[MissionItem, ...], previous: int) -> int:
    """The item marked current (the last one, as PX4 takes it), else the previous index kept in range.

    The fallback is PX4's navigator (MissionBase::updateMavlinkMission, current_seq < 0)."""
    marked = [i.seq for i in items if i.current]
    return marked[-1] if marked else max(0, min(previous, len(items) - 1))


_FIELD_TYPES = {"int": int, "float": float}


def _item_from_json(saved: dict) -> MissionItem:
    return MissionItem(**{f.name: _FIELD_TYPES[f.type](saved[f.name]) for f in fields(MissionItem)})


def _valid_list(mission_type: int, items: tuple[MissionItem, ...]) -> bool:
    return len(items) <= MAX_ITEMS[mission_type] and all(
        i.seq == n and i.mission_type == mission_type and validate_item(i, len(items)) == mav.MAV_MISSION_ACCEPTED
        for n, i in enumerate(items))


# listener(mission_type, items_changed): items_changed is False when only the current item moved.
Listener = Callable[[int, bool], None]


class MissionStore:
    """The three lists and the current mission item; every change is persisted, then announced."""

    def __init__(self, path: Path | None = None):
        self._items: dict[int, tuple[MissionItem, ...]] = {t: () for t in MISSION_TYPES}
        self._current_seq = 0
        self._listeners: list[Listener] = []
        self.path = path
        if path is not None and path.exists():
            self._load(path)

    @property
    def current_seq(self) -> int:
        return self._current_seq

    def items(self, mission_type: int) -> tuple[MissionItem, ...]:
        """The list of a type; empty for a type that is not stored (PX4 counts those as 0 items)."""
        return self._items.get(mission_type, ())

    def on_change(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def replace(self, mission_type: int, items: Iterable[MissionItem]) -> bool:
        """Install a completely received upload; False when it equals the stored list.

        Like PX4 (which compares CRCs), an identical upload changes nothing, not even the current item.
        """
        new = tuple(items)
        if _content(new) == _content(self._items[mission_type]):
            return False
        self._items[mission_type] = new
        if mission_type == MISSION:
            self._current_seq = _current_after_upload(new, self._current_seq)
        self._commit(mission_type, True)
        return True

    def clear(self, mission_type: int) -> None:
        """Empty one list, or all three for MAV_MISSION_TYPE_ALL; the mission restarts at item 0."""
        for t in MISSION_TYPES if mission_type == ALL else (mission_type,):
            self._items[t] = ()
            if t == MISSION:
                self._current_seq = 0
            self._commit(t, True)

    def set_current(self, seq: int) -> bool:
        """Make mission item `seq` the current one; False when the mission has no such item."""
        if not 0 <= seq < len(self._items[MISSION]):
            return False
        if seq != self._current_seq:
            self._current_seq = seq
            self._commit(MISSION, False)
        return True

    def _commit(self, mission_type: int, items_changed: bool) -> None:
        self._save()
        for listener in self._listeners:
            listener(mission_type, items_changed)

    def _load(self, path: Path) -> None:
        try:
            saved = json.loads(path.read_text())
            lists = {t: tuple(_item_from_json(i) for i in saved["items"][str(t)]) for t in MISSION_TYPES}
            current = int(saved["current_seq"])
            valid = all(_valid_list(t, items) for t, items in lists.items())
        except (OSError, ValueError, TypeError, KeyError, AttributeError):
            return  # an unreadable file leaves the lists empty
        if valid and 0 <= current < max(len(lists[MISSION]), 1):
            self._items, self._current_seq = lists, current

    def _save(self) -> None:
        if self.path is None:
            return
        saved = {"current_seq": self._current_seq,
                 "items": {str(t): [asdict(i) for i in self._items[t]] for t in MISSION_TYPES}}
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(saved, indent=1))
        os.replace(tmp, self.path)
