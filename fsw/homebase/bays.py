"""The Home-base's charging bays: one transition table, one machine per bay.

A bay is a steel plate with charging contacts (DESIGN 7b). A Cobot asks for one
(MAV_CMD_SS_BAY_REQUEST), lands on it, latches with its magnets and asks for its charge
(MAV_CMD_SS_CHARGE); the simulator's bay sensor (SS_BAY_SENSE) says who is latched on the plate
and whether the charge has ended at the cut-off current. What is on the plate is a fact the
commands cannot argue with:
- a Cobot that latches occupies the bay, whether it was free or assigned to another (the one
  physically there wins; the other must ask again), and gives up any other bay assigned to it;
- a Cobot that leaves frees the bay and ends its charge (undocking ends the charge), so a bay
  is never released while latched: RELEASE has no row from a latched state.
FULL may be charged again (a top-up): a Cobot latched keeps drawing on its battery (its computer,
its heater), so a full battery does not stay full. The sensor's `full` is read as a level at
every report: a top-up of a battery still at the cut-off is FULL again at the next report.

Bays are numbered 1..count, as on the wire; the power manager (power.py) numbers them from 0,
so bay n is its bay n - 1. The plates' poses are declared by whoever builds the world; this
module only stores them for the bay's status.

Pure logic, no I/O and no clock. Every command answers with a MAV_RESULT and, when refused, its
reason (a STATUSTEXT); a refusal changes nothing. Commands asking for the state the bay is in
already (a charge while charging, a stop while not charging, releasing a free bay) are accepted
and change nothing: commands are resent until answered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Sequence

from fsw.core.fsm import StateMachine
from fsw.core.keys import MAX_BAYS, MAX_COBOT_ID
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_TEMPORARILY_REJECTED, Answer, mav
from fsw.homebase.command_args import whole


class BayState(Enum):
    """A bay's state; its value is the dialect's SS_BAY_STATE."""
    FREE = mav.SS_BAY_STATE_FREE
    ASSIGNED = mav.SS_BAY_STATE_ASSIGNED  # to a Cobot not latched yet
    OCCUPIED = mav.SS_BAY_STATE_OCCUPIED  # a Cobot latched on the plate, not charging
    CHARGING = mav.SS_BAY_STATE_CHARGING
    FULL = mav.SS_BAY_STATE_FULL  # the charge ended at the cut-off, the Cobot still latched


class BayEvent(Enum):
    ASSIGN = "assign"
    RELEASE = "release"
    LATCHED = "latched"
    UNLATCHED = "unlatched"
    CHARGE = "charge"
    STOP = "stop"
    ENDED = "ended"  # the charger reports full


S, E = BayState, BayEvent
ON_PLATE = frozenset({S.OCCUPIED, S.CHARGING, S.FULL})  # a Cobot latched

TABLE: dict[tuple[BayState, BayEvent], BayState] = {
    (S.FREE, E.ASSIGN): S.ASSIGNED,
    (S.ASSIGNED, E.RELEASE): S.FREE,
    (S.FREE, E.LATCHED): S.OCCUPIED,  # it is there, asked for or not
    (S.ASSIGNED, E.LATCHED): S.OCCUPIED,
    **{(s, E.UNLATCHED): S.FREE for s in ON_PLATE},  # leaving ends any charge
    (S.OCCUPIED, E.CHARGE): S.CHARGING,
    (S.FULL, E.CHARGE): S.CHARGING,  # a top-up
    (S.CHARGING, E.STOP): S.OCCUPIED,
    (S.CHARGING, E.ENDED): S.FULL,
}


@dataclass(frozen=True)
class Pose:
    """A bay's plate: its centre (WGS-84 degrees), its top (m above the datum) and its axis
    (degrees from north), along which a landing Cobot's shell axis must lie (either way)."""
    lat: float
    lon: float
    alt: float
    heading: float


