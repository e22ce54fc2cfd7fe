"""Li-ion battery pack: open-circuit voltage from state of charge, internal resistance, and a
discharge that integrates the power actually drawn."""

from __future__ import annotations

import math
from typing import Final

# Open-circuit voltage of one Li-ion cell against state of charge (typical NMC 18650 curve).
_SOC: Final[tuple[float, ...]] = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
_OCV: Final[tuple[float, ...]] = (3.00, 3.30, 3.45, 3.55, 3.62, 3.68, 3.74, 3.80, 3.87, 3.95, 4.05, 4.18)


def cell_ocv(soc: float) -> float:
    s = min(max(soc, 0.0), 1.0)
    i = 1
    while i < len(_SOC) - 1 and _SOC[i] <= s:
        i += 1
    s0, s1 = _SOC[i - 1], _SOC[i]
    v0, v1 = _OCV[i - 1], _OCV[i]
    return v0 + (v1 - v0) * (s - s0) / (s1 - s0)


class Battery:
    """A pack of `cells` in series. Energy = capacity x nominal voltage (2.2 Ah x 3 x 3.7 V = 87.9 kJ)."""

    def __init__(self, cells: int, capacity_mah: float, r_internal: float, soc: float = 1.0):
        self.cells = cells
        self.capacity_c = capacity_mah * 3.6  # coulombs
        self.r = r_internal
        self.soc = min(max(soc, 0.0), 1.0)
        self.current = 0.0

    @property
    def open_circuit_voltage(self) -> float:
        return self.cells * cell_ocv(self.soc)

    @property
    def voltage(self) -> float:
        """Terminal voltage under the present load (0 once the protection circuit cut an empty pack)."""
        if self.empty:
            return 0.0
        return max(0.0, self.open_circuit_voltage - self.current * self.r)

    @property
    def empty(self) -> bool:
        return self.soc <= 0.0

    def draw(self, power_w: float, dt: float) -> None:
        """Deliver `power_w` for `dt` seconds: I solves V_oc - I R = P / I."""
        voc = self.open_circuit_voltage
        if power_w <= 0.0 or self.empty:
            self.current = 0.0
            return
        disc = voc * voc - 4 * self.r * power_w
        if disc <= 0.0:  # the pack cannot deliver that power: it sags to half its OCV
            self.current = voc / (2 * self.r) if self.r > 0 else power_w / voc
        else:
            self.current = (voc - math.sqrt(disc)) / (2 * self.r) if self.r > 0 else power_w / voc
        self.soc = max(0.0, self.soc - self.current * dt / self.capacity_c)
