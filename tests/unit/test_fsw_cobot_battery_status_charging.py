"""A Cobot's BATTERY_STATUS while charging (the estimator's `charging`, the current's sign, -1 cA
avoided, the pack's temperature, the charge consumed counted from full) and while discharging (the
level's charge_state), SS_THERMAL_STATUS from the bus's `thermal` topic, all decoded from the
bytes the telemetry sends; and, on a real FlightSoftware over a real SimVehicle, the thermal
control reading the simulator's temperatures and heating a cavity that starts below its set-point."""

import math

import pytest

from fsw.cobot.power import CHARGING_A, BatteryEstimator
from fsw.cobot.telemetry import Telemetry
from fsw.cobot.topics import Battery, CobotBus, ThermalState
from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, Codec, DatagramParser, mav
from hil.contract import BatteryReading, ImuSample, SensorStep, TruthState
from sim_bridge.vehicle import KELVIN
from tests.closed_loop import ClosedLoop

SYSID = 1
BATTERY, THERMAL = mav.MAVLINK_MSG_ID_BATTERY_STATUS, mav.MAVLINK_MSG_ID_SS_THERMAL_STATUS
OK, LOW, CRITICAL, EMERGENCY, CHARGING = (
    mav.MAV_BATTERY_CHARGE_STATE_OK, mav.MAV_BATTERY_CHARGE_STATE_LOW, mav.MAV_BATTERY_CHARGE_STATE_CRITICAL,
    mav.MAV_BATTERY_CHARGE_STATE_EMERGENCY, mav.MAV_BATTERY_CHARGE_STATE_CHARGING)
INT16_MAX = 32767


class Rig:
    """A Cobot's Telemetry on its own bus; what it sends, encoded and parsed back."""

    def __init__(self, params, bus=None):
        self.params = params
        self.bus = bus if bus is not None else CobotBus()
        self.codec = Codec(SYSID, mav.MAV_COMP_ID_AUTOPILOT1)
        self.parser = DatagramParser()
        self.sent = []
        self.telemetry = Telemetry(SYSID, self.codec, self.bus, params, self._send)

    def _send(self, built):
        if built is None:  # nothing to send yet, as the endpoint skips it
            return
        data = built if isinstance(built, bytes) else self.codec.encode(built)
        self.sent += self.parser.parse(data)

    def request(self, mid):
        before = len(self.sent)
        answer = self.telemetry.request_message(mid)
        if answer.result != RESULT_ACCEPTED:
            return answer
        [msg] = self.sent[before:]
        assert msg.get_msgId() == mid and msg.get_srcSystem() == SYSID
        return msg

    def battery(self, battery):
        self.bus.battery.publish(battery)
        return self.request(BATTERY)


@pytest.fixture
def rig(params):
    return Rig(params)


def pack(current, remaining=0.6, warning=OK, temperature=18.25, charging=None, voltage=12.3, consumed=0.0):
    return Battery(voltage, current, consumed, remaining, warning, temperature,
                   current < -CHARGING_A if charging is None else charging)


# --- BATTERY_STATUS -------------------------------------------------------------------------------
def test_a_charging_pack(rig, params):
    b = rig.battery(pack(-2.5, remaining=0.6, temperature=18.25, consumed=-120.0))
    assert b.charge_state == CHARGING
    assert b.current_battery == -250  # cA, negative: into the pack
    assert b.temperature == 1825  # cdegC
    assert b.current_consumed == round(params["BAT1_CAPACITY"] * (1.0 - 0.6)) == 880  # from full, not since boot
    assert b.battery_remaining == 60
    assert list(b.voltages) == [4100] * 3 + [65535] * 7
    assert b.energy_consumed == -1
    assert b.battery_function == mav.MAV_BATTERY_FUNCTION_ALL and b.type == mav.MAV_BATTERY_TYPE_LION


@pytest.mark.parametrize("current, cA", [(-0.01, -2), (-0.012, -2), (-0.008, -2), (-0.02, -2), (-0.03, -3),
                                         (0.01, 1), (0.0, 0), (-0.004, 0)])
def test_a_current_of_minus_one_centiampere_is_never_sent(rig, current, cA):
    """-1 cA is BATTERY_STATUS's "not measured": a charge's last 10 mA goes out as 20."""
    assert rig.battery(pack(current)).current_battery == cA


@pytest.mark.parametrize("current, cA", [(-400.0, -32768), (400.0, 32767), (-327.68, -32768), (327.67, 32767)])
def test_the_current_is_held_within_its_field(rig, current, cA):
    assert rig.battery(pack(current)).current_battery == cA


