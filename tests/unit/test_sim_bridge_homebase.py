"""The Home-base in the world: the bays' layout, their plates in pybullet and a Cobot latching on
one, the charger's feed (loads first, then CC/CV into the pack) and each charge's books."""

import math
import random

import pytest

from fsw.core.bay_layout import FIRST_BEARING_DEG, PLATE_HEIGHT_M, bay_sites
from fsw.core.keys import HOMEBASE_SYSID, MAX_BAYS, MAX_COBOT_ID, SIM_SYSID, bay_of_partner, bay_partner
from fsw.core.params import ParamStore
from sim_bridge.battery import Battery, ChargeLimits, cell_ocv
from sim_bridge.docking import Docking, face_of
from sim_bridge.homebase import (
    GRANT_TIMEOUT_US, PLATE_SIZE_M, Bay, BayPlate, BayPose, ChargeBooks, ChargerFlow, build_homebase, bay_poses, charger_limits, feed,
)
from sim_bridge.params import ALL
from sim_bridge.pem import PEM_COUNT, PemSpec
from sim_bridge.terrain import Terrain
from sim_bridge.world import World
from tests.unit.test_sim_bridge_docking import Shell

LIMITS = ChargeLimits(cc_a=2.2, cutoff_a=0.22, full_cell_v=4.18, efficiency=0.9)  # the SIM_CHG_* defaults
DT = 0.004
G = 1.352
MASS = 1.1
HALF_H = 0.1


def pack(soc: float) -> Battery:
    return Battery(3, 2200, 0.05, soc=soc)


def chemical_energy(cells: int, capacity_c: float, soc0: float, soc1: float, n: int = 20_000) -> float:
    """J of chemical energy between two states of charge: cells x capacity x the integral of the
    cell's OCV over the state of charge (midpoint rule)."""
    h = (soc1 - soc0) / n
    return cells * capacity_c * h * sum(cell_ocv(soc0 + (k + 0.5) * h) for k in range(n))


def books_total(b: ChargeBooks) -> float:
    return b.stored + b.pack_heat + b.charger_loss + b.loads


# --- the charger's feed and its books -----------------------------------------------------------

def test_the_charger_limits_are_the_sim_chg_parameters():
    p = ParamStore(ALL)
    assert charger_limits(p) == ChargeLimits(p["SIM_CHG_CC_A"], p["SIM_CHG_CUT_A"], p["SIM_CHG_CELL_V"],
                                             p["SIM_CHG_EFF"])
    assert charger_limits(p) == LIMITS


def test_the_books_balance_at_every_step_of_a_random_sequence_of_grants_and_loads():
    rng = random.Random(20240611)
    b = pack(0.4)
    books = ChargeBooks()
    eff = LIMITS.efficiency
    taken = carried = 0.0
    kinds = set()
    for _ in range(3000):
        dt = rng.choice((0.004, 0.004, 0.1, 1.0, 5.0))
        load = rng.choice((0.0, rng.uniform(0.0, 15.0), rng.uniform(15.0, 80.0)))
        load_in = load / eff
        kind = rng.choice(("zero", "below", "above", "above"))
        grant = {"zero": 0.0, "below": rng.uniform(0.0, load_in), "above": load_in + rng.uniform(0.0, 60.0)}[kind]
        kinds.add(kind if load > 0.0 else "no load")
        before = books.taken
        flow = feed(b, grant, load, dt, LIMITS, books)
        assert books.taken - before == pytest.approx(flow.input_w * dt, rel=1e-9, abs=1e-14 * books.taken)
        if grant >= load_in:
            carried += load * dt
            assert flow.input_w >= load_in - 1e-12 and flow.input_w <= grant + 1e-9
        else:
            carried += grant * eff * dt
            assert flow.input_w == grant and not flow.full
        taken += flow.input_w * dt
        assert abs(books.residual) <= 1e-9 * books.taken + 1e-12
        assert 0.0 <= b.soc <= 1.0
    assert kinds >= {"zero", "below", "above"}
    assert books.stored > 0.0 and books.pack_heat > 0.0
    assert books.taken == pytest.approx(taken, rel=1e-9)
    assert books.taken == pytest.approx(books_total(books), rel=1e-9)
    assert books.loads == pytest.approx(carried, rel=1e-9)
    assert books.charger_loss == pytest.approx((1.0 - eff) * books.taken, rel=1e-9)