@dataclass(frozen=True)
class BayStatus:
    """One bay for its SS_BAY_STATUS: cobot is the one assigned or latched (0: none)."""
    bay: int
    state: BayState
    cobot: int
    pose: Pose


class Bay:
    """One bay's machine and who it is for."""

    def __init__(self, number: int, pose: Pose):
        self.number = number
        self.pose = pose
        self.cobot = 0  # assigned (ASSIGNED) or latched (ON_PLATE); 0 when FREE
        self.machine: StateMachine[BayState, BayEvent] = StateMachine(f"bay{number}", TABLE, S.FREE)

    @property
    def state(self) -> BayState:
        return self.machine.state

    def handle(self, event: BayEvent, cobot: int) -> bool:
        """Apply `event`, the bay then being for `cobot`; False (nothing changes) without a row."""
        if not self.machine.handle(event):
            return False
        self.cobot = 0 if self.state is S.FREE else cobot
        return True


class Bays:
    """The Home-base's bays, numbered 1..len(poses), each on the plate `poses` declares."""

    def __init__(self, poses: Sequence[Pose]):
        if not 1 <= len(poses) <= MAX_BAYS:
            raise ValueError(f"the Home-base has 1 to {MAX_BAYS} bays, got {len(poses)}")
        for n, p in enumerate(poses, 1):
            if not all(math.isfinite(v) for v in (p.lat, p.lon, p.alt, p.heading)) \
                    or not (-90.0 <= p.lat <= 90.0 and -180.0 <= p.lon <= 180.0):
                raise ValueError(f"bay {n}: {p} is no place in the world")
        self.bays = [Bay(n, pose) for n, pose in enumerate(poses, 1)]

    @property
    def count(self) -> int:
        return len(self.bays)

    # --- commands ---------------------------------------------------------------------------
    def request(self, cobot: float, bay: float) -> tuple[Answer, int]:
        """MAV_CMD_SS_BAY_REQUEST: assign bay `bay` (0: the free bay of lowest number) to `cobot`.
        The bay assigned (0 when refused); a Cobot holding a bay already gets that one."""
        who = whole(cobot)
        if who is None or not 1 <= who <= MAX_COBOT_ID:
            return Answer(RESULT_DENIED, f"Bay request denied: Cobot {cobot!r} is no system id 1..{MAX_COBOT_ID}"), 0
        n, bad = self._number(bay, lowest=0)
        if bad:
            return Answer(RESULT_DENIED, f"Bay request denied: {bad}"), 0
        held = self.of_cobot(who)
        if held is not None:
            return Answer(RESULT_ACCEPTED), held
        if n == 0:
            free = [b for b in self.bays if b.state is S.FREE]
            if not free:
                return Answer(RESULT_TEMPORARILY_REJECTED, f"Bay request denied: no free bay, all {self.count} taken"), 0
            target = free[0]
        else:
            target = self.bays[n - 1]
            if target.state is not S.FREE:
                return Answer(RESULT_TEMPORARILY_REJECTED, f"Bay request denied: bay {n} is held by Cobot "
                              f"{target.cobot} ({target.state.name.lower()})"), 0
        target.handle(E.ASSIGN, who)
        return Answer(RESULT_ACCEPTED), target.number

    def release(self, bay: float) -> Answer:
        """MAV_CMD_SS_BAY_RELEASE: end a bay's assignment; refused while a Cobot is latched on it."""
        n, bad = self._number(bay)
        if bad:
            return Answer(RESULT_DENIED, f"Bay release denied: {bad}")
        b = self.bays[n - 1]
        if b.state in ON_PLATE:
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Bay release denied: Cobot {b.cobot} is latched on bay {n}")
        b.handle(E.RELEASE, 0)  # no row from FREE: free already
        return Answer(RESULT_ACCEPTED)

    def charge(self, bay: float, on: float) -> Answer:
        """MAV_CMD_SS_CHARGE: start (1) or stop (0) charging the Cobot latched in a bay."""
        n, bad = self._number(bay)
        if bad:
            return Answer(RESULT_DENIED, f"Charge denied: {bad}")
        flag = whole(on)
        if flag not in (0, 1):
            return Answer(RESULT_DENIED, f"Charge denied: {on!r} is neither 1 (charge) nor 0 (stop)")
        b = self.bays[n - 1]
        if not flag:
            b.handle(E.STOP, b.cobot)  # a row from CHARGING only: elsewhere not charging already
            return Answer(RESULT_ACCEPTED)
        if b.state not in ON_PLATE:
            assigned = f" (assigned to Cobot {b.cobot}, not latched)" if b.state is S.ASSIGNED else ""
            return Answer(RESULT_TEMPORARILY_REJECTED, f"Charge denied: bay {n} is empty{assigned}")
        b.handle(E.CHARGE, b.cobot)  # no row from CHARGING: charging already
        return Answer(RESULT_ACCEPTED)

    # --- the bay sensor ---------------------------------------------------------------------
    def sensed(self, bay: int, cobot_latched: int, full: bool) -> list[str]:
        """Apply one SS_BAY_SENSE: who is latched on the plate (0: nobody) and whether the charge
        has ended. The changes it made, as texts for STATUSTEXT and the log."""
        if not 1 <= bay <= self.count:
            return [f"Bay sense ignored: no bay {bay}"]
        b = self.bays[bay - 1]
        changes: list[str] = []
        if b.state in ON_PLATE and b.cobot != cobot_latched:
            ended = ", its charge ended" if b.state is S.CHARGING else ""
            changes.append(f"Bay {bay}: Cobot {b.cobot} left{ended}")
            b.handle(E.UNLATCHED, 0)
        if cobot_latched and b.state not in ON_PLATE:
            if b.state is S.ASSIGNED and b.cobot != cobot_latched:
                changes.append(f"Bay {bay}: Cobot {cobot_latched} latched, the bay was Cobot {b.cobot}'s")
            else:
                changes.append(f"Bay {bay}: Cobot {cobot_latched} latched")
            for other in self.bays:
                if other is not b and other.state is S.ASSIGNED and other.cobot == cobot_latched:
                    other.handle(E.RELEASE, 0)
                    changes.append(f"Bay {other.number}: released, Cobot {cobot_latched} is on bay {bay}")
            b.handle(E.LATCHED, cobot_latched)
        if full and b.state is S.CHARGING:
            b.handle(E.ENDED, b.cobot)
            changes.append(f"Bay {bay}: Cobot {b.cobot} charged full")
        return changes

    # --- queries ----------------------------------------------------------------------------
    def free_count(self) -> int:
        return sum(b.state is S.FREE for b in self.bays)

    def of_cobot(self, cobot: int) -> int | None:
        """The bay assigned to `cobot` or with it latched; None when it holds none."""
        return next((b.number for b in self.bays if cobot and b.cobot == cobot), None)

    def wants_charge(self, bay: int) -> bool:
        """Whether the bay's charger should get power (ask the power manager for its bay - 1)."""
        return self._bay(bay).state is S.CHARGING

    def status(self, bay: int) -> BayStatus:
        b = self._bay(bay)
        return BayStatus(b.number, b.state, b.cobot, b.pose)

    def _bay(self, bay: int) -> Bay:
        if not 1 <= bay <= self.count:
            raise ValueError(f"no bay {bay}: the Home-base has bays 1 to {self.count}")
        return self.bays[bay - 1]

    def _number(self, value: float, lowest: int = 1) -> tuple[int, str]:
        """A command's bay number, or why it is none."""
        n = whole(value)
        if n is None:
            return 0, f"bay {value!r} is no bay number"
        if not lowest <= n <= self.count:
            return 0, f"no bay {n}, the Home-base has bays 1 to {self.count}"
        return n, ""
