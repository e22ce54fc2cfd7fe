"""A manoeuvre's moving setpoint: toward a point at SS_DOCK_XY_V at most, with that velocity as
feed-forward. A step the size of the approach would overshoot by a metre on Titan's gentle
position gains, a tenth of a metre at a docking face; the docking module (onto a partner) and
the bay module (onto a bay's plate) both fly by it.
"""

from __future__ import annotations

import math

from fsw.core.params import ParamStore
from fsw.cobot.topics import PositionSetpoint


class Approach:
    def __init__(self, params: ParamStore):
        self.p = params
        self.carrot: tuple[float, float, float] | None = None  # None: starts from where the vehicle is

    def reset(self) -> None:
        self.carrot = None

    def toward(self, start: tuple[float, float, float], xy: tuple[float, float], z: float, yaw: float, dt: float,
               descent: float = 0.0) -> PositionSetpoint:
        """The next setpoint toward (xy, z) from the last one (or `start`, the vehicle's position);
        with `descent` (m/s) the vertical follows z at once, that speed its feed-forward."""
        carrot = self.carrot if self.carrot is not None else start
        step = self.p["SS_DOCK_XY_V"] * dt
        dx, dy, dz = xy[0] - carrot[0], xy[1] - carrot[1], z - carrot[2]
        far = math.hypot(dx, dy)
        k = min(1.0, step / far) if far > 0.0 else 1.0
        down = max(-step, min(dz, step)) if descent == 0.0 else dz
        self.carrot = (carrot[0] + k * dx, carrot[1] + k * dy, carrot[2] + down)
        v = self.p["SS_DOCK_XY_V"] if k < 1.0 else 0.0
        vel = (v * dx / far if far > 0.0 else 0.0, v * dy / far if far > 0.0 else 0.0, descent)
        return PositionSetpoint(self.carrot, vel, yaw)


def angle(a: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def face_heading(yaw: float, heading: float) -> float:
    """The heading to land on a face along `heading`, or the reverse of it, whichever is nearer
    the vehicle's `yaw`: the faces are symmetric end for end."""
    return heading if abs(angle(yaw - heading)) <= math.pi / 2 else angle(heading + math.pi)
