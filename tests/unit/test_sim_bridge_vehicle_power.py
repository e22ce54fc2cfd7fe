"""A simulated Cobot's power and heat: the heater and sampler channels' loads, the thermal model
stepped every THERMAL_EVERY steps, the sampler's ground reading, charging from a Home-base bay,
and the temperatures its sensors report (tests/closed_loop.py's scene and vehicle, no flight
software: the Cobot sits disarmed on the pad)."""

import math

import pytest

from fsw.core.geo import SOTRA_PATERA
from fsw.core.mavlink import Codec, mav
from fsw.core.params import ParamStore
from hil.contract import (
    HEATER_CHANNEL, NUM_CONTROLS, PEM_CHANNEL, SAMPLER_CHANNEL, actuator_answers, decode_step, encode_actuators,
    encode_step,
)
from sim_bridge.airframe import Airframe
from sim_bridge.homebase import build_homebase, charger_limits
from sim_bridge.params import ALL
from sim_bridge.scene import build_scene
from sim_bridge.thermal import CobotThermal, ThermalSpec
from sim_bridge.vehicle import KELVIN, THERMAL_EVERY, SimVehicle


class Scene:
    """The closed loop's scene with Cobots on the pad, stepped without flight software."""

    def __init__(self):
        self.p = ParamStore(ALL)
        self.dt_usec = int(1e6 / self.p["SIM_RATE"])
        self.dt = self.dt_usec * 1e-6
        self.scene = build_scene(self.p, self.dt)
        self.world = self.scene.world
        self.af = Airframe.from_params(self.p)
        self.vehicles: dict[int, SimVehicle] = {}
        self.time_usec = 0
        self.sensed: dict[int, list] = {}

    def add(self, sysid: int, east: float, north: float = 5.0, soc: float = 0.5) -> SimVehicle:
        z = self.scene.terrain.height_at(east, north) + self.af.size[2] / 2 + 0.01
        v = SimVehicle(sysid, self.world, self.af, self.p, SOTRA_PATERA, (east, north, z), soc, self.scene.ground)
        self.vehicles[sysid] = v
        self.sensed[sysid] = []
        return v

    def step(self, n: int = 1, controls: dict | None = None) -> dict[int, float]:
        """n HIL steps, each vehicle given its `controls` (all channels 0 by default), disarmed;
        the power each vehicle's battery delivered over the last step, W."""
        delivered = {}
        for _ in range(n):
            for sysid, v in self.vehicles.items():
                self.sensed[sysid].append(v.sense(self.time_usec, self.dt))
                v.set_controls((controls or {}).get(sysid, aux()), False)
                voc = v.battery.open_circuit_voltage
                v.apply_controls(self.dt)
                i = v.battery.current
                delivered[sysid] = (voc - i * v.battery.r) * i
            self.world.step()
            self.time_usec += self.dt_usec
        return delivered

    def close(self) -> None:
        self.world.close()


def aux(heater: float = 0.0, sampler: bool = False, pem: bool = False) -> list[float]:
    """HIL_ACTUATOR_CONTROLS' 16 controls: motors off, the auxiliary outputs as given."""
    c = [0.0] * NUM_CONTROLS
    c[PEM_CHANNEL] = 1.0 if pem else 0.0
    c[HEATER_CHANNEL] = heater
    c[SAMPLER_CHANNEL] = 1.0 if sampler else 0.0
    return c


@pytest.fixture
def sim():
    s = Scene()
    yield s
    s.close()


def replica(sim: Scene) -> CobotThermal:
    return CobotThermal(ThermalSpec.from_params(sim.p))


