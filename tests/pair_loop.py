"""Two Cobots' flight software flying two simulated Cobots in one process, for pair tests.

The same scene, SimVehicle, docking model and FlightSoftware the swarm runs, each Cobot with its
MAVLink endpoint; what one Cobot sends another (its partner's requests, answers and status)
is handed to the other's endpoint, and what they send the ground is kept for the test to read.
No radio, no processes: the protocol between the two is the swarm's, the link perfect or losing
a declared fraction of the frames.
"""

from __future__ import annotations

import random

from fsw.core.geo import SOTRA_PATERA
from fsw.core.mavlink import Codec, DatagramParser
from fsw.core.fsm import StateMachine
from fsw.core.params import ParamStore
from fsw.cobot.docking import ACTIVE_TABLE, BASE_TABLE, DockRole, DockState
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.mavlink_endpoint import MavlinkEndpoint
from fsw.cobot.params import ALL as FSW_PARAMS
from hil.contract import actuator_channels
from sim_bridge.airframe import Airframe
from sim_bridge.params import ALL as SIM_PARAMS
from sim_bridge.scene import build_scene
from sim_bridge.vehicle import SimVehicle
from tests.closed_loop import Stepping

GCS = (255, 190)


class Cobot:
    def __init__(self, sysid: int, loop: "PairLoop", spawn: tuple[float, float]):
        self.sysid = sysid
        self.params = ParamStore(FSW_PARAMS)
        for name, value in loop.fsw_overrides.items():
            self.params.set(name, value)
        af = loop.airframe
        self.vehicle = SimVehicle(sysid, loop.world, af, loop.sim_params, SOTRA_PATERA,
                                  (spawn[0], spawn[1], af.size[2] / 2 + 0.01), 1.0, loop.ground)
        self.texts: list[tuple[int, str]] = []  # every STATUSTEXT it sent
        self.to_ground: list[bytes] = []
        self.fsw = FlightSoftware(self.params, lambda severity, text: self.endpoint.statustext(severity, text),
                                  seed=sysid, sysid=sysid)
        self.endpoint = MavlinkEndpoint(sysid, self.fsw, self.params, self.to_ground.append, None,
                                        lambda dst, frame: loop.deliver(dst, frame))
        send_text = self.endpoint.statustext

        def record(severity: int, text: str) -> None:
            self.texts.append((severity, text))
            send_text(severity, text)
        self.endpoint.statustext = record  # type: ignore[method-assign]
        self.parser = DatagramParser()

    def take(self, frame: bytes) -> None:
        for msg in self.parser.parse(frame):
            self.endpoint.handle(msg)


class PairLoop(Stepping):
    def __init__(self, fsw_overrides: dict | None = None, link_loss: float = 0.0, seed: int = 1,
                 sim_overrides: dict | None = None):
        """`link_loss`: the fraction of the frames between the two Cobots lost (seeded)."""
        self.sim_params = ParamStore(SIM_PARAMS)
        for name, value in (sim_overrides or {}).items():
            self.sim_params.set(name, value)
        self.fsw_overrides = fsw_overrides or {}
        p = self.sim_params
        self.dt_usec = int(1e6 / p["SIM_RATE"])
        scene = build_scene(p, self.dt_usec * 1e-6)
        self.world, self.docking, self.ground = scene.world, scene.docking, scene.ground
        self.airframe = Airframe.from_params(p)
        self.cobots = {1: Cobot(1, self, (0.0, 5.0)), 2: Cobot(2, self, (2.0, 5.0))}
        self.gcs = Codec(*GCS)
        self.ground_parser = DatagramParser()
        self.time_usec = 0
        self._mail: list[tuple[int, bytes]] = []
        self.link_loss = link_loss
        self.lost = 0
        self._rng = random.Random(seed)

    def deliver(self, dst: int, frame: bytes) -> None:
        if self.link_loss and self._rng.random() < self.link_loss:
            self.lost += 1
            return
        self._mail.append((dst, frame))  # handed over after the step, as a radio would

    def step(self) -> None:
        dt = self.dt_usec * 1e-6
        for c in self.cobots.values():
            controls, armed = c.fsw.step(c.vehicle.sense(self.time_usec, dt))
            f = c.fsw
            c.vehicle.set_controls(actuator_channels(controls, f.magnets_powered(), f.heater_duty(), f.sampler.powered), armed)
            c.vehicle.apply_controls(dt)
        self.docking.step({k: c.vehicle for k, c in self.cobots.items()})
        self.world.step()
        for c in self.cobots.values():
            c.endpoint.after_step(self.time_usec)
        mail, self._mail = self._mail, []
        for dst, frame in mail:
            if dst in self.cobots:
                self.cobots[dst].take(frame)
        self.time_usec += self.dt_usec

    def command(self, sysid: int, command: int, *params: float):
        """A COMMAND_LONG from ground control to Cobot `sysid`; the ACKs it sent in answer."""
        c = self.cobots[sysid]
        self.acks(sysid)
        p = list(params) + [0.0] * (7 - len(params))
        c.take(self.gcs.encode(self.gcs.mav.command_long_encode(sysid, 1, command, 0, *p)))
        return self.acks(sysid)

    def acks(self, sysid: int):
        """The COMMAND_ACKs Cobot `sysid` sent ground control since the last look."""
        sent = self.cobots[sysid].to_ground
        msgs = self.ground_parser.parse(b"".join(sent))
        sent.clear()
        return [m for m in msgs if m.get_type() == "COMMAND_ACK"]

    def close(self) -> None:
        self.world.close()


def lay_docked(pair: PairLoop, settle_s: float = 3.0) -> None:
    """Cobot 2 docked on Cobot 1 as if the manoeuvre had been flown: the bodies laid face to face
    before the flight softwares start (their estimators initialise on the pose, as the base's
    follows its turning over in flight), the simulator latches them, and both docking machines
    are put in DOCKED, 2 the top, 1 the base."""
    assert pair.time_usec == 0, "lay the pair before the first step"
    base, top = pair.cobots[1].vehicle, pair.cobots[2].vehicle
    east, north, _ = base.state[0]
    pair.world.place(base.body, (east, north, 0.101), (0.0, 1.0, 0.0, 0.0))
    pair.world.place(top.body, (east, north, 0.302), (1.0, 0.0, 0.0, 0.0))
    pair.run(settle_s)
    assert pair.docking.joints, "the laid pair did not latch"
    for sysid, partner, role in ((1, 2, DockRole.BASE), (2, 1, DockRole.ACTIVE)):
        machine = pair.cobots[sysid].fsw.docking.machine
        machine.role, machine.partner = role, partner
        machine.machine = StateMachine("docking", ACTIVE_TABLE if role is DockRole.ACTIVE else BASE_TABLE, DockState.DOCKED)
    pair.run(0.1)
