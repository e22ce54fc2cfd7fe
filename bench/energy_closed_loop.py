"""The energy analysis held against closed-loop runs: one Cobot flies and a docked pair rolls
100 m on flat consolidated soil (the terrain levelled, C_rr 0.01 everywhere), each at the
analysis's optimal speed, the flight software in the loop on the simulator's own physics; the
electrical power the simulator charges for the rotors is averaged over the steady middle of the
run (past the acceleration, before the stop) and set beside `ground.energy`'s steady state at the
speed actually held.

    python -m bench.energy_closed_loop [--metres 100] [--write docs/energy.md]

`--write` puts the table into the "Closed-loop check" section of the generated document.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from fsw.core.geo import GeoOrigin
from fsw.cobot.topics import NavState
from ground.energy import flying_optimum, flying_power, rolling_optimum, rolling_power
from ground.energy_report import CLOSED_LOOP, with_closed_loop
from tests.closed_loop import ClosedLoop
from tests.pair_loop import PairLoop, lay_docked

C_RR = 0.01  # consolidated soil, the report's
FLAT = {"SIM_TERR_AMP": 0.0, "SIM_CAVE_EN": 0, "SIM_CRR_PAD": C_RR, "SIM_CRR_HILLS": C_RR}
LEAD_IN = 0.15  # of the distance: the acceleration, left out of the average (and as much at the end)


@dataclass
class Run:
    what: str
    speed: float  # m/s held over the measured stretch
    power_w: float  # mean rotor power over it, all rotors of the vehicle
    model_w: float  # ground.energy at that speed
    metres: float
    sim_s: float
    wall_s: float

    @property
    def error(self) -> float:
        return self.power_w / self.model_w - 1.0


class Stretch:
    """Rotor energy and distance over the part of a run between two distances from its start."""

    def __init__(self, start: tuple[float, float], begin_m: float, end_m: float):
        self.start, self.begin_m, self.end_m = start, begin_m, end_m
        self.energy = 0.0
        self.t0 = self.t1 = -1.0
        self.d0 = self.d1 = 0.0

    def sample(self, where: tuple[float, float], power_w: float, t: float, dt: float) -> bool:
        """Add one step; True once the stretch is done."""
        d = math.dist(self.start, where)
        if d >= self.begin_m and self.t0 < 0:
            self.t0, self.d0 = t, d
        if self.t0 >= 0 and d < self.end_m:
            self.energy += power_w * dt
            self.t1, self.d1 = t, d
        return d >= self.end_m

    @property
    def speed(self) -> float:
        return (self.d1 - self.d0) / (self.t1 - self.t0)

    @property
    def power(self) -> float:
        return self.energy / (self.t1 - self.t0)


def fly(metres: float, speed: float) -> Run:
    wall = time.monotonic()
    loop = ClosedLoop(sim_overrides=FLAT)
    try:
        fsw = loop.fsw
        loop.run(3.0)
        assert fsw.commander.request_mode(NavState.AUTO_TAKEOFF).ok and fsw.commander.request_arm(loop.time_usec).ok
        assert loop.run(30, until=lambda: fsw.commander.nav_state is NavState.AUTO_LOITER)
        loop.run(5.0)
        state = fsw.state.latest
        lat, lon, _ = GeoOrigin(state.lat, state.lon, state.alt).to_global(metres * (1 + 2 * LEAD_IN), 0.0, 0.0)
        assert fsw.modes.reposition(lat, lon, state.alt, math.nan, True).ok
        fsw.navigator.cruise_override = speed
        start = loop.vehicle.state[0][:2]
        stretch = Stretch(start, LEAD_IN * metres, (1 + LEAD_IN) * metres)
        dt = loop.dt_usec * 1e-6
        t0 = loop.time_usec
        assert loop.run(10 * metres / speed, until=lambda: stretch.sample(
            loop.vehicle.state[0][:2], loop.vehicle.rotor_power, loop.time_usec * 1e-6, dt))
        return Run("flying, one Cobot", stretch.speed, stretch.power, flying_power(stretch.speed), metres,
                   (loop.time_usec - t0) * 1e-6, time.monotonic() - wall)
    finally:
        loop.close()


def roll(metres: float, speed: float) -> Run:
    wall = time.monotonic()
    pair = PairLoop(sim_overrides=FLAT)
    try:
        lay_docked(pair)
        top = pair.cobots[2]
        assert top.fsw.commander.request_mode(NavState.ROLL).ok and top.fsw.commander.request_arm(pair.time_usec).ok
        vehicles = [c.vehicle for c in pair.cobots.values()]

        def axle() -> tuple[float, float]:
            a, b = (v.state[0] for v in vehicles)
            return (a[0] + b[0]) / 2, (a[1] + b[1]) / 2

        stretch = Stretch(axle(), LEAD_IN * metres, (1 + LEAD_IN) * metres)
        # the report's pilot: a rate about the axis on the pitch stick, no steering
        stick = speed / (2 * top.params["SS_DOCK_FACE_H"]) / top.params["SS_ROLL_RATE_MAX"]
        frame = pair.gcs.encode(pair.gcs.mav.manual_control_encode(2, int(round(stick * 1000)), 0, 500, 0, 0))
        dt = pair.dt_usec * 1e-6
        t0, steps = pair.time_usec, 0
        done = False
        while not done and pair.time_usec - t0 < 10 * metres / speed * 1e6:
            if steps % 25 == 0:  # MANUAL_CONTROL streamed at 10 Hz
                top.take(frame)
            pair.step()
            steps += 1
            done = stretch.sample(axle(), sum(v.rotor_power for v in vehicles), pair.time_usec * 1e-6, dt)
        assert done, "the pair did not roll the distance"
        return Run("rolling, the docked pair", stretch.speed, stretch.power, rolling_power(stretch.speed, C_RR), metres,
                   (pair.time_usec - t0) * 1e-6, time.monotonic() - wall)
    finally:
        pair.close()


def table(runs: list[Run]) -> str:
    lines = [
        "| run | speed held (m/s) | rotor power, closed loop (W) | ground.energy at that speed (W) | difference | energy per km, closed loop (kJ) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in runs:
        lines.append(f"| {r.what}, {r.metres:.0f} m | {r.speed:.3f} | {r.power_w:.4f} | {r.model_w:.4f} | "
                     f"{100 * r.error:+.1f} % | {r.power_w / r.speed:.3f} |")
    return "\n".join(lines)


def write_section(path: Path, runs: list[Run]) -> None:
    """Replace the document's closed-loop section with these runs' table."""
    body = (f"{CLOSED_LOOP}\n\n`python -m bench.energy_closed_loop --write {path}`: one Cobot flown and the docked pair "
            f"rolled {runs[0].metres:.0f} m on flat consolidated soil (terrain levelled, C_rr {C_RR} everywhere) at the "
            "optimal speeds above, the flight software in the loop (the pair on the pitch stick, as the report's pilot "
            "rolled it); the rotors' electrical power as the simulator charges it, averaged from "
            f"{100 * LEAD_IN:.0f} % to {100 * (1 + LEAD_IN):.0f} % of the distance, beside the steady state at the "
            "speed held.\n\n" + table(runs) + "\n")
    path.write_text(with_closed_loop(path.read_text(), body))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.energy_closed_loop", description=__doc__.split("\n\n")[0])
    parser.add_argument("--metres", type=float, default=100.0, help="distance of each run (default %(default)g)")
    parser.add_argument("--write", type=Path, default=None, metavar="FILE", help="put the table into FILE's closed-loop section")
    args = parser.parse_args(argv)
    if not 10 <= args.metres <= 110:
        parser.error("--metres: 10..110 (the levelled terrain is 256 m across)")
    runs = [fly(args.metres, flying_optimum().speed), roll(args.metres, rolling_optimum(C_RR).speed)]
    print(table(runs))
    for r in runs:
        print(f"{r.what}: {r.sim_s:.0f} simulated s in {r.wall_s:.0f} wall s")
    if args.write is not None:
        write_section(args.write, runs)
    return 0 if all(abs(r.error) <= 0.10 for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
