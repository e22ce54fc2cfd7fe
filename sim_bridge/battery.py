"""Li-ion battery pack: open-circuit voltage from state of charge, internal resistance, a
discharge that integrates the power actually drawn, and a constant-current, constant-voltage
charge from what a charger is granted.

The charge is the usual CC/CV: the charger's current (`ChargeLimits.cc_a`) until the terminal
voltage reaches the pack's full-charge voltage, then that voltage held while the current tapers,
until it falls below the cut-off. The model has no polarisation, so the voltage held is the
pack's rest voltage at full charge (4.18 V a cell here; a real charger's 4.20 V is that plus
what polarisation takes), and the current then tapers as I = (V_full - V_oc) / R. Every step's
books: what the charger took = the chemical energy stored (V_oc I dt) + the pack's I^2 R heat +
the charger's own loss (its efficiency)."""

from __future__ import annotations

import math
from dataclasses import dataclass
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


@dataclass(frozen=True)
class ChargeLimits:
    """A charger's: its current in the constant-current phase, the cut-off current that ends the
    charge, the cell voltage it holds, and its efficiency (input power to power into the pack)."""
    cc_a: float
    cutoff_a: float
    full_cell_v: float
    efficiency: float


@dataclass(frozen=True)
class ChargeStep:
    """One step of a charge: amperes into the pack; W taken from the charger's supply; J stored,
    J of heat in the pack (I^2 R) and J lost in the charger; whether the charge has ended."""
    current: float
    input_w: float
    stored_j: float
    pack_heat_j: float
    charger_loss_j: float
    full: bool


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

    def _cv_current(self, voc: float, limits: ChargeLimits) -> float:
        v_full = self.cells * limits.full_cell_v
        return (v_full - voc) / self.r if self.r > 0 else (limits.cc_a if voc < v_full else 0.0)

    def charge_need_w(self, limits: ChargeLimits) -> float:
        """What the charger would take now with no limit on its power: the CC or CV current's."""
        voc = self.open_circuit_voltage
        i_cv = self._cv_current(voc, limits)
        if i_cv < limits.cutoff_a:
            return 0.0
        i = min(limits.cc_a, i_cv)
        return (voc + i * self.r) * i / limits.efficiency

    def charge(self, available_w: float, dt: float, limits: ChargeLimits) -> ChargeStep:
        """Charge for `dt` s on what the charger may take (`available_w`, from the Home-base's
        grant): the least of the CC current, the CV current and what that power drives."""
        voc = self.open_circuit_voltage
        i_cv = self._cv_current(voc, limits)
        into_pack = max(0.0, available_w) * limits.efficiency  # W at the pack's terminals: (V_oc + I R) I
        i_power = (math.sqrt(voc * voc + 4 * self.r * into_pack) - voc) / (2 * self.r) if self.r > 0 else into_pack / voc
        full = i_cv < limits.cutoff_a
        i = 0.0 if full else max(0.0, min(limits.cc_a, i_cv, i_power))
        self.current = -i  # charging: negative, as BATTERY_STATUS reports it
        self.soc = min(1.0, self.soc + i * dt / self.capacity_c)
        terminal_w = (voc + i * self.r) * i
        input_w = terminal_w / limits.efficiency
        return ChargeStep(i, input_w, voc * i * dt, i * i * self.r * dt, (input_w - terminal_w) * dt, full)