@pytest.mark.parametrize("temperature, cdeg", [(0.0, 0), (-179.0, -17900), (-0.004, 0), (21.456, 2146),
                                               (400.0, 32766), (-400.0, -32767), (math.nan, INT16_MAX)])
def test_the_temperature_in_centidegrees_or_int16_max_unknown(rig, temperature, cdeg):
    assert rig.battery(pack(1.0, temperature=temperature)).temperature == cdeg


@pytest.mark.parametrize("remaining, consumed", [(1.0, 0), (0.0, 2200), (0.25, 1650), (0.999, 2), (-1.0, -1)])
def test_the_charge_consumed_is_counted_from_full(rig, remaining, consumed):
    b = rig.battery(pack(-3.0, remaining=remaining, consumed=-5000.0))
    assert b.current_consumed == consumed
    assert b.battery_remaining == (round(remaining * 100) if remaining >= 0 else -1)


def test_the_charge_consumed_follows_the_capacity(rig, params):
    params.set("BAT1_CAPACITY", 5000.0)
    assert rig.battery(pack(-3.0, remaining=0.5)).current_consumed == 2500


@pytest.mark.parametrize("capacity", [-1.0, 0.0])
def test_without_a_capacity_no_charge_consumed_is_claimed(rig, params, capacity):
    """BAT1_CAPACITY -1 (PX4's "unknown") or 0: the estimator goes by the voltage alone, and
    "consumed from full" has no capacity to count in; -1 says the field is not provided."""
    params.set("BAT1_CAPACITY", capacity)
    assert rig.battery(pack(2.0, remaining=0.5)).current_consumed == -1  # not 0: "nothing consumed" at half


@pytest.mark.parametrize("warning", [OK, LOW, CRITICAL, EMERGENCY])
def test_a_discharging_pack_reports_its_level(rig, warning):
    b = rig.battery(pack(3.2, remaining=0.1, warning=warning))
    assert b.charge_state == warning and b.current_battery == 320


@pytest.mark.parametrize("warning", [LOW, CRITICAL, EMERGENCY])
def test_a_charging_pack_reports_charging_whatever_its_level(rig, warning):
    battery = pack(-4.0, remaining=0.04, warning=warning)
    assert rig.battery(battery).charge_state == CHARGING
    assert rig.bus.battery.latest.warning == warning  # what the failsafe reads stays the level's


def test_no_battery_data_no_message(rig):
    answer = rig.request(BATTERY)
    assert answer.result == RESULT_DENIED and rig.sent == []


def test_the_estimators_charge_through_to_the_message(params, rig):
    """From the readings: a charge's current counts back in, charging beyond CHARGING_A, a trickle not."""
    est = BatteryEstimator(params)
    est.update(0, BatteryReading(3 * 3.9, 0.0, 4.0))
    start = est.state.remaining
    charging_v = 3 * 3.9 + 5.0 * params["BAT1_R_INTERNAL"]  # the terminals above the cells' by I R while charging
    for k in range(1, 101):  # 10 s at -5 A
        est.update(k * 100_000, BatteryReading(charging_v, -5.0, 4.0))
    b = est.state
    assert b.charging and b.current == -5.0 and b.temperature == 4.0
    assert b.consumed_mah == pytest.approx(-5.0 * 10.0 / 3.6, rel=1e-6)  # since boot, negative: charged in
    assert b.remaining > start
    msg = rig.battery(b)
    assert msg.charge_state == CHARGING and msg.current_battery == -500 and msg.temperature == 400
    assert msg.current_consumed == round(params["BAT1_CAPACITY"] * (1.0 - b.remaining))

    est.update(10_100_000, BatteryReading(3 * 3.9 + 0.01 * params["BAT1_R_INTERNAL"], -0.01, 4.0))  # the charge tapered to a trickle
    b = est.state
    assert not b.charging
    msg = rig.battery(b)
    assert msg.charge_state == b.warning == OK and msg.current_battery == -2


def test_the_estimators_remaining_never_exceeds_full(params):
    est = BatteryEstimator(params)
    est.update(0, BatteryReading(3 * 4.1, 0.0, 10.0))
    assert est.state.remaining == 1.0
    charging_v = 3 * 4.1 + 20.0 * params["BAT1_R_INTERNAL"]  # a full pack's terminals at 20 A in
    for k in range(1, 50):
        est.update(k * 100_000, BatteryReading(charging_v, -20.0, 10.0))
        assert est.state.remaining <= 1.0
    assert est.state.remaining == 1.0 and est.state.charging


