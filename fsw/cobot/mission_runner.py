"""Mission execution logic (PX4 navigator mission): the active item, its target, and progress.

The runner walks the stored items: DO_ items take effect at once (DO_CHANGE_SPEED sets the
cruise speed, DO_JUMP jumps back a counted number of times, the others are stored commands with
nothing to do here) and count as reached; a NAV_ item is the target until the navigator says it
is complete. NAV_RETURN_TO_LAUNCH ends the mission: the vehicle continues in RTL mode (as PX4
does). Items with global frames are placed in the local NED frame around home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

from fsw.core.geo import GeoOrigin
from fsw.core.mavlink import mav
from fsw.cobot.mission import MissionItem
from fsw.cobot.topics import Home

NAN = float("nan")

NAV_COMMANDS = frozenset({
    mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_LOITER_UNLIM,
})
INT_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
RELATIVE_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
GLOBAL_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT}) | RELATIVE_FRAMES


@dataclass(frozen=True)
class Target:
    """Where a NAV_ item goes, in local NED (NaN: keep the current value on that axis)."""
    seq: int
    command: int
    pos: tuple[float, float, float]
    hold_s: float  # time to stay once reached (waypoint hold, loiter time); inf: forever
    acceptance_m: float  # horizontal acceptance radius, 0: NAV_ACC_RAD
    yaw: float  # rad, NaN: heading toward the target


def item_target(item, home: Home) -> Target:
    """The local target of a NAV_ item (PX4: lat/lon 0 on takeoff and land mean 'here')."""
    cmd = item.command
    x, y, z = item.x, item.y, item.z
    pos = (NAN, NAN, NAN)
    if item.frame in GLOBAL_FRAMES and cmd != mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        scale = 1e-7 if item.frame in INT_FRAMES else 1.0
        lat, lon = x * scale, y * scale
        alt = z + home.alt if item.frame in RELATIVE_FRAMES else z
        origin = GeoOrigin(home.lat, home.lon, home.alt)
        north, east, up = origin.to_local(lat, lon, alt)
        here = lat == 0 and lon == 0 and cmd in (mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LAND)
        pos = (NAN if here else home.pos[0] + north, NAN if here else home.pos[1] + east,
               NAN if cmd == mav.MAV_CMD_NAV_LAND else home.pos[2] - up)
    hold = 0.0
    if cmd == mav.MAV_CMD_NAV_WAYPOINT or cmd == mav.MAV_CMD_NAV_LOITER_TIME:
        hold = max(item.param1, 0.0) if math.isfinite(item.param1) else 0.0
    elif cmd == mav.MAV_CMD_NAV_LOITER_UNLIM:
        hold = math.inf
    acceptance = item.param2 if cmd == mav.MAV_CMD_NAV_WAYPOINT and math.isfinite(item.param2) and item.param2 > 0 else 0.0
    yaw = math.radians(item.param4) if cmd in (mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_TAKEOFF) and math.isfinite(item.param4) else NAN
    return Target(item.seq, cmd, pos, hold, acceptance, yaw)


def mission_problem(items: list, home: Home | None, first_wp_max_m: float) -> str:
    """Why a mission cannot be flown (PX4 feasibility checks), or '' when it can."""
    if not items:
        return "no mission"
    if home is None:
        return "no home position"
    if first_wp_max_m > 0:
        for item in items:
            if item.command in NAV_COMMANDS and item.command != mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                x, y, _ = item_target(item, home).pos
                if not math.isnan(x) and math.dist((x, y), home.pos[:2]) > first_wp_max_m:
                    return f"first waypoint too far from home ({math.dist((x, y), home.pos[:2]):.0f} m)"
                break
    return ""


class MissionRunner:
    def __init__(self) -> None:
        self.items: list = []
        self.current = 0
        self.speed: float | None = None  # DO_CHANGE_SPEED, m/s
        self.finished = False
        self.reached: list[int] = []  # seqs completed since the last drain
        self._jumps: dict[int, int] = {}

    def load(self, items: Iterable[MissionItem], current: int = 0) -> None:
        self.items = list(items)
        self.speed = None
        self._jumps = {}
        self.set_current(current)

    def set_current(self, seq: int) -> None:
        self.current = min(max(seq, 0), len(self.items))
        self.finished = self.current >= len(self.items)

    def drain_reached(self) -> list[int]:
        out, self.reached = self.reached, []
        return out

    def active(self, home: Home) -> Target | None:
        """The NAV_ item to fly now, after applying the DO_ items before it; None when finished."""
        if self.finished:
            return None
        for _ in range(4 * len(self.items) + 4):  # bound DO_JUMP loops without a NAV_ item
            if self.current >= len(self.items):
                self.finished = True
                return None
            item = self.items[self.current]
            if item.command in NAV_COMMANDS:
                return item_target(item, home)
            self._do(item)
        self.finished = True  # a jump loop with nothing to fly
        return None

    def complete(self) -> None:
        """The active NAV_ item is done: report it and move on."""
        self.reached.append(self.current)
        self.current += 1
        self.finished = self.current >= len(self.items)

    def hand_over(self) -> None:
        """A NAV_RETURN_TO_LAUNCH item ends the mission in RTL mode; PX4 reports no reached for it."""
        self.finished = True

    def _do(self, item) -> None:
        if item.command == mav.MAV_CMD_DO_JUMP:
            target, repeat = int(item.param1), int(item.param2)
            done = self._jumps.get(item.seq, 0)
            if 0 <= target < len(self.items) and (repeat < 0 or done < repeat):
                self._jumps[item.seq] = done + 1
                self.reached.append(item.seq)
                self.current = target
                return
        elif item.command == mav.MAV_CMD_DO_CHANGE_SPEED and math.isfinite(item.param2) and item.param2 > 0:
            self.speed = item.param2
        self.reached.append(item.seq)
        self.current += 1