def charge_to_full(b: Battery, grant: float, load: float, dt: float, books: ChargeBooks):
    flows, currents = [], []
    while not (flows and flows[-1].full):
        flows.append(feed(b, grant, load, dt, LIMITS, books))
        currents.append(-b.current)  # into the pack
        assert len(flows) < 100_000, "the charge never ended"
    return flows, currents


def test_a_full_charge_is_cc_then_cv_to_the_cut_off_and_its_books_are_the_chemical_energy_gained():
    b = pack(0.2)
    start = b.soc
    books = ChargeBooks()
    dt, load, grant = 1.0, 10.0, 60.0  # the grant carries the loads and the CC current with room to spare
    flows, currents = charge_to_full(b, grant, load, dt, books)
    assert currents[0] == pytest.approx(LIMITS.cc_a)
    cv_from = next(i for i, c in enumerate(currents) if c < LIMITS.cc_a - 1e-9)
    assert cv_from > 100
    assert all(c == pytest.approx(LIMITS.cc_a) for c in currents[:cv_from])  # constant current first
    tail = currents[cv_from:-1]
    assert len(tail) > 10 and all(later <= earlier + 1e-12 for earlier, later in zip(tail, tail[1:]))  # tapering
    assert tail[-1] >= LIMITS.cutoff_a and currents[-1] == 0.0  # ended at the cut-off
    assert flows[-1].full and not any(f.full for f in flows[:-1])
    assert b.soc > 0.99
    assert books.loads == pytest.approx(load * dt * len(flows), rel=1e-12)  # the charger carried them all along
    assert abs(books.residual) <= 1e-9 * books.taken
    gained = chemical_energy(b.cells, b.capacity_c, start, b.soc)
    assert books.stored == pytest.approx(gained, rel=0.02)
    assert books.taken - books.charger_loss - books.pack_heat - books.loads == pytest.approx(gained, rel=0.02)
    # a full pack takes nothing more: the charger only carries the loads
    flow = feed(b, grant, load, dt, LIMITS, books)
    assert flow.full and flow.input_w == pytest.approx(load / LIMITS.efficiency) and b.current == 0.0


def test_a_grant_between_the_loads_and_the_cc_need_charges_with_what_is_left():
    b = pack(0.3)
    books = ChargeBooks()
    load = 10.0
    need = load / LIMITS.efficiency + b.charge_need_w(LIMITS)
    grant = load / LIMITS.efficiency + 5.0
    flow = feed(b, grant, load, 1.0, LIMITS, books)
    assert flow.input_w == pytest.approx(grant, rel=1e-9)  # all of it
    assert flow.wanted_w == pytest.approx(need, rel=1e-12)
    assert 0.0 < -b.current < LIMITS.cc_a
    assert books.stored > 0.0 and not flow.full


@pytest.mark.parametrize("grant", [0.0, 4.0, -3.0])
def test_a_grant_below_the_loads_leaves_the_battery_to_supply_the_rest(grant):
    b = pack(0.6)
    soc0, voc0 = b.soc, b.open_circuit_voltage
    books = ChargeBooks()
    load = 20.0
    flow = feed(b, grant, load, 1.0, LIMITS, books)
    assert b.current > 0.0 and b.soc < soc0  # discharging
    assert soc0 - b.soc == pytest.approx(b.current / b.capacity_c, rel=1e-9)
    supplied = (voc0 - b.current * b.r) * b.current  # at the terminals, over the step
    assert supplied == pytest.approx(load - max(grant, 0.0) * LIMITS.efficiency, rel=1e-9)
    assert books.stored == 0.0 and books.pack_heat == 0.0 and not flow.full
    assert flow.input_w == max(grant, 0.0)
    assert flow.pack_heat_w == pytest.approx(b.current ** 2 * b.r)
    assert books.loads == pytest.approx(max(grant, 0.0) * LIMITS.efficiency)
    assert flow.wanted_w == pytest.approx(load / LIMITS.efficiency + pack(0.6).charge_need_w(LIMITS))
    assert abs(books.residual) <= 1e-12