def test_the_heater_draws_its_power_and_warms_the_electronics_every_thermal_step(sim):
    off, on = sim.add(1, 0.0), sim.add(2, 2.0)
    t0 = sim.p["SIM_T_INSIDE"]
    heater_w = sim.p["SIM_HEATER_MAX"]
    assert heater_w > 0.0
    controls = {2: aux(heater=1.0)}
    pack_j = {1: 0.0, 2: 0.0}
    for k in range(THERMAL_EVERY):
        delivered = sim.step(1, controls)
        assert delivered[2] - delivered[1] == pytest.approx(heater_w, rel=1e-9)
        assert delivered[1] == pytest.approx(off.electronics_w, rel=1e-9)  # disarmed: the electronics only
        for sysid, v in ((1, off), (2, on)):
            pack_j[sysid] += v.battery.current ** 2 * v.battery.r * sim.dt
        if k < THERMAL_EVERY - 1:  # the thermal model has not stepped yet
            assert (off.thermal.t_elec, off.thermal.t_bat, on.thermal.t_elec, on.thermal.t_bat) == (t0, t0, t0, t0)
    assert on.heater == 1.0 and off.heater == 0.0
    assert on.battery.soc < off.battery.soc
    assert on.thermal.t_elec - t0 > off.thermal.t_elec - t0
    assert on.thermal.t_elec > t0
    # exactly the thermal model stepped once over THERMAL_EVERY steps with their mean powers
    span = THERMAL_EVERY * sim.dt
    for sysid, v, h in ((1, off, 0.0), (2, on, heater_w)):
        r = replica(sim)
        r.step(span, v.electronics_w, pack_j[sysid] / span, h)
        assert v.thermal.t_elec == pytest.approx(r.t_elec, abs=1e-9)
        assert v.thermal.t_bat == pytest.approx(r.t_bat, abs=1e-9)
        assert v.thermal.books.heater == pytest.approx(r.books.heater, rel=1e-9)
    assert on.thermal.books.heater == pytest.approx(sim.p["SIM_HEATER_EFF"] * heater_w * span, rel=1e-9)
    # and once more at the next multiple
    first = on.thermal.t_elec
    sim.step(THERMAL_EVERY - 1, controls)
    assert on.thermal.t_elec == first
    sim.step(1, controls)
    assert on.thermal.t_elec > first


def test_the_heater_duty_is_clamped_and_draws_in_proportion(sim):
    duties = [(0.4, 0.4), (1.6, 1.0), (-0.5, 0.0), (math.nan, 0.0), (math.inf, 0.0)]  # not finite: off
    sim.add(1, 0.0)
    for k in range(len(duties)):
        sim.add(k + 2, 2.0 * (k + 1))
    delivered = sim.step(2, {k + 2: aux(heater=duty) for k, (duty, _) in enumerate(duties)})
    for k, (duty, expected) in enumerate(duties):
        assert sim.vehicles[k + 2].heater == expected, duty
        assert delivered[k + 2] - delivered[1] == pytest.approx(expected * sim.p["SIM_HEATER_MAX"], rel=1e-9, abs=1e-9)


def test_the_sampler_draws_its_power_and_reads_the_pads_ground_close_below(sim):
    ref, v = sim.add(1, 0.0), sim.add(2, 2.0)
    controls = {2: aux(sampler=True)}
    sim.step(125, controls)  # settled on the pad
    delivered = sim.step(1, controls)
    assert delivered[2] - delivered[1] == pytest.approx(sim.p["SIM_SMP_W"], rel=1e-9)
    step = v.sense(sim.time_usec, sim.dt)
    assert step.ground is not None
    assert step.ground.ground == mav.SS_GROUND_PAD
    assert 0.0 <= step.ground.distance < 0.01
    assert ref.sense(sim.time_usec, sim.dt).ground is None  # its sampler is off
    assert all(s.ground is None for s in sim.sensed[1])
    # the reading goes out in the step's datagram
    back = decode_step(encode_step(Codec(251, 0), step))
    assert back.ground.ground == mav.SS_GROUND_PAD and back.ground.distance == pytest.approx(step.ground.distance, abs=1e-7)
    # powered off, no reading
    sim.step(1, {2: aux(sampler=False)})
    assert v.sense(sim.time_usec, sim.dt).ground is None


def test_the_samplers_heat_is_the_electronics_cavitys(sim):
    ref, v = sim.add(1, 0.0), sim.add(2, 2.0)
    sim.step(THERMAL_EVERY, {2: aux(sampler=True)})
    assert v.thermal.books.electronics - ref.thermal.books.electronics == pytest.approx(
        sim.p["SIM_SMP_W"] * THERMAL_EVERY * sim.dt, rel=1e-9)
    assert v.thermal.t_elec > ref.thermal.t_elec


