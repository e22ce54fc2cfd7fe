"""The Home-base's power: the MSRG supply, the fixed loads, the auxiliary battery, and the power
manager that shares what is left between the sample lab and the charging bays.

A pure model: no I/O and no clock. `step(t_s, dt_s)` covers the interval from run time `t_s`
(seconds since the run's start, when the MSRG is SS_HB_MSN_YEAR years old) for `dt_s` seconds
and books where every joule went.

Supply. The report gives 369 W at the beginning of life and about 303 W after 17 years. Both
causes of the fall are first order in what is left: the Pu-238 decays (half-life 87.7 years,
0.79 %/yr) and the converters age; so the model is one exponential, P = P0 exp(-k years), and
the report's two points fix k = ln(369/303) / 17 = 1.16 %/yr. A straight line through the same
points differs by under 2 W within the 17 years but reaches zero at 95 years, which no
radioisotope source does. Over a step the supply is its value at the step's start (it falls by
about 4e-7 W a second).

Battery. Its energy is its mass times a specific energy (150 Wh/kg by default, Li-ion at pack
level: 1.71 kWh for the report's 11.4 kg); each way through it loses SS_HB_BAT_EFF, and its power
either way is limited to SS_HB_BAT_CRATE times its capacity per hour (855 W by default).

Priority, each step:
1. the fixed loads (computer, communication): always on;
2. lab runs in queue order, each whole or not at all: an instrument needs its full power. The
   queue is strict FIFO (a run behind a waiting one waits too) so a stream of short PIXL runs
   cannot starve a chromatograph run. A run, once started, keeps its power to its end: it starts
   only if the supply and the battery can carry it and every running run to their ends, the
   supply taken at the end of the longest (the lowest it will be);
3. the battery up to its floor: the reserve (SS_HB_BAT_RSV) kept for the lab, or full while a
   lab run waits, so the lab gets its energy back before the Cobots get theirs;
4. the charging bays in request order, each up to its ask (a partial grant is fine: CC/CV takes
   what it gets), from the supply left and the battery above its floor and above what the
   running lab runs still need;
5. the battery up to full;
6. the rest shunted (an MSRG cannot be turned down: its power is dumped as heat).
Lab before the bays: a Cobot at a bay can wait, a run cannot run on part of its power, and the
samples are what the mission is for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from fsw.core.params import ParamSpec, ParamStore, fparam

SECONDS_PER_YEAR = 365.25 * 86_400.0  # a Julian year
J_PER_WH = 3600.0
REPORT_BOL_W = 369.0  # the report's MSRG: 6 modules at the beginning of life
REPORT_YEARS = 17.0
REPORT_LATE_W = 303.0  # ... and after REPORT_YEARS
FIT_DECAY = math.log(REPORT_BOL_W / REPORT_LATE_W) / REPORT_YEARS  # 1/yr, the exponential through both

PARAMS: list[ParamSpec] = [
    fparam("SS_HB_MSN_YEAR", 0.0, 0.0, 50.0, "yr", "Home-base: the MSRG's age at the run's start, years since its beginning of life"),
    fparam("SS_HB_MSRG_BOL", REPORT_BOL_W, 0.0, 5000.0, "W", "Home-base: the MSRG's electrical power at the beginning of life"),
    fparam("SS_HB_MSRG_DEC", FIT_DECAY, 0.0, 0.2, "1/yr", "Home-base: the MSRG's decay rate, P = BOL exp(-rate years); the default fits 303 W at 17 years"),
    fparam("SS_HB_P_COMP", 10.0, 0.0, 500.0, "W", "Home-base: the computer's power, always on"),
    fparam("SS_HB_P_COMM", 5.0, 0.0, 500.0, "W", "Home-base: the communication system's power, always on"),
    fparam("SS_HB_P_PIXL", 25.0, 0.0, 1000.0, "W", "Home-base lab: PIXL's power while it runs"),
    fparam("SS_HB_P_GC", 170.0, 0.0, 1000.0, "W", "Home-base lab: the chromatograph's power while it runs"),
    fparam("SS_HB_BAT_MASS", 11.4, 0.1, 200.0, "kg", "Home-base: the auxiliary battery's mass"),
    fparam("SS_HB_BAT_SPEC", 150.0, 10.0, 500.0, "Wh/kg", "Home-base: the auxiliary battery's specific energy (Li-ion pack)"),
    fparam("SS_HB_BAT_EFF", 0.95, 0.5, 1.0, "", "Home-base: the auxiliary battery's efficiency each way (charge, discharge)"),
    fparam("SS_HB_BAT_CRATE", 0.5, 0.01, 10.0, "1/h", "Home-base: the auxiliary battery's power limit either way, capacities per hour"),
    fparam("SS_HB_BAT_RSV", 0.2, 0.0, 1.0, "", "Home-base: state of charge kept for the lab (the bays never draw below it)"),
]


def msrg_w(bol_w: float, decay_per_yr: float, years: float) -> float:
    """The MSRG's electrical power `years` after its beginning of life (the module's fit)."""
    return bol_w * math.exp(-decay_per_yr * years)


@dataclass
class EnergyBooks:
    """Energy on the Home-base's bus, J: battery_in/out at the bus, battery_loss inside the battery."""

    supply_j: float = 0.0
    loads_j: float = 0.0
    lab_j: float = 0.0
    charging_j: float = 0.0
    battery_in_j: float = 0.0
    battery_out_j: float = 0.0
    shunted_j: float = 0.0
    battery_loss_j: float = 0.0

    def imbalance_j(self) -> float:
        """The supply less where it went: zero up to rounding."""
        spent = self.loads_j + self.lab_j + self.charging_j + self.battery_in_j - self.battery_out_j + self.shunted_j
        return self.supply_j - spent

    def add(self, other: EnergyBooks) -> None:
        for f in fields(self):
            setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))


