"""Airframe model derived from the simulator parameters."""

import math

import pytest

from fsw.core.params import ParamStore
from sim_bridge.airframe import Airframe, avionics_power, heater_power
from sim_bridge.params import ALL


@pytest.fixture
def params():
    return ParamStore(ALL)


@pytest.fixture
def af(params):
    return Airframe.from_params(params)


def test_k_t_linear_in_rho(params):
    base = Airframe.from_params(params).k_t
    for rho in (1.225, 2.7, 10.8):
        params.set("SIM_RHO", rho)
        assert Airframe.from_params(params).k_t == pytest.approx(base * rho / 5.4, rel=1e-12)


def test_k_t_formula(af, params):
    d = params["SIM_PROP_D"]
    assert af.k_t == pytest.approx(params["SIM_PROP_CT"] * params["SIM_RHO"] * d ** 4 / (2 * math.pi) ** 2)
    assert af.disk_area == pytest.approx(math.pi * d * d / 4)


def test_k_tau_from_momentum_theory(af, params):
    rho = params["SIM_RHO"]
    assert af.k_tau == pytest.approx(math.sqrt(af.k_t / (2 * rho * af.disk_area)) / params["SIM_ETA_P"])
    # the flight software's rotor moment coefficient is this k_tau
    from fsw.cobot.params import ALL as FSW
    km = abs(ParamStore(FSW)["CA_ROTOR0_KM"])
    assert af.k_tau == pytest.approx(km, rel=0.01)


def test_rotor_layout_matches_report(af, params):
    c = params["SIM_ARM_C"]
    assert af.rotor_xy == ((-c, c), (-c, -c), (c, -c), (c, c))
    assert af.spin == (-1, 1, -1, 1)
    from fsw.cobot.control.allocation import rotors
    from fsw.cobot.params import ALL as FSW
    for (x, y, km), (ax, ay), spin in zip(rotors(ParamStore(FSW)), af.rotor_xy, af.spin):
        assert (x, y) == pytest.approx((ax, ay))
        assert math.copysign(1, km) == spin


def test_max_thrust_on_titan(af):
    f = af.max_thrust(11.1)
    assert 10.0 < f < 30.0
    # thrust to weight near 50 on Titan with four rotors
    assert 4 * f / (af.mass * 1.352) > 30


def test_motor_speed(af):
    assert af.motor_speed(0.0, 12.0) == 0.0
    assert af.motor_speed(0.5, 0.0) == 0.0
    assert af.motor_speed(2.0, 12.0) == af.motor_speed(1.0, 12.0)
    w = af.motor_speed(0.6, 11.1)
    # steady state: motor torque equals propeller load torque
    motor_torque = af.kt_motor * (0.6 * 11.1 - af.kt_motor * w) / af.r_motor
    assert motor_torque == pytest.approx(af.k_tau * af.k_t * w * w, rel=1e-9)
    # below the no-load speed Kv * V
    assert w < 0.6 * 11.1 / af.kt_motor
    assert af.motor_speed(0.3, 11.1) < w < af.motor_speed(0.9, 11.1)
    assert af.max_thrust(10.0) < af.max_thrust(12.6)


def test_drag_area(af, params):
    h, l, w = params["SIM_DRAG_H"], params["SIM_DRAG_L"], params["SIM_DRAG_W"]
    assert af.drag_area(0.0) == pytest.approx(h * w)
    assert af.drag_area(1.0) == pytest.approx(2 * l * w)
    assert af.drag_area(-1.0) == pytest.approx(2 * l * w)
    s = math.sin(math.radians(30))
    assert af.drag_area(s) == pytest.approx((h * math.cos(math.radians(30)) + 2 * l * s) * w)


def test_rotor_power_hover(af, params):
    assert af.rotor_power(0.0, 0.0, 0.0) == 0.0
    f = 1.1 * 1.352 / 4
    vh = math.sqrt(f / (2 * params["SIM_RHO"] * af.disk_area))
    assert af.rotor_power(f, 0.0, 0.0) == pytest.approx(f * vh / af.eta, rel=1e-3)
    # edgewise flight lowers the induced power; climbing raises the total
    assert af.rotor_power(f, 0.0, 3.0) < af.rotor_power(f, 0.0, 0.0)
    assert af.rotor_power(f, 1.0, 0.0) > af.rotor_power(f, 0.0, 0.0)


def test_heater_power_independent(params):
    k, r1 = 0.004, 0.1
    r2 = r1 + 0.01
    dt = 273.15 - 94.0
    expected = 4 * math.pi * k * r1 * r2 * dt / (r2 - r1) / 0.95
    assert heater_power(params) == pytest.approx(expected, rel=1e-12)
    assert 5 < heater_power(params) < 20  # about 10 W for the baseline shell


def test_heater_power_scales(params):
    base = heater_power(params)
    params.set("SIM_INS_THICK", 0.02)
    thicker = heater_power(params)
    assert thicker < base
    params.set("SIM_T_INSIDE", 200.0)
    params.set("SIM_T_SURF", 250.0)  # warmer outside than in: no heating
    assert heater_power(params) == 0.0


def test_avionics_power(params):
    loads = 1.0 + 0.1 + 1.0 + 3.0 + 1.0 + 4.0
    assert avionics_power(params) == pytest.approx(loads + heater_power(params))
