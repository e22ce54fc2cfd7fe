"""The Home-base in the world: the lander's body at the origin and its charging bays' hardware.

The lander is a box of the report's 0.3 m^3 (1.0 x 1.0 x 0.3 m, Huygens-like) resting on the
pad. Its bays (SIM_HB_BAYS) stand on the pad around it at SIM_HB_BAY_R from its centre, the first
at a bearing of 45 degrees (north-east) and the others evenly round; each is a raised pad whose
top is a steel plate, its axis radial, that a Cobot's docking magnets hold as they hold a
partner's plates. A bay's plate reads on a Cobot's docking face as partner `bay_partner(bay)`.
Where the bays are is the world's business: the Home-base's flight software is given the same
declaration (the same parameters, SIM_HB_BAYS and SIM_HB_BAY_R) and tells the Cobots over MAVLink.

A Cobot latched on a plate closes the bay's charging contacts. The bay's charger then feeds the
Cobot's bus from what the Home-base's power manager grants it (SS_BAY_CHARGE on hb/chargers): the
Cobot's own loads first, at the charger's efficiency, then its battery constant-current,
constant-voltage (`sim_bridge.battery`) with the rest, until the current falls to the cut-off;
a grant smaller than the loads leaves the battery to make up the difference. What the charger
measures goes back as SS_BAY_SENSE (sim/bays). Each charge's books: what the charger took =
stored in the pack + the pack's I^2 R + the charger's loss + the Cobot's loads it carried.
The plate's heat path (SIM_TH_G_BAY to the lander's interior at SIM_HB_BAY_T, warmed by the
MSRG's waste heat) is `sim_bridge.thermal`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from fsw.core.bay_layout import PLATE_HEIGHT_M, bay_sites
from fsw.core.keys import bay_partner
from fsw.core.params import ParamStore
from fsw.core.rotation import Quat, Vec, q_mul
from hil.contract import DockSense
from sim_bridge.battery import Battery, ChargeLimits
from sim_bridge.terrain import Terrain
from sim_bridge.world import World

LANDER_SIZE_M: Vec = (1.0, 1.0, 0.3)  # 0.3 m^3 (report)
PLATE_SIZE_M: Vec = (0.5, 0.5, PLATE_HEIGHT_M)  # a Cobot's face (0.4 m square) and a margin
GRANT_TIMEOUT_US = 1_000_000  # a grant not renewed for this long is withdrawn (the Home-base's software stopped)
_FLIP_X: Quat = (0.0, 1.0, 0.0, 0.0)  # a face looking up is a Cobot's face (looking down) turned over


@dataclass(frozen=True)
class BayPose:
    """A bay's plate: its centre (east, north), its top (up), its axis's bearing (clockwise from north)."""
    bay: int
    east: float
    north: float
    top: float
    bearing: float  # rad


def bay_poses(count: int, radius: float, terrain: Terrain) -> list[BayPose]:
    return [BayPose(b.bay, b.east, b.north, terrain.height_at(b.east, b.north) + PLATE_HEIGHT_M, b.bearing)
            for b in bay_sites(count, radius)]


class BayPlate:
    """A bay's steel plate as the docking model sees a face: never powered, it never moves (a
    joint to it holds a Cobot to the lander), and it is no rolling partner."""
    fixed = True

    def __init__(self, world: World, pose: BayPose, half_height: float):
        e, n = pose.east, pose.north
        self.body = world.add_plate(PLATE_SIZE_M, (e, n, pose.top - PLATE_SIZE_M[2] / 2), math.pi / 2 - pose.bearing)
        yaw = math.pi / 2 - pose.bearing  # ENU yaw of the axis
        q_yaw = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        # the docking model's face is half a Cobot's height below its body's centre, along its normal
        self.state: tuple[Vec, Quat, Vec, Vec] = ((e, n, pose.top - half_height), q_mul(q_yaw, _FLIP_X),
                                                  (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        self.pem_powered = False
        self.dock: DockSense | None = None
        self.partner = None


def build_homebase(world: World, terrain: Terrain, count: int, radius: float, half_height: float) -> list[Bay]:
    """The lander's body and its bays, in the world."""
    world.add_plate(LANDER_SIZE_M, (0.0, 0.0, terrain.height_at(0.0, 0.0) + LANDER_SIZE_M[2] / 2), 0.0)
    return [Bay(pose, BayPlate(world, pose, half_height)) for pose in bay_poses(count, radius, terrain)]