def test_the_charge_need_is_the_cc_input_when_low_and_zero_at_the_cut_off():
    b = pack(0.05)
    voc = b.open_circuit_voltage
    cc = (voc + LIMITS.cc_a * b.r) * LIMITS.cc_a / LIMITS.efficiency
    assert b.charge_need_w(LIMITS) == pytest.approx(cc, rel=1e-12)
    step = pack(0.05).charge(cc, 1.0, LIMITS)
    assert step.current == pytest.approx(LIMITS.cc_a, rel=1e-9) and step.input_w == pytest.approx(cc, rel=1e-9)
    books = ChargeBooks()
    charge_to_full(b, 60.0, 0.0, 1.0, books)
    assert b.charge_need_w(LIMITS) == 0.0
    assert pack(1.0).charge_need_w(LIMITS) == 0.0
    # in the CV phase the need is the tapering current's, below the CC phase's
    near = pack(0.99)
    assert 0.0 < near.charge_need_w(LIMITS) < (near.open_circuit_voltage + LIMITS.cc_a * near.r) * LIMITS.cc_a / LIMITS.efficiency


# --- a bay's grant and latch --------------------------------------------------------------------

def make_bay(world: World, bay: int = 1) -> Bay:
    pose = BayPose(bay, 1.0, 1.0, 0.03, math.radians(45.0))
    return Bay(pose, BayPlate(world, pose, HALF_H))


def test_a_grant_expires_after_the_timeout(world):
    bay = make_bay(world)
    assert bay.grant(0) == 0.0 and bay.grant(10 * GRANT_TIMEOUT_US) == 0.0  # none received yet
    bay.granted_w, bay.granted_at_us = 80.0, 3_000_000
    assert bay.grant(3_000_000) == 80.0
    assert bay.grant(3_000_000 + GRANT_TIMEOUT_US) == 80.0
    assert bay.grant(3_000_000 + GRANT_TIMEOUT_US + 1) == 0.0
    bay.granted_at_us = 5_000_000  # renewed
    assert bay.grant(5_500_000) == 80.0


def test_a_latch_starts_new_books_only_when_the_cobot_changes(world):
    bay = make_bay(world, 3)
    assert bay.partner_id == bay_partner(3)
    assert bay.cobot == 0
    bay.latch(7)
    books = bay.books
    books.taken, bay.full = 123.0, True
    bay.flow = ChargerFlow(30.0, 40.0, 0.2, False)
    bay.latch(7)  # the same Cobot, still latched: the same charge
    assert bay.books is books and bay.books.taken == 123.0 and bay.full and bay.flow is not None
    bay.latch(9)
    assert bay.cobot == 9 and bay.books is not books and bay.books == ChargeBooks()
    assert not bay.full and bay.flow is None
    books = bay.books
    bay.latch(0)  # the contacts open
    assert bay.cobot == 0 and bay.books is not books and bay.books.taken == 0.0


# --- where the bays are ---------------------------------------------------------------------------

@pytest.mark.parametrize("count", [1, 3, 4, MAX_BAYS])
def test_the_bays_stand_round_the_lander_first_at_45_degrees_evenly_spaced(count):
    radius = 1.6
    sites = bay_sites(count, radius)
    assert [s.bay for s in sites] == list(range(1, count + 1))
    for i, s in enumerate(sites):
        assert math.hypot(s.east, s.north) == pytest.approx(radius, rel=1e-12)
        bearing = math.radians(FIRST_BEARING_DEG) + 2 * math.pi * i / count
        assert s.bearing == pytest.approx(bearing, rel=1e-12)
        assert (s.east / radius, s.north / radius) == pytest.approx((math.sin(bearing), math.cos(bearing)), abs=1e-12)
    assert sites[0].east == pytest.approx(sites[0].north) and sites[0].east > 0.0  # north-east
    partners = [bay_partner(s.bay) for s in sites]
    assert len(set(partners)) == count
    assert all(bay_of_partner(pid) == s.bay for pid, s in zip(partners, sites))
    assert all(pid > MAX_COBOT_ID and pid not in (HOMEBASE_SYSID, SIM_SYSID) for pid in partners)