@dataclass(frozen=True)
class LabEntry:
    """A lab run in the queue: waiting for its power, or running with it until remaining_s is 0."""

    rid: str
    watts: float
    duration_s: float
    remaining_s: float
    running: bool


@dataclass(frozen=True)
class PowerSnapshot:
    """The last step's average flows (zero before the first step) and the state after it: what the
    Home-base's status message carries."""

    time_s: float
    supply_w: float
    fixed_w: float
    lab_w: float
    charging_w: tuple[float, ...]  # granted, per bay
    charge_asked_w: tuple[float, ...]  # asked now, per bay (0: no request)
    battery_w: float  # at the bus: + charging, - discharging
    shunted_w: float
    battery_soc: float
    battery_wh: float
    lab: tuple[LabEntry, ...]  # the queue, in order: the running runs, then the waiting ones
    lab_done: tuple[str, ...]  # the runs that ended in the last step


class HomebasePower:
    """The supply, the battery and the grants; parameters are read once (a battery's capacity does
    not change under its charge). `bays` is the bay count, declared where the bays are."""

    def __init__(self, params: ParamStore, bays: int, soc: float = 1.0):
        if not isinstance(bays, int) or bays < 0:
            raise ValueError(f"bay count must be a non-negative integer, got {bays!r}")
        if not 0.0 <= soc <= 1.0:
            raise ValueError(f"battery state of charge must be in [0, 1], got {soc}")
        p = params
        self.bol_w, self.decay, self.year = p["SS_HB_MSRG_BOL"], p["SS_HB_MSRG_DEC"], p["SS_HB_MSN_YEAR"]
        self.fixed_w = p["SS_HB_P_COMP"] + p["SS_HB_P_COMM"]
        capacity_wh = p["SS_HB_BAT_MASS"] * p["SS_HB_BAT_SPEC"]
        self.capacity_j = capacity_wh * J_PER_WH
        self.pmax_w = p["SS_HB_BAT_CRATE"] * capacity_wh
        self.eff = p["SS_HB_BAT_EFF"]
        self.reserve_j = p["SS_HB_BAT_RSV"] * self.capacity_j
        if self.fixed_w > self.supply_w(0.0):
            raise ValueError(f"fixed loads of {self.fixed_w:g} W exceed the MSRG's {self.supply_w(0.0):.1f} W")
        self.bays = bays
        self.energy_j = soc * self.capacity_j
        self.asks: dict[int, float] = {}  # bay -> W asked, in request order
        self.lab: list[LabEntry] = []
        self.t_s = 0.0
        self.total = EnergyBooks()
        self.last = EnergyBooks()
        self.bay_j = [0.0] * bays  # energy each bay delivered
        self._dt = 0.0
        self._grants_w = [0.0] * bays
        self._done: tuple[str, ...] = ()

    def supply_w(self, t_s: float) -> float:
        return msrg_w(self.bol_w, self.decay, self.year + t_s / SECONDS_PER_YEAR)

    # requests: each checked whole before anything changes

    def request_charge(self, bay: int, watts: float) -> None:
        """Bay `bay` asks for up to `watts`; asking again changes the ask (CC/CV tapers) and keeps
        the bay's place in the order."""
        self._check_bay(bay)
        _check_watts(watts, "charge")
        self.asks[bay] = float(watts)

    def release_charge(self, bay: int) -> None:
        self._check_bay(bay)
        if bay not in self.asks:
            raise ValueError(f"bay {bay} has no charge request")
        del self.asks[bay]

    def request_lab(self, rid: str, watts: float, duration_s: float) -> None:
        """A run asking for exactly `watts` for `duration_s`; it waits in the queue until it fits.
        One that would not fit even alone with a full battery is refused: it would block the queue."""
        if any(r.rid == rid for r in self.lab):
            raise ValueError(f"lab request {rid!r} is already in the queue")
        _check_watts(watts, "lab")
        if watts == 0.0:
            raise ValueError(f"lab request {rid!r} asks for no power")
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise ValueError(f"lab request {rid!r}: duration must be positive, got {duration_s}")
        run = LabEntry(rid, float(watts), float(duration_s), float(duration_s), False)
        if not self._fits(self.t_s, [run], self.capacity_j):
            raise ValueError(f"lab request {rid!r}: {watts:g} W for {duration_s:g} s is more than the supply "
                             "and a full battery can give")
        self.lab.append(run)

    def release_lab(self, rid: str) -> None:
        """Withdraw a waiting run, or end a running one early."""
        for i, run in enumerate(self.lab):
            if run.rid == rid:
                del self.lab[i]
                return
        raise ValueError(f"no lab request {rid!r}")

    # the step

    def step(self, t_s: float, dt_s: float) -> PowerSnapshot:
        """Cover [t_s, t_s + dt_s]: start the runs that fit, grant, book the energies, age the runs."""
        if not (math.isfinite(t_s) and math.isfinite(dt_s)) or t_s < 0.0 or dt_s <= 0.0:
            raise ValueError(f"a step needs a time >= 0 and a duration > 0, got {t_s}, {dt_s}")
        self._admit(t_s)
        books, self._grants_w = self._flows(t_s, dt_s)
        for bay, watts in enumerate(self._grants_w):
            self.bay_j[bay] += watts * dt_s
        self.energy_j = min(max(self.energy_j + books.battery_in_j * self.eff - books.battery_out_j / self.eff, 0.0),
                            self.capacity_j)  # the bounds hold by construction; this only absorbs rounding
        self.last = books
        self.total.add(books)
        self._dt = dt_s
        self.t_s = t_s + dt_s
        self._age_lab(dt_s)
        return self.snapshot()

    def _flows(self, t_s: float, dt_s: float) -> tuple[EnergyBooks, list[float]]:
        """One step's energies, in the module's priority order, and the bays' grants, W."""
        supply_j = self.supply_w(t_s) * dt_s
        loads_j = self.fixed_w * dt_s
        lab_j = sum(r.watts * min(dt_s, r.remaining_s) for r in self.lab if r.running)
        must_j = loads_j + lab_j
        pmax_j = self.pmax_w * dt_s
        floor_j = self.capacity_j if any(not r.running for r in self.lab) else self.reserve_j
        to_floor_j = min(max(supply_j - must_j, 0.0), pmax_j, max(floor_j - self.energy_j, 0.0) / self.eff)
        spare_j = max(self.energy_j - floor_j - self._lab_need_j(t_s, self._running()), 0.0)
        from_battery_j = max(min(pmax_j - max(must_j - supply_j, 0.0), spare_j * self.eff), 0.0)
        budget_j = max(supply_j - must_j - to_floor_j, 0.0) + from_battery_j
        grants_w = self._grant_charging(budget_j / dt_s)
        charging_j = sum(g * dt_s for g in grants_w)
        net_j = supply_j - must_j - charging_j
        in_j = min(max(net_j, 0.0), pmax_j, (self.capacity_j - self.energy_j) / self.eff)
        out_j = max(-net_j, 0.0)
        loss_j = in_j * (1.0 - self.eff) + out_j * (1.0 / self.eff - 1.0)
        return EnergyBooks(supply_j, loads_j, lab_j, charging_j, in_j, out_j, max(net_j, 0.0) - in_j, loss_j), grants_w

    def _grant_charging(self, budget_w: float) -> list[float]:
        grants = [0.0] * self.bays
        for bay, ask in self.asks.items():
            grants[bay] = min(ask, budget_w)
            budget_w -= grants[bay]
        return grants

    def _admit(self, t_s: float) -> None:
        """Start waiting runs in queue order while each fits whole; the first that does not stops the rest."""
        for i, run in enumerate(self.lab):
            if run.running:
                continue
            if not self._fits(t_s, self._running() + [run], self.energy_j):
                return
            self.lab[i] = replace(run, running=True)

    def _age_lab(self, dt_s: float) -> None:
        aged = [replace(r, remaining_s=r.remaining_s - dt_s) if r.running else r for r in self.lab]
        self._done = tuple(r.rid for r in aged if r.remaining_s <= 0.0)
        self.lab = [r for r in aged if r.remaining_s > 0.0]

    def _running(self) -> list[LabEntry]:
        return [r for r in self.lab if r.running]

    def _deficit(self, t_s: float, runs: list[LabEntry]) -> tuple[float, float]:
        """What the battery must give, W, to carry the fixed loads and `runs` to the end of the longest
        (the supply taken there, its lowest), and how long that is, s."""
        horizon_s = max((r.remaining_s for r in runs), default=0.0)
        return self.fixed_w + sum(r.watts for r in runs) - self.supply_w(t_s + horizon_s), horizon_s

    def _lab_need_j(self, t_s: float, runs: list[LabEntry]) -> float:
        """The stored energy that carries `runs` to their ends."""
        deficit_w, horizon_s = self._deficit(t_s, runs)
        return max(deficit_w, 0.0) * horizon_s / self.eff

    def _fits(self, t_s: float, runs: list[LabEntry], energy_j: float) -> bool:
        return self._deficit(t_s, runs)[0] <= self.pmax_w and self._lab_need_j(t_s, runs) <= energy_j

    def _check_bay(self, bay: int) -> None:
        if isinstance(bay, bool) or not isinstance(bay, int) or not 0 <= bay < self.bays:
            raise ValueError(f"unknown bay {bay!r}: the Home-base has bays 0 to {self.bays - 1}")

    def snapshot(self) -> PowerSnapshot:
        per_s = 1.0 / self._dt if self._dt else 0.0
        b = self.last
        return PowerSnapshot(
            time_s=self.t_s, supply_w=b.supply_j * per_s, fixed_w=b.loads_j * per_s, lab_w=b.lab_j * per_s,
            charging_w=tuple(self._grants_w), charge_asked_w=tuple(self.asks.get(i, 0.0) for i in range(self.bays)),
            battery_w=(b.battery_in_j - b.battery_out_j) * per_s, shunted_w=b.shunted_j * per_s,
            battery_soc=self.energy_j / self.capacity_j, battery_wh=self.energy_j / J_PER_WH,
            lab=tuple(self.lab), lab_done=self._done)


def _check_watts(watts: float, what: str) -> None:
    if not (math.isfinite(watts) and watts >= 0.0):
        raise ValueError(f"{what} request must be a finite power >= 0 W, got {watts}")