def test_beyond_the_pad_the_sampler_reads_the_ground_map(sim):
    east, north = 100.0, 100.0
    v = sim.add(1, east, north)
    sim.step(50, {1: aux(sampler=True)})
    step = v.sense(sim.time_usec, sim.dt)
    pos = v.state[0]
    assert step.ground.ground == sim.scene.ground.kind_at(pos[0], pos[1]) != mav.SS_GROUND_PAD
    assert step.ground.distance < 0.05


def test_in_a_bay_the_charger_carries_the_loads_and_charges_the_battery(sim):
    v = sim.add(1, 0.0)
    bays = build_homebase(sim.world, sim.scene.terrain, int(sim.p["SIM_HB_BAYS"]), sim.p["SIM_HB_BAY_R"],
                          sim.af.size[2] / 2)
    bay = bays[0]
    bay.latch(v.sysid)
    bay.granted_now = 500.0  # far above what it needs
    v.bay = bay
    limits = charger_limits(sim.p)
    soc0 = v.battery.soc
    n = 2 * THERMAL_EVERY
    sim.step(n, {1: aux(heater=1.0)})
    assert v.battery.current == pytest.approx(-limits.cc_a)  # charging, constant current
    assert v.battery.soc > soc0
    books = bay.books
    assert books.taken > 0.0 and books.stored > 0.0 and books.pack_heat > 0.0
    loads = v.electronics_w + sim.p["SIM_HEATER_MAX"]
    assert books.loads == pytest.approx(loads * n * sim.dt, rel=1e-9)
    assert abs(books.residual) <= 1e-9 * books.taken
    assert bay.flow is not None and not bay.full
    assert bay.flow.input_w == pytest.approx(loads / limits.efficiency + (v.battery.open_circuit_voltage + limits.cc_a *
                                             v.battery.r) * limits.cc_a / limits.efficiency, rel=1e-5)
    taken = books.taken
    sim.step(1, {1: aux(heater=1.0)})
    assert bay.books.taken > taken  # the books grow with the charge
    readings = [s.battery for s in sim.sensed[1] if s.battery is not None]
    assert readings[-1].current_a == pytest.approx(-limits.cc_a)  # BATTERY_STATUS reads the charge


def test_a_bay_with_no_grant_leaves_the_battery_to_carry_the_loads(sim):
    v = sim.add(1, 0.0)
    bay = build_homebase(sim.world, sim.scene.terrain, 1, sim.p["SIM_HB_BAY_R"], sim.af.size[2] / 2)[0]
    bay.latch(v.sysid)
    v.bay = bay
    soc0 = v.battery.soc
    delivered = sim.step(10)
    assert v.battery.current > 0.0 and v.battery.soc < soc0
    assert delivered[1] == pytest.approx(v.electronics_w, rel=1e-9)
    assert bay.books.taken == 0.0 and bay.books.stored == 0.0


def test_docked_in_a_bay_the_cavity_exchanges_heat_with_the_lander(sim):
    alone, docked = sim.add(1, 0.0), sim.add(2, 2.0)
    bay = build_homebase(sim.world, sim.scene.terrain, 1, sim.p["SIM_HB_BAY_R"], sim.af.size[2] / 2)[0]
    bay.latch(2)
    bay.granted_now = 0.0
    docked.bay = bay
    sim.step(THERMAL_EVERY)
    assert docked.thermal.books.bay_in > 0.0 and alone.thermal.books.bay_in == 0.0  # the lander (293 K) is warmer
    assert docked.thermal.t_elec > alone.thermal.t_elec


def test_the_sensors_temperatures_are_the_thermal_models(sim):
    v = sim.add(1, 0.0)
    step = v.sense(0, sim.dt)
    inside_c = sim.p["SIM_T_INSIDE"] - KELVIN
    assert inside_c == pytest.approx(0.0, abs=1e-9)  # about 0 C at the start
    assert step.imu.temperature_c == pytest.approx(inside_c, abs=1e-9)
    assert step.battery is not None and step.battery.temperature_c == pytest.approx(inside_c, abs=1e-9)
    back = decode_step(encode_step(Codec(251, 0), step))
    assert back.imu.temperature_c == pytest.approx(inside_c, abs=1e-6)  # HIL_SENSOR
    assert back.battery.temperature_c == pytest.approx(inside_c, abs=0.01)  # BATTERY_STATUS, cdegC
    # a cold Cobot reads cold, the electronics and the battery each their own
    v.thermal = CobotThermal(ThermalSpec.from_params(sim.p), 250.0)
    v.thermal.t_bat = 240.0
    t = int(1e6 / sim.p["SIM_NAV_RATE"]) + sim.dt_usec  # a battery reading is due
    step = v.sense(t, sim.dt)
    assert step.imu.temperature_c == pytest.approx(250.0 - KELVIN, abs=1e-9)
    assert step.battery is not None and step.battery.temperature_c == pytest.approx(240.0 - KELVIN, abs=1e-9)
    back = decode_step(encode_step(Codec(251, 0), step))
    assert back.imu.temperature_c == pytest.approx(250.0 - KELVIN, abs=1e-4)
    assert back.battery.temperature_c == pytest.approx(240.0 - KELVIN, abs=0.01)


