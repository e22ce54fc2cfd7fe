"""Failure detector (PX4 src/modules/commander/failure_detector): attitude and motor failures.

Attitude: roll or pitch beyond FD_FAIL_R / FD_FAIL_P (0: off) for FD_FAIL_R_TTRI / FD_FAIL_P_TTRI.
Motors (FD_ACT_EN): each ESC reports what it delivers (its telemetry); an ESC that delivers
less than half of its command for FD_ACT_MOT_TOUT while commanded above a minimum has failed.
Both are latched until disarm, as PX4 latches them.
"""

from __future__ import annotations

import math

from fsw.core.params import ParamSpec, ParamStore, fparam, iparam
from fsw.core.rotation import Quat, q_to_euler

MIN_COMMAND = 0.02  # below this output an ESC's telemetry says nothing useful
UNDER_DELIVERY = 0.5


class FailureDetector:
    def __init__(self, params: ParamStore):
        self.p = params
        self.reset()

    @property
    def motor_failed(self) -> bool:
        return bool(self.failed_motors)

    def reset(self) -> None:
        self.attitude_failed = False
        self.failed_motors: set[int] = set()
        self._roll_since: int | None = None
        self._pitch_since: int | None = None
        self._motor_since: dict[int, int] = {}

    def update(self, now: int, q: Quat, commanded: list[float], delivered: list[float]) -> None:
        """One armed step: the attitude estimate, the outputs commanded and what the ESCs delivered."""
        p = self.p
        roll, pitch, _ = q_to_euler(q)
        self._roll_since = _since(self._roll_since, now, 0 < p["FD_FAIL_R"] and abs(roll) > math.radians(p["FD_FAIL_R"]))
        self._pitch_since = _since(self._pitch_since, now, 0 < p["FD_FAIL_P"] and abs(pitch) > math.radians(p["FD_FAIL_P"]))
        if (self._roll_since is not None and now - self._roll_since >= p["FD_FAIL_R_TTRI"] * 1e6
                or self._pitch_since is not None and now - self._pitch_since >= p["FD_FAIL_P_TTRI"] * 1e6):
            self.attitude_failed = True
        if not p["FD_ACT_EN"]:
            return
        for i, (cmd, out) in enumerate(zip(commanded, delivered)):
            bad = cmd > MIN_COMMAND and out < UNDER_DELIVERY * cmd
            since = _since(self._motor_since.get(i), now, bad)
            if since is None:
                self._motor_since.pop(i, None)
                continue
            self._motor_since[i] = since
            if now - since >= p["FD_ACT_MOT_TOUT"] * 1e3:
                self.failed_motors.add(i)


def _since(since: int | None, now: int, condition: bool) -> int | None:
    """When a condition that holds now started holding, or None when it does not hold."""
    if not condition:
        return None
    return now if since is None else since


PARAMS: list[ParamSpec] = [
    iparam("FD_FAIL_R", 60, 0, 180, "deg", "Roll angle beyond which the attitude has failed (0: off)"),
    iparam("FD_FAIL_P", 60, 0, 180, "deg", "Pitch angle beyond which the attitude has failed (0: off)"),
    fparam("FD_FAIL_R_TTRI", 0.3, 0.02, 5.0, "s", "Time the roll limit must be exceeded"),
    fparam("FD_FAIL_P_TTRI", 0.3, 0.02, 5.0, "s", "Time the pitch limit must be exceeded"),
    iparam("FD_ACT_EN", 1, 0, 1, "", "Detect motor failures from the ESC telemetry"),
    iparam("FD_ACT_MOT_TOUT", 100, 10, 10000, "ms", "Time an ESC must under-deliver before a motor failure"),
]