# --- SS_THERMAL_STATUS ----------------------------------------------------------------------------
LEVEL = TruthState((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), -14.5, -40.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def sensed(time_usec, electronics_c=0.0):
    return SensorStep(time_usec, ImuSample((0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4), 1467.0, 0.0,
                                           electronics_c), LEVEL, None, None)


def test_the_thermal_status_carries_the_thermal_topic(rig, params):
    assert rig.request(THERMAL).result == RESULT_DENIED  # nothing yet
    rig.bus.sensors.publish(sensed(12_340_000))
    rig.bus.thermal.publish(ThermalState(3.5, -2.25, 0.4, False))
    t = rig.request(THERMAL)
    assert t.time_usec == 12_340_000
    assert (t.electronics_temp, t.battery_temp) == (3.5, -2.25)
    assert t.heater_duty == pytest.approx(0.4) and t.heater_power == pytest.approx(0.4 * params["SS_HTR_MAX"])
    assert t.cold == 0
    rig.bus.thermal.publish(ThermalState(-12.0, math.nan, 1.0, True))
    t = rig.request(THERMAL)
    assert t.cold == 1 and t.heater_power == pytest.approx(params["SS_HTR_MAX"]) and math.isnan(t.battery_temp)


def test_the_thermal_status_streams_once_a_second(rig):
    rig.bus.sensors.publish(sensed(0))
    rig.bus.thermal.publish(ThermalState(1.0, 1.0, 0.5, False))
    for k in range(0, 50):  # 5 s at 10 Hz
        rig.telemetry.run_streams(k * 100_000)
    times = [m for m in rig.sent if m.get_msgId() == THERMAL]
    assert len(times) == 5


# --- closed loop: a real FlightSoftware on a real SimVehicle --------------------------------------
@pytest.fixture(scope="module")
def ground():
    """Four seconds on the ground; the loop left as it ended."""
    cl = ClosedLoop()
    try:
        cl.run(4.0)
        yield cl
    finally:
        cl.close()


def test_on_the_ground_the_thermal_control_reads_the_simulators_temperatures(ground, params):
    thermal = ground.fsw.bus.thermal.latest
    assert thermal is not None
    sim = ground.vehicle.thermal
    assert thermal.electronics_c == pytest.approx(sim.t_elec - KELVIN, abs=0.05)
    assert thermal.battery_c == pytest.approx(sim.t_bat - KELVIN, abs=0.05)
    assert thermal.electronics_c == pytest.approx(0.0, abs=1.0)  # about 0 C at the start (SIM_T_INSIDE)
    assert thermal.battery_c == pytest.approx(0.0, abs=1.0)
    assert params["SS_HTR_TEMP"] == 5.0
    assert thermal.duty > 0.0  # below the set-point: heating
    assert thermal.duty == 1.0  # 5 K below at 0.5/K: full duty
    assert ground.fsw.heater_duty() == thermal.duty
    assert thermal.cold is False and ground.fsw.commander.flags.too_cold is False
    [module] = [row.module for row in ground.fsw.schedule.rows if row.module.name == "thermal_control"]
    # saturated at full duty from the start: conditional integration has integrated nothing
    assert module.thermostat.integral == 0.0


def test_on_the_ground_the_telemetry_reports_the_pack_and_the_heater(ground):
    rig = Rig(ground.fsw_params, ground.fsw.bus)
    b = rig.request(BATTERY)
    battery = ground.fsw.bus.battery.latest
    assert not battery.charging and b.charge_state == OK  # on its own battery, discharging
    assert b.current_battery == round(battery.current * 100) > 0
    assert b.temperature == round(battery.temperature * 100)
    assert abs(b.temperature) < 100
    t = rig.request(THERMAL)
    assert t.heater_duty == 1.0 and t.heater_power == pytest.approx(ground.fsw_params["SS_HTR_MAX"])
    assert t.electronics_temp == pytest.approx(ground.fsw.bus.thermal.latest.electronics_c, abs=1e-5)
    assert t.time_usec == ground.fsw.bus.now


def test_the_closed_loop_gives_the_simulated_cobot_its_heaters_duty(ground):
    """As the swarm does (fsw/cobot/node.py, the heater's channel of HIL_ACTUATOR_CONTROLS) and the pair
    loop (tests/pair_loop.py): the simulator's heater runs at the duty the flight software commands."""
    assert ground.fsw.heater_duty() == 1.0
    assert ground.vehicle.heater == ground.fsw.heater_duty()