@dataclass
class ChargeBooks:
    """One charge, J, since the contacts closed: what the charger took and where it went."""
    taken: float = 0.0
    stored: float = 0.0  # chemical, in the pack (V_oc I dt)
    pack_heat: float = 0.0
    charger_loss: float = 0.0
    loads: float = 0.0  # the Cobot's own consumption the charger carried

    @property
    def residual(self) -> float:
        return self.taken - self.stored - self.pack_heat - self.charger_loss - self.loads


@dataclass
class ChargerFlow:
    """One step of a bay's charger feeding a Cobot: W taken, W the pack needs beyond the loads,
    the pack's I^2 R heat (W), whether the charge has ended."""
    input_w: float
    wanted_w: float
    pack_heat_w: float
    full: bool


def charger_limits(p: ParamStore) -> ChargeLimits:
    return ChargeLimits(p["SIM_CHG_CC_A"], p["SIM_CHG_CUT_A"], p["SIM_CHG_CELL_V"], p["SIM_CHG_EFF"])


def feed(battery: Battery, grant_w: float, load_w: float, dt: float, limits: ChargeLimits,
         books: ChargeBooks) -> ChargerFlow:
    """The charger feeds the Cobot's loads and charges its battery with what is left of the grant;
    short of the loads, the battery makes up the rest."""
    eff = limits.efficiency
    load_in = load_w / eff
    wanted = load_in + battery.charge_need_w(limits)
    if grant_w >= load_in:
        step = battery.charge(grant_w - load_in, dt, limits)
        taken, full = load_in + step.input_w, step.full
        books.stored += step.stored_j
        books.pack_heat += step.pack_heat_j
        heat = step.pack_heat_j / dt
        carried = load_w
    else:  # the battery makes up what the grant does not carry
        taken, full = max(grant_w, 0.0), False
        carried = taken * eff
        battery.draw(load_w - carried, dt)
        heat = battery.current * battery.current * battery.r
    books.taken += taken * dt
    books.loads += carried * dt
    books.charger_loss += taken * (1.0 - eff) * dt  # its output, loads and pack alike, is eff x its input
    return ChargerFlow(taken, wanted, heat, full)


@dataclass
class Bay:
    """One bay's hardware: its plate, its charger's grant, the Cobot latched on it and the charge."""
    pose: BayPose
    plate: BayPlate
    granted_w: float = 0.0  # the last grant received
    granted_at_us: int = -GRANT_TIMEOUT_US
    granted_now: float = 0.0  # what the charger may take this step (set by the bridge)
    cobot: int = 0  # latched on the plate (0: none)
    books: ChargeBooks = field(default_factory=ChargeBooks)
    flow: ChargerFlow | None = None  # this step's, while the contacts are closed
    full: bool = False
    soc_start: float = math.nan  # the Cobot's battery when the contacts closed (the simulator's truth)
    latched_at_us: int = 0

    @property
    def partner_id(self) -> int:
        return bay_partner(self.pose.bay)

    def grant(self, now_us: int) -> float:
        return self.granted_w if now_us - self.granted_at_us <= GRANT_TIMEOUT_US else 0.0

    def latch(self, cobot: int, soc: float = math.nan, now_us: int = 0) -> None:
        """The contacts close on `cobot` (its battery at `soc`), or open (0): a new charge's books."""
        if cobot != self.cobot:
            self.cobot = cobot
            self.books = ChargeBooks()
            self.flow = None
            self.full = False
            self.soc_start, self.latched_at_us = soc, now_us

    def record(self, soc_now: float, now_us: int) -> dict:
        """The charge so far, as the simulator knows it: its books and the battery's truth."""
        b = self.books
        return {"bay": self.pose.bay, "cobot": self.cobot, "latched_s": self.latched_at_us * 1e-6, "at_s": now_us * 1e-6,
                "full": self.full, "soc_start": self.soc_start, "soc_end": soc_now, "taken_j": b.taken,
                "stored_j": b.stored, "pack_heat_j": b.pack_heat, "charger_loss_j": b.charger_loss, "loads_j": b.loads}
