"""A QGroundControl plan file (`.plan`, the JSON a PX4 user saves and uplinks) as the three lists
the mission store holds, each item taken and checked exactly as a MAVLink upload's (as a
MISSION_ITEM is taken, `item_from_degrees`, then `validate_item`).

Read as QGroundControl writes it (src/MissionManager/PlanMasterController, MissionController,
GeoFenceController, RallyPointController): `mission.items` of type SimpleItem with `command`,
`frame`, `autoContinue` and seven `params` (null for NaN, params 5 and 6 the latitude and
longitude in degrees for a global frame); `geoFence.polygons` (`inclusion`, `polygon` of
[lat, lon]) and `geoFence.circles` (`inclusion`, `circle.center`, `circle.radius`) sent as the
fence items QGroundControl sends (MAV_FRAME_GLOBAL, param1 the vertex count or the radius);
`rallyPoints.points` of [lat, lon, alt] as MAV_CMD_NAV_RALLY_POINT relative to home. A
ComplexItem (survey, corridor) is refused: QGroundControl expands it itself before an upload.
"""

from __future__ import annotations

import json
import math

from fsw.core.mavlink import mav
from fsw.cobot.mission import FENCE, MAX_ITEMS, MISSION, RALLY, MissionItem, validate_item
from fsw.cobot.mission_protocol import item_from_degrees

LIST_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}


def result_name(result: int) -> str:
    """A MAV_MISSION_RESULT's name, as the dialect has it."""
    entry = mav.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry is not None else str(result)


class PlanError(ValueError):
    """A plan that cannot be loaded: `result` the MAV_MISSION_RESULT a MAVLink upload would get,
    `mission_type` and `item` where (item -1: the file or the list as a whole)."""

    def __init__(self, message: str, result: int = mav.MAV_MISSION_ERROR, mission_type: int = MISSION, item: int = -1):
        super().__init__(message)
        self.result, self.mission_type, self.item = result, mission_type, item


def load_plan(data: bytes) -> dict[int, tuple[MissionItem, ...]]:
    """The lists of a plan file, each complete and valid, or PlanError."""
    try:
        plan = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PlanError(f"not a plan file: {exc}") from None
    if not isinstance(plan, dict) or plan.get("fileType") != "Plan":
        raise PlanError('not a plan file: no "fileType": "Plan"')
    lists = {MISSION: _mission(_section(plan, "mission", "items")),
             FENCE: _fence(plan.get("geoFence") or {}),
             RALLY: [_rally(p) for p in _section(plan, "rallyPoints", "points")]}
    return {t: _checked(t, raw) for t, raw in lists.items()}


def _section(plan: dict, name: str, field: str) -> list:
    section = plan.get(name) or {}
    value = section.get(field, []) if isinstance(section, dict) else None
    if not isinstance(value, list):
        raise PlanError(f'"{name}.{field}": a list expected')
    return value


def _number(value: object, what: str) -> float:
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlanError(f"{what}: {value!r} is not a number")
    return float(value)


def _item(frame: int, command: int, params: list, autocontinue: bool = True) -> tuple:
    """An item's fields as MISSION_ITEM has them, from seq on: (frame, command, autocontinue, its seven params)."""
    return frame, command, int(autocontinue), *(_number(v, f"command {command} param {n + 1}") for n, v in enumerate(params))


def _mission(items: list) -> list[tuple]:
    out = []
    for n, item in enumerate(items):
        if not isinstance(item, dict) or item.get("type") != "SimpleItem":
            kind = item.get("type") if isinstance(item, dict) else type(item).__name__
            raise PlanError(f"mission item {n}: {kind!r}; only SimpleItem (QGroundControl expands the others)",
                            mav.MAV_MISSION_UNSUPPORTED, MISSION, n)
        params, frame, command = item.get("params"), item.get("frame"), item.get("command")
        if not isinstance(params, list) or len(params) != 7 or not isinstance(frame, int) or not isinstance(command, int):
            raise PlanError(f"mission item {n}: needs an integer frame and command and seven params", mav.MAV_MISSION_ERROR,
                            MISSION, n)
        out.append(_item(frame, command, params, bool(item.get("autoContinue", True))))
    return out


def _point(value: object, size: int, what: str) -> list[float]:
    if not isinstance(value, list) or len(value) < size:
        raise PlanError(f"{what}: [latitude, longitude{', altitude' if size == 3 else ''}] expected", mission_type=FENCE)
    return [_number(v, what) for v in value[:size]]


def _fence(fence: dict) -> list[tuple]:
    out = []
    for shape in fence.get("polygons", []):
        vertices = shape.get("polygon", []) if isinstance(shape, dict) else []
        command = (mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if shape.get("inclusion", True) else
                   mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION) if isinstance(shape, dict) else 0
        for v in vertices:
            lat, lon = _point(v, 2, "fence polygon vertex")
            out.append(_item(mav.MAV_FRAME_GLOBAL, command, [len(vertices), 0, 0, 0, lat, lon, 0]))
    for shape in fence.get("circles", []):
        circle = shape.get("circle", {}) if isinstance(shape, dict) else {}
        lat, lon = _point(circle.get("center"), 2, "fence circle centre")
        command = (mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if shape.get("inclusion", True) else
                   mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
        out.append(_item(mav.MAV_FRAME_GLOBAL, command, [_number(circle.get("radius"), "fence radius"), 0, 0, 0, lat, lon, 0]))
    return out


def _rally(point: object) -> tuple:
    lat, lon, alt = _point(point, 3, "rally point")
    return _item(mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_NAV_RALLY_POINT, [0, 0, 0, 0, lat, lon, alt])


def _checked(mission_type: int, raw: list[tuple]) -> tuple[MissionItem, ...]:
    if len(raw) > MAX_ITEMS[mission_type]:
        raise PlanError(f"{LIST_NAMES[mission_type]}: {len(raw)} items, at most {MAX_ITEMS[mission_type]}",
                        mav.MAV_MISSION_NO_SPACE, mission_type)
    items = []
    for n, (frame, command, auto, *params) in enumerate(raw):
        item = item_from_degrees(n, frame, command, int(n == 0 and mission_type == MISSION), auto, *params, mission_type)
        result = item if isinstance(item, int) else validate_item(item, len(raw))
        if result != mav.MAV_MISSION_ACCEPTED:
            raise PlanError(f"{LIST_NAMES[mission_type]} item {n} (command {command}): {result_name(result)}", result,
                            mission_type, n)
        items.append(item)
    return tuple(items)
