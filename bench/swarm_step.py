"""CPU per Cobot-step of the swarm's own work, in one process, with no transport.

The simulator's per-step work (sense, HIL encode and batch, actuator decode, forces, docking faces,
pybullet, the propagation table), a Cobot host stepping N Cobots (HIL decode, flight software, HIL encode) and
its after-step work (radio, telemetry, logs), and the homebase's radio node on the same air: what
`launch` runs, without Zenoh between the pieces. It shows where a step's CPU goes and what the
process model adds on top (compare with `bench/lockstep_rtf.py`). `--profile` prints the top of
a cProfile of the run; `--docked-pairs N` lays Cobots 1-2, 3-4... docked (the cost of a docked
pair is a run with them against one without). Run it as `python -m bench.swarm_step` from the
checkout to measure: run as a script it imports the installed tree. This is a benchmark, not a test: it prints numbers and asserts nothing.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

from fsw.core.geo import GeoOrigin
from fsw.core.keys import HOMEBASE_NODE, HOMEBASE_SYSID
from fsw.core.mavlink import Codec
from fsw.core.params import ParamStore
from fsw.core.radio_port import RadioPort
from fsw.core.runtime import settle_heap
from fsw.cobot.host import CobotHost
from hil.contract import actuator_answers, encode_batch, encode_step
from sim_bridge.airframe import Airframe
from sim_bridge.bridge import spawn_point
from sim_bridge.params import ALL as SIM_PARAMS
from sim_bridge.radio_links import RadioLinks
from sim_bridge.radio_model import RadioModel, encode_link_frames, node_shares
from sim_bridge.homebase import build_homebase
from sim_bridge.scene import build_scene
from sim_bridge.vehicle import SimVehicle


class InProcessSwarm:
    def __init__(self, cobots: int, docked_pairs: int = 0):
        p = self.p = ParamStore(SIM_PARAMS)
        self.dt_usec = int(round(1e6 / p["SIM_RATE"]))
        self.dt = self.dt_usec * 1e-6
        scene = build_scene(p, self.dt)
        self.world = scene.world
        af = Airframe.from_params(p)
        origin = GeoOrigin(p["SIM_ORIGIN_LAT"], p["SIM_ORIGIN_LON"], p["SIM_ORIGIN_ALT"])
        self.vehicles = {}
        for sysid in range(1, cobots + 1):
            east, north = spawn_point(sysid)
            z = scene.terrain.height_at(east, north) + af.size[2] / 2 + 0.01
            self.vehicles[sysid] = SimVehicle(sysid, self.world, af, p, origin, (east, north, z), 1.0, scene.ground)
        antenna = (0.0, 0.0, scene.terrain.height_at(0.0, 0.0) + p["SIM_RADIO_HB_H"])
        self.radio = RadioLinks(self.world, RadioModel(p), scene.cave, antenna, af.size[2] / 2)
        self.docking = scene.docking
        # the lander and its bays, as the simulator builds them: their plates are faces of the docking model
        bays = build_homebase(self.world, scene.terrain, int(p["SIM_HB_BAYS"]), p["SIM_HB_BAY_R"], af.size[2] / 2)
        self.faces = {**self.vehicles, **{bay.partner_id: bay.plate for bay in bays}}
        for k in range(1, docked_pairs + 1):  # Cobot 2k lies on Cobot 2k-1, turned over: the warm-up latches them
            base, top = self.vehicles[2 * k - 1], self.vehicles[2 * k]
            east, north, _ = base.state[0]
            half = af.size[2] / 2
            ground = scene.terrain.height_at(east, north)
            self.world.place(base.body, (east, north, ground + half + 0.001), (0.0, 1.0, 0.0, 0.0))
            self.world.place(top.body, (east, north, ground + 3 * half + 0.002), (1.0, 0.0, 0.0, 0.0))
        self.links_period_usec = int(round(p["SIM_RADIO_PERIOD"] * 1e6))
        self.codec = Codec(250, 0)
        self.host = CobotHost(list(self.vehicles))
        self.homebase = RadioPort(HOMEBASE_NODE, HOMEBASE_SYSID, HOMEBASE_SYSID, self.host.air)
        self.ports = {sysid: cobot.radio for sysid, cobot in self.host.cobots.items()}
        self.ports[HOMEBASE_SYSID] = self.homebase
        self.time_usec = 0
        self._next_links = 0
        self.cpu = {"sim": 0.0, "host step": 0.0, "host after-step": 0.0, "homebase radio": 0.0}

    def step(self) -> None:
        clock, cpu = time.process_time, self.cpu
        t0 = clock()
        batch = encode_batch((sysid, encode_step(self.codec, v.sense(self.time_usec, self.dt)))
                             for sysid, v in self.vehicles.items())
        t1 = clock()
        answer = self.host.step(batch)
        t2 = clock()
        answers, _ = actuator_answers(answer)
        for sysid, _, controls, armed in answers:
            self.vehicles[sysid].set_controls(controls, armed)
        for vehicle in self.vehicles.values():
            vehicle.apply_controls(self.dt)
        if self.time_usec >= self._next_links:
            self._next_links += self.links_period_usec
            self._publish_links()
        self.docking.step(self.faces)
        self.world.step()
        t3 = clock()
        self.host.after_step()
        t4 = clock()
        self.homebase.poll(self.time_usec)
        t5 = clock()
        cpu["sim"] += (t1 - t0) + (t3 - t2)
        cpu["host step"] += t2 - t1
        cpu["host after-step"] += t4 - t3
        cpu["homebase radio"] += t5 - t4
        self.time_usec += self.dt_usec

    def _publish_links(self) -> None:
        bodies = {sysid: v.state[0] for sysid, v in self.vehicles.items()}
        frames = encode_link_frames(self.codec, self.time_usec, self.radio.table(bodies))
        for node, share in node_shares(frames, self.ports).items():
            self.ports[node].link_table.put(share)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cobots", type=int, default=48)
    parser.add_argument("--warmup", type=float, default=5.0, help="simulated seconds before measuring")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds measured")
    parser.add_argument("--profile", action="store_true", help="print the top of a cProfile of the measured run")
    parser.add_argument("--docked-pairs", type=int, default=0, metavar="N",
                        help="Cobots 1-2, 3-4 ... 2N-1-2N lie docked (the cost of a docked pair: against a run without)")
    args = parser.parse_args()
    if not 0 <= 2 * args.docked_pairs <= args.cobots:
        parser.error(f"--docked-pairs {args.docked_pairs} needs {2 * args.docked_pairs} of the {args.cobots} Cobots")
    swarm = InProcessSwarm(args.cobots, args.docked_pairs)
    while swarm.time_usec < args.warmup * 1e6:
        swarm.step()
    swarm.cpu = dict.fromkeys(swarm.cpu, 0.0)
    settle_heap()  # as the simulator and the hosts do before their loops
    steps = int(args.seconds * 1e6 / swarm.dt_usec)
    profiler = cProfile.Profile() if args.profile else None
    wall = time.monotonic()
    if profiler:
        profiler.enable()
    for _ in range(steps):
        swarm.step()
    if profiler:
        profiler.disable()
    wall = time.monotonic() - wall
    cobot_steps = steps * args.cobots
    docked = sum(1 for joint in swarm.docking.joints.values())
    print(f"{args.cobots} Cobots ({docked} docked pairs), {args.seconds:.0f} simulated s: "
          f"{args.seconds / wall:.2f} x real time in one process")
    for part, seconds in swarm.cpu.items():
        print(f"  {part:<16} {seconds / cobot_steps * 1e6:7.1f} us per Cobot-step")
    print(f"  {'total':<16} {sum(swarm.cpu.values()) / cobot_steps * 1e6:7.1f} us per Cobot-step")
    if profiler:
        pstats.Stats(profiler).sort_stats("tottime").print_stats(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
