"""The docking state machine: two transition tables, one per role, and their time-outs and retries.

The report's experiment: one Cobot lies on the ground inverted, docking face up; the other flies
above it, descends, and the funnels and magnets pull the two together; a lift test checks the
dock (lift, and the partner comes along). Undocking powers the magnets and the two separate.

The ACTIVE Cobot (the one that flies onto its partner): approach above the partner (its position
from its own telemetry over the mesh), align over it, descend, contact, latch (the magnets seat
it in the funnels), verify with the lift test, docked. The BASE Cobot (the one on the ground):
turn over with its own rotors (Betaflight's turtle mode is the nearest anchor), wait face up,
contact, latch, verify (it is lifted along), docked. Undocking is the same for both: release
(magnets powered), separate, released; the base then rights itself.

A failed contact, latch or lift test retries from the alignment (the base waits again) while
retries remain (SS_DOCK_RETRIES), then gives up; every state has a time-out, and every
retry and abort is a STATUSTEXT with its reason. The tables say what may happen; the module that
flies the manoeuvre (and the sensing that raises the events) drives them.
"""

from __future__ import annotations

from enum import Enum
from typing import Callable

from fsw.core.fsm import StateMachine
from fsw.core.params import ParamSpec, iparam


class DockRole(Enum):
    ACTIVE = "active"  # flies onto the partner
    BASE = "base"  # lies on the ground, face up


class DockState(Enum):
    IDLE = "idle"
    APPROACH = "approach"  # active: fly to the point above the partner
    ALIGN = "align"  # active: hold above it, heading and position matched
    DESCEND = "descend"  # active: down onto it
    TURN_OVER = "turn over"  # base: flip onto its back with its rotors
    WAIT_PARTNER = "wait partner"  # base: face up, waiting for the contact
    LATCH = "latch"  # both: in contact, the magnets seating the faces
    VERIFY = "verify"  # both: the lift test
    DOCKED = "docked"
    RELEASE = "release"  # both: magnets powered
    SEPARATE = "separate"  # both: moving apart beyond the magnets' reach
    RIGHT = "right"  # base: turn back onto its rotors


class DockEvent(Enum):
    DOCK = "dock"
    AT_POINT = "at point"
    ALIGNED = "aligned"
    TURNED = "turned over"
    CONTACT = "contact"
    SEATED = "seated"
    LIFTED = "lifted"
    UNDOCK = "undock"
    RELEASED = "released"
    SEPARATED = "separated"
    RIGHTED = "righted"
    PULLED_APART = "pulled apart"
    RETRY = "retry"
    GIVE_UP = "give up"
    ABORT = "abort"


S, E = DockState, DockEvent
_ACTIVE_TRYING = (S.APPROACH, S.ALIGN, S.DESCEND, S.LATCH, S.VERIFY)
_BASE_TRYING = (S.TURN_OVER, S.WAIT_PARTNER, S.LATCH, S.VERIFY)

ACTIVE_TABLE: dict[tuple[DockState, DockEvent], DockState] = {
    (S.IDLE, E.DOCK): S.APPROACH,
    (S.APPROACH, E.AT_POINT): S.ALIGN,
    (S.ALIGN, E.ALIGNED): S.DESCEND,
    (S.DESCEND, E.CONTACT): S.LATCH,
    (S.LATCH, E.SEATED): S.VERIFY,
    (S.VERIFY, E.LIFTED): S.DOCKED,
    (S.DESCEND, E.RETRY): S.ALIGN,
    (S.LATCH, E.RETRY): S.ALIGN,
    (S.VERIFY, E.RETRY): S.ALIGN,
    **{(s, E.GIVE_UP): S.IDLE for s in _ACTIVE_TRYING},
    **{(s, E.ABORT): S.IDLE for s in _ACTIVE_TRYING},
    (S.DOCKED, E.UNDOCK): S.RELEASE,
    (S.RELEASE, E.RELEASED): S.SEPARATE,
    (S.RELEASE, E.GIVE_UP): S.DOCKED,  # the magnets did not let go: still docked
    (S.SEPARATE, E.SEPARATED): S.IDLE,
    (S.SEPARATE, E.GIVE_UP): S.IDLE,  # apart, though not as far as asked
    (S.DOCKED, E.PULLED_APART): S.IDLE,
}

BASE_TABLE: dict[tuple[DockState, DockEvent], DockState] = {
    (S.IDLE, E.DOCK): S.TURN_OVER,
    (S.TURN_OVER, E.TURNED): S.WAIT_PARTNER,
    (S.WAIT_PARTNER, E.CONTACT): S.LATCH,
    (S.LATCH, E.SEATED): S.VERIFY,
    (S.VERIFY, E.LIFTED): S.DOCKED,
    (S.LATCH, E.RETRY): S.WAIT_PARTNER,
    (S.VERIFY, E.RETRY): S.WAIT_PARTNER,
    **{(s, E.GIVE_UP): S.RIGHT for s in _BASE_TRYING},
    **{(s, E.ABORT): S.RIGHT for s in _BASE_TRYING},
    (S.DOCKED, E.UNDOCK): S.RELEASE,
    (S.RELEASE, E.RELEASED): S.SEPARATE,
    (S.RELEASE, E.GIVE_UP): S.DOCKED,
    (S.SEPARATE, E.SEPARATED): S.RIGHT,
    (S.SEPARATE, E.GIVE_UP): S.RIGHT,
    (S.DOCKED, E.PULLED_APART): S.RIGHT,
    (S.RIGHT, E.RIGHTED): S.IDLE,
    (S.RIGHT, E.GIVE_UP): S.IDLE,  # still on its back: the STATUSTEXT says so
}