def test_no_bays_none_stand():
    assert bay_sites(0, 1.6) == []


def test_partner_ids_round_trip_and_cobots_are_no_bays():
    assert [bay_of_partner(bay_partner(b)) for b in range(1, MAX_BAYS + 1)] == list(range(1, MAX_BAYS + 1))
    for other in (0, 1, 2, MAX_COBOT_ID, HOMEBASE_SYSID, bay_partner(0), bay_partner(MAX_BAYS + 1), SIM_SYSID):
        assert bay_of_partner(other) is None


def test_the_plates_tops_follow_the_ground():
    terrain = Terrain(size_m=20.0, amplitude_m=0.6, pad_radius_m=0.0, seed=3)  # hills up to the lander
    poses = bay_poses(4, 2.5, terrain)
    assert any(abs(terrain.height_at(p.east, p.north)) > 1e-3 for p in poses)
    for pose, site in zip(poses, bay_sites(4, 2.5)):
        assert (pose.bay, pose.east, pose.north, pose.bearing) == (site.bay, site.east, site.north, site.bearing)
        assert pose.top == pytest.approx(terrain.height_at(pose.east, pose.north) + PLATE_HEIGHT_M, abs=1e-12)


# --- the plates in the world, and a Cobot latching on one -------------------------------------------

@pytest.fixture
def world():
    w = World(DT, G, Terrain(size_m=20.0, amplitude_m=0.0))
    yield w
    w.close()


def _body_count(world: World) -> int:
    return world._p.getNumBodies(physicsClientId=world._client)


def test_build_homebase_places_a_lander_and_a_plate_per_bay_whose_face_looks_up_along_the_bearing(world):
    before = _body_count(world)
    bays = build_homebase(world, world.terrain, 4, 1.6, HALF_H)
    assert _body_count(world) == before + 1 + 4  # the lander and the plates
    assert [b.pose for b in bays] == bay_poses(4, 1.6, world.terrain)
    assert len({b.plate.body for b in bays}) == 4
    for bay in bays:
        pose, plate = bay.pose, bay.plate
        assert plate.fixed and not plate.pem_powered and plate.partner is None and plate.dock is None
        face = face_of(plate.state[0], plate.state[1], HALF_H, plate.pem_powered)
        assert face.centre == pytest.approx((pose.east, pose.north, pose.top), abs=1e-12)
        assert face.normal == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)
        assert face.axis == pytest.approx((math.sin(pose.bearing), math.cos(pose.bearing), 0.0), abs=1e-12)
        assert plate.state[2] == (0.0, 0.0, 0.0) and plate.state[3] == (0.0, 0.0, 0.0)
        # the plate's body: its top is the face, at the bay's place
        lo, hi = world._p.getAABB(plate.body, physicsClientId=world._client)
        assert hi[2] == pytest.approx(pose.top, abs=2e-3)
        assert ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2) == pytest.approx((pose.east, pose.north), abs=1e-6)
        pos, _ = world._p.getBasePositionAndOrientation(plate.body, physicsClientId=world._client)
        assert pos == pytest.approx((pose.east, pose.north, pose.top - PLATE_SIZE_M[2] / 2), abs=1e-9)


