"""Command parameters as the integers they stand for.

COMMAND_LONG carries its parameters as floats; a bay, a system id or a sample number is an
integer in them. A NaN, an infinity or a fraction stands for no integer: the command that gets
one refuses it (MAV_RESULT_DENIED, the value in its reason) instead of raising, so one bad
command cannot stop the Home-base. Shared by the bays and the lab, which take such numbers.
"""

from __future__ import annotations

import math


def whole(value: float) -> int | None:
    """The integer `value` stands for; None when it stands for none."""
    try:
        f = float(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return int(f) if math.isfinite(f) and f.is_integer() else None