def test_heated_the_readings_follow_the_thermal_model(sim):
    v = sim.add(1, 0.0)
    sim.step(10 * THERMAL_EVERY, {1: aux(heater=1.0)})
    step = v.sense(sim.time_usec, sim.dt)
    assert step.imu.temperature_c == pytest.approx(v.thermal.t_elec - KELVIN, abs=1e-12)
    assert step.imu.temperature_c > 0.0
    last = [s.battery for s in sim.sensed[1] if s.battery is not None][-1]
    assert last.temperature_c > 0.0  # the battery warms through the cavity


def test_the_auxiliary_outputs_work_disarmed_and_leave_the_motors_off(sim):
    v = sim.add(1, 0.0)
    v.set_controls([1.0, 1.0, 1.0, 1.0] + aux(heater=0.5, sampler=True, pem=True)[4:], False)
    assert v.controls == [0.0] * 4 and not v.armed
    assert v.heater == 0.5 and v.sampler_on and v.pem_powered
    v.set_controls(aux(), False)
    assert v.heater == 0.0 and not v.sampler_on and not v.pem_powered


def test_the_auxiliary_outputs_from_the_wire_drive_the_vehicle(sim):
    """HIL_ACTUATOR_CONTROLS as the flight software's host sends it and the bridge decodes it."""
    v = sim.add(1, 0.0)
    frame = encode_actuators(Codec(1, 1), 4000, [0.0] * 4, False, pem_powered=True, heater=0.3, sampler=True)
    (sysid, _, controls, armed), = actuator_answers(frame)[0]
    v.set_controls(controls, armed)
    assert sysid == 1 and v.pem_powered and v.sampler_on and v.heater == pytest.approx(0.3, rel=1e-6)
    sim.add(2, 2.0)  # all off
    delivered = sim.step(1, {1: controls})
    expected = v.pem_w + sim.p["SIM_SMP_W"] + v.heater * sim.p["SIM_HEATER_MAX"]
    assert delivered[1] - delivered[2] == pytest.approx(expected, rel=1e-9)


def test_a_top_up_after_the_pack_drained_is_not_reported_full(sim):
    """The bay's `full` (SS_BAY_SENSE) must say whether the charge is at the cut-off now: the
    Home-base (fsw/homebase/bays.py) reads it as a level and tops up a latched Cobot whose battery
    its loads drained since its charge ended; a `full` that stays set ends every top-up at once."""
    v = sim.add(1, 0.0, soc=0.99)
    bay = build_homebase(sim.world, sim.scene.terrain, 1, sim.p["SIM_HB_BAY_R"], sim.af.size[2] / 2)[0]
    bay.latch(v.sysid)
    v.bay = bay
    limits = charger_limits(sim.p)
    dt = 1.0  # disarmed on the ground: the loads and the charge only (the motors stay off)
    bay.granted_now = 500.0
    for _ in range(3600):
        v.apply_controls(dt)
        if bay.flow.full:
            break
    assert bay.flow.full and bay.full  # the charge ended at the cut-off
    bay.granted_now = 0.0  # the Home-base stops the charger: the loads drain the battery
    for _ in range(300):
        v.apply_controls(dt)
    assert v.battery.current > 0.0 and v.battery.charge_need_w(limits) > 0.0  # below the cut-off again
    bay.granted_now = 500.0  # a top-up
    v.apply_controls(dt)
    assert v.battery.current < 0.0 and not bay.flow.full  # it charges again
    assert not bay.full  # so the bay must not report the charge ended