def drop_on(world: World, bay: Bay, height: float = 0.02) -> Shell:
    """A Cobot shell upright `height` above the plate's centre, its axis along the bay's."""
    body = world.add_shell(MASS, 0.4, 0.4, 2 * HALF_H, (0.0, 0.0, 3.0), 0.8)
    yaw = math.pi / 2 - bay.pose.bearing
    world.place(body, (bay.pose.east, bay.pose.north, bay.pose.top + HALF_H + height),
                (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
    return Shell(world, body)


def run(world: World, docking: Docking, dockers: dict, steps: int) -> None:
    for _ in range(steps):
        for d in dockers.values():
            if not d.fixed:
                d.state = world.state(d.body)
        docking.step(dockers)
        world.step()


def rolling_friction(world: World, body: int) -> float:
    return world._p.getDynamicsInfo(body, -1, physicsClientId=world._client)[6]


def test_a_cobot_dropped_on_a_plate_is_pulled_down_and_latched_with_no_rolling_partner(world):
    bays = build_homebase(world, world.terrain, 4, 1.6, HALF_H)
    bay = bays[1]
    plate_id = bay.partner_id
    shell = drop_on(world, bay)
    docking = Docking(world, PemSpec(), HALF_H, DT, lambda position: 0.01, 0.2)
    dockers = {1: shell, plate_id: bay.plate}
    plate_pos = world.state(bay.plate.body)[0]
    run(world, docking, dockers, 250)
    assert list(docking.joints) == [(1, plate_id)]
    joint = docking.joints[(1, plate_id)]
    assert joint.a is shell and joint.b is bay.plate
    assert shell.partner is None and bay.plate.partner is None  # a plate is no rolling partner
    assert rolling_friction(world, shell.body) == 0.0
    sense = shell.dock
    assert sense is not None and sense.partner == plate_id and bay_of_partner(sense.partner) == bay.pose.bay
    assert sense.latched == PEM_COUNT and sense.contact and abs(sense.gap) < 0.003 and sense.lateral < 0.01
    assert bay.plate.dock is not None and bay.plate.dock.partner == 1
    pos = world.state(shell.body)[0]
    assert (pos[0], pos[1]) == pytest.approx((bay.pose.east, bay.pose.north), abs=0.01)
    assert pos[2] == pytest.approx(bay.pose.top + HALF_H, abs=0.005)  # resting on the plate's top
    assert world.state(bay.plate.body)[0] == pytest.approx(plate_pos, abs=1e-12)  # the plate never moves


def test_powered_magnets_release_a_cobot_from_its_plate(world):
    bay = build_homebase(world, world.terrain, 4, 1.6, HALF_H)[0]
    shell = drop_on(world, bay)
    docking = Docking(world, PemSpec(), HALF_H, DT, lambda position: 0.01, 0.2)
    dockers = {5: shell, bay.partner_id: bay.plate}
    run(world, docking, dockers, 250)
    assert (5, bay.partner_id) in docking.joints
    shell.pem_powered = True
    run(world, docking, dockers, 1)
    assert not docking.joints
    assert shell.partner is None and bay.plate.partner is None
    assert shell.dock is None or shell.dock.latched == 0


def test_a_trickle_grant_charges_slowly_and_never_ends_the_charge_early():
    b = pack(0.5)
    books = ChargeBooks()
    load = 10.0
    for _ in range(100):
        flow = feed(b, load / LIMITS.efficiency + 0.5, load, 1.0, LIMITS, books)
        assert 0.0 < -b.current < LIMITS.cutoff_a  # below the cut-off current: the grant's limit, not the pack's
        assert not flow.full
    assert abs(books.residual) <= 1e-9 * books.taken


def test_at_the_smallest_bay_radius_allowed_a_cobot_on_a_plate_clears_the_lander_and_latches(world):
    """SIM_HB_BAY_R's declared minimum must leave room for a Cobot on every bay beside the 1 m
    lander (its size and the Cobot's, the simulator's defaults)."""
    spec = next(s for s in ALL if s.name == "SIM_HB_BAY_R")
    p = ParamStore(ALL)
    assert (p["SIM_SIZE_X"], p["SIM_SIZE_Y"], 2 * HALF_H) == (0.4, 0.4, p["SIM_SIZE_Z"])
    bay = build_homebase(world, world.terrain, int(p["SIM_HB_BAYS"]), spec.min, HALF_H)[0]
    shell = drop_on(world, bay)
    docking = Docking(world, PemSpec(), HALF_H, DT, lambda position: 0.01, 0.2)
    run(world, docking, {1: shell, bay.partner_id: bay.plate}, 250)
    pos = world.state(shell.body)[0]
    assert (pos[0], pos[1]) == pytest.approx((bay.pose.east, bay.pose.north), abs=0.02), "pushed off by the lander"
    assert (1, bay.partner_id) in docking.joints


def test_a_home_base_without_bays_is_the_lander_alone(world):
    before = _body_count(world)
    assert build_homebase(world, world.terrain, 0, 1.6, HALF_H) == []
    assert _body_count(world) == before + 1