# Simulated seconds a state may last before it fails (a failure retries or gives up).
TIMEOUT_S: dict[DockState, float] = {
    S.APPROACH: 60.0, S.ALIGN: 30.0, S.DESCEND: 20.0, S.TURN_OVER: 15.0, S.WAIT_PARTNER: 180.0, S.LATCH: 3.0,
    S.VERIFY: 8.0, S.RELEASE: 3.0, S.SEPARATE: 15.0, S.RIGHT: 15.0,
}
# The base follows its partner's attempts (it retries when the partner does, and gives up when the
# partner tells it): its own time-outs in contact are only a backstop for a partner that vanished.
BASE_TIMEOUT_S: dict[DockState, float] = {**TIMEOUT_S, S.LATCH: 20.0, S.VERIFY: 30.0}
# The states whose failure is worth another attempt from the alignment.
RETRIED = frozenset({S.DESCEND, S.LATCH, S.VERIFY})

PARAMS: list[ParamSpec] = [
    iparam("SS_DOCK_RETRIES", 2, 0, 10, "", "Docking: attempts after a failed contact, latch or lift test"),
]

SEV_WARNING = 4
SEV_INFO = 6


class Docking:
    """One Cobot's docking machine: its role, partner, state, attempts left and why it stopped."""

    def __init__(self, retries: int, statustext: Callable[[int, str], None]):
        self.retries = retries
        self.statustext = statustext
        self.role = DockRole.ACTIVE
        self.partner = 0
        self.machine: StateMachine[DockState, DockEvent] = StateMachine("docking", ACTIVE_TABLE, S.IDLE)
        self.entered_at = 0
        self.retries_left = retries
        self.reason = ""  # why the last attempt or dock ended ('' while none did)

    @property
    def state(self) -> DockState:
        return self.machine.state

    def start(self, role: DockRole, partner: int, now: int) -> str:
        """Begin docking with `partner`: '' when started, otherwise why not."""
        if self.state is not S.IDLE:
            return f"already {self.state.value}"
        self.role, self.partner = role, partner
        self.machine = StateMachine("docking", ACTIVE_TABLE if role is DockRole.ACTIVE else BASE_TABLE, S.IDLE)
        self.retries_left = self.retries
        self.reason = ""
        self.handle(E.DOCK, now)
        return ""

    def handle(self, event: DockEvent, now: int) -> bool:
        """Apply an event; False (nothing changes) when the table has no row for it here."""
        before = self.state
        if not self.machine.handle(event):
            return False
        if self.state is not before:
            self.entered_at = now
        return True

    def undock(self, now: int) -> str:
        if self.state is not S.DOCKED:
            return f"not docked ({self.state.value})"
        self.handle(E.UNDOCK, now)
        return ""

    def abort(self, why: str, now: int) -> bool:
        if not self.handle(E.ABORT, now):
            return False
        self.reason = why
        self.statustext(SEV_WARNING, f"Docking aborted: {why}")
        return True

    def pulled_apart(self, now: int) -> bool:
        """The dock opened under a load beyond its magnets' hold."""
        if not self.handle(E.PULLED_APART, now):
            return False
        self.reason = "pulled apart"
        self.statustext(SEV_WARNING, f"Dock with {self.partner} lost: pulled apart")
        return True

    def fail(self, why: str, now: int) -> None:
        """The state failed (`why`): try again from the alignment while attempts remain."""
        state = self.state
        if state in RETRIED and self.retries_left > 0:
            self.retries_left -= 1
            attempt = self.retries - self.retries_left
            self.statustext(SEV_WARNING, f"Docking: {why}, retrying ({attempt} of {self.retries})")
            self.handle(E.RETRY, now)
            return
        if self.handle(E.GIVE_UP, now):
            self.reason = why
            if state is S.RELEASE:
                self.statustext(SEV_WARNING, f"Undocking failed: {why}, still docked")
            elif state in (S.SEPARATE, S.RIGHT):
                self.statustext(SEV_WARNING, f"Undocking: {why}")
            else:
                self.statustext(SEV_WARNING, f"Docking aborted: {why}")

    def tick(self, now: int) -> None:
        """Fail a state that has lasted beyond its time-out."""
        limit = (TIMEOUT_S if self.role is DockRole.ACTIVE else BASE_TIMEOUT_S).get(self.state)
        if limit is not None and now - self.entered_at > limit * 1e6:
            self.fail(f"{self.state.value} timed out after {limit:g} s", now)
