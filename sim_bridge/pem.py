"""The docking magnets: permanent electromagnets (PEMs) on a Cobot's docking face, and the dock
they make with a partner's steel plates.

The report ("Docking mechanism"): 12 PEMs at two diametrically opposite extremities of each
Cobot, about 10 g each, holding 15 N on a 2 mm steel plate when unpowered and about 0 N when
powered; no power holds a dock, power releases it. Mechanical funnels compensate misalignment
while docking and carry the shear between the two while rolling.

The force law: a permanent magnet's pull on a plate falls steeply with the air gap g. Here
F(g) = F_hold (g0 / (g0 + g))^2 with g0 = 3 mm, beyond CAPTURE_RANGE nothing: 12 magnets pull
about 9.6 N at 1 cm and 1.5 N (a Cobot's weight on Titan) at 3 cm, so capture happens within a
few centimetres, as the report's hand-flown docking needed. A latched dock is a joint whose
strength is the hold of the magnets engaged: a normal pull beyond it, or a shear beyond what the
funnels carry, separates the pair. The funnels' cones catch an offset up to `lateral_tol_m` and
turn the magnets' pull into a centring force until the pins seat (`seat_tol_m`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

PEM_COUNT = 12  # six at each of the face's two opposite extremities: their pulls' resultant acts at its centre
CAPTURE_RANGE_M = 0.1  # beyond this the pull is below 0.1 % of the hold: none is applied


@dataclass(frozen=True)
class PemSpec:
    hold_n: float = 15.0  # one PEM, unpowered, on 2 mm of steel (report)
    powered_n: float = 0.0  # one PEM, powered (report: about 0 N)
    gap0_m: float = 0.003  # the gap at which the pull has fallen to a quarter
    latch_gap_m: float = 0.002  # seated in the funnels: the dock is a joint from here
    lateral_tol_m: float = 0.08  # the funnels' lateral capture (declared: the report gives none)
    seat_tol_m: float = 0.005  # the funnels' pins in their sockets: seated
    angle_tol_rad: float = math.radians(10.0)  # the funnels' angular capture
    shear_n: float = 60.0  # the shear the funnels carry before they ride out (declared)
    # drawn by one powered PEM (declared, as a small 12 V holding magnet draws; the report budgets
    # 0.1 W on average because the magnets are powered only for the seconds an undock takes)
    powered_w: float = 1.5
    mass_kg: float = 0.010  # one PEM (report)


def pull(gap_m: float, powered: bool, spec: PemSpec) -> float:
    """The normal force of one PEM on its plate across `gap_m` of air (N, toward the plate)."""
    if gap_m >= CAPTURE_RANGE_M:
        return 0.0
    hold = spec.powered_n if powered else spec.hold_n
    g = max(gap_m, 0.0)
    return hold * (spec.gap0_m / (spec.gap0_m + g)) ** 2


def seated(lateral_m: float, angle_rad: float, gap_m: float, spec: PemSpec) -> bool:
    """Whether the funnels have guided the faces home: closed, centred and square."""
    return gap_m <= spec.latch_gap_m and lateral_m <= spec.seat_tol_m and abs(angle_rad) <= spec.angle_tol_rad


def funnel_guides(lateral_m: float, spec: PemSpec) -> bool:
    """Whether an offset is one the funnels' cones catch and centre."""
    return spec.seat_tol_m < lateral_m <= spec.lateral_tol_m


@dataclass
class Dock:
    """A latched dock between two faces: which PEMs are powered, and whether it holds a load."""
    spec: PemSpec
    powered: list[bool]

    @property
    def engaged(self) -> int:
        """Magnets holding now (unpowered)."""
        return sum(1 for p in self.powered if not p)

    def strength_n(self) -> float:
        """The normal pull the dock holds: the sum of its magnets' holds at contact."""
        s = self.spec
        return sum(s.powered_n if p else s.hold_n for p in self.powered)

    def separates(self, normal_pull_n: float, shear_n: float) -> bool:
        """A pull beyond the magnets' hold, or a shear beyond the funnels', opens the joint. With
        every magnet powered, nothing holds it (a pull of 0 N opens it)."""
        strength = self.strength_n()
        return normal_pull_n > strength or (normal_pull_n >= 0.0 and strength <= 0.0) or shear_n > self.spec.shear_n

    def power_w(self) -> float:
        return self.spec.powered_w * (len(self.powered) - self.engaged)
