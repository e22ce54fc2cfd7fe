"""Body-rate PID: P on error, clamped I, D on the measurement."""

import pytest

from fsw.cobot.control.rate import I_FADE_RATE, RateController, RateGains
from fsw.cobot.control.rate import rate_gains
from fsw.cobot.params import ALL
from fsw.core.params import ParamStore

DT = 0.004


def ctl(p=(0.04, 0.04, 0.2), i=(0.0, 0.0, 0.0), d=(0.0, 0.0, 0.0), lim=(0.3, 0.3, 0.3)):
    return RateController(RateGains(p, i, d, lim))


def test_zero_error_zero_output():
    c = ctl(i=(0.1, 0.1, 0.1), d=(0.01, 0.01, 0.01))
    assert c.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT, True) == (0.0, 0.0, 0.0)


def test_proportional_per_axis():
    c = ctl(p=(0.04, 0.05, 0.2))
    out = c.update((0.1, 0.0, -0.2), (0.6, -1.0, 0.3), DT, True)
    assert out == pytest.approx((0.04 * 0.5, 0.05 * -1.0, 0.2 * 0.5))


def test_integral_accumulates_and_is_limited():
    c = ctl(p=(0, 0, 0), i=(0.5, 0.5, 0.5), lim=(0.1, 0.2, 0.3))
    fade = 1 - (1.0 / I_FADE_RATE) ** 2  # PX4's I-gain fade at a 1 rad/s error
    out = c.update((0, 0, 0), (1.0, -1.0, 1.0), DT, True)
    assert out == pytest.approx((fade * 0.5 * DT, -fade * 0.5 * DT, fade * 0.5 * DT))
    for _ in range(9):
        out = c.update((0, 0, 0), (1.0, -1.0, 1.0), DT, True)
    assert out == pytest.approx((10 * fade * 0.5 * DT, -10 * fade * 0.5 * DT, 10 * fade * 0.5 * DT))
    for _ in range(10_000):
        out = c.update((0, 0, 0), (1.0, -1.0, 1.0), DT, True)
    assert out == pytest.approx((0.1, -0.2, 0.3))
    assert c.integral == pytest.approx([0.1, -0.2, 0.3])
    # the opposite error unwinds it at once (no hidden windup beyond the limit)
    out = c.update((0, 0, 0), (-1.0, 1.0, -1.0), DT, True)
    assert out == pytest.approx((0.1 - fade * 0.5 * DT, -0.2 + fade * 0.5 * DT, 0.3 - fade * 0.5 * DT))


def test_integral_frozen_when_not_integrating():
    c = ctl(p=(0, 0, 0), i=(0.5, 0.5, 0.5))
    c.update((0, 0, 0), (1.0, 1.0, 1.0), DT, True)
    held = list(c.integral)
    out = c.update((0, 0, 0), (5.0, 5.0, 5.0), DT, False)
    assert c.integral == held
    assert out == pytest.approx(tuple(held))


def test_derivative_on_measurement_not_setpoint():
    c = ctl(p=(0, 0, 0), d=(0.01, 0.01, 0.01))
    assert c.update((0, 0, 0), (0, 0, 0), DT, True) == (0.0, 0.0, 0.0)  # first step: no derivative kick
    # a setpoint step gives no derivative kick
    assert c.update((0, 0, 0), (3.0, 3.0, 3.0), DT, True) == pytest.approx((0, 0, 0))
    # a measured rate increase is opposed
    out = c.update((0.1, -0.2, 0.0), (3.0, 3.0, 3.0), DT, True)
    assert out == pytest.approx((-0.01 * 0.1 / DT, 0.01 * 0.2 / DT, 0.0))


def test_reset():
    c = ctl(i=(0.5, 0.5, 0.5), d=(0.01, 0.01, 0.01))
    c.update((0.5, 0, 0), (1.0, 1.0, 1.0), DT, True)
    c.reset()
    assert c.integral == [0.0, 0.0, 0.0]
    # no derivative against the pre-reset measurement
    out = c.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT, True)
    assert out == (0.0, 0.0, 0.0)


def test_gains_from_params():
    p = ParamStore(ALL)
    g = rate_gains(p)
    assert g.p == (p["MC_ROLLRATE_P"], p["MC_PITCHRATE_P"], p["MC_YAWRATE_P"])
    assert g.i == (p["MC_ROLLRATE_I"], p["MC_PITCHRATE_I"], p["MC_YAWRATE_I"])
    assert g.d == (p["MC_ROLLRATE_D"], p["MC_PITCHRATE_D"], p["MC_YAWRATE_D"])
    assert g.int_lim == (p["MC_RR_INT_LIM"], p["MC_PR_INT_LIM"], p["MC_YR_INT_LIM"])


def test_titan_step_response_sign():
    c = RateController(rate_gains(ParamStore(ALL)))
    out = c.update((0, 0, 0), (1.0, -1.0, 0.5), DT, True)
    assert out[0] > 0 and out[1] < 0 and out[2] > 0


def test_integral_stops_growing_into_a_saturation():
    c = ctl(p=(0, 0, 0), i=(0.5, 0.5, 0.5))
    c.update((0, 0, 0), (1.0, -1.0, 1.0), DT, True, saturation=(1, -1, 0))
    assert c.integral[0] == 0.0 and c.integral[1] == 0.0 and c.integral[2] > 0.0
    c.update((0, 0, 0), (-1.0, 1.0, 1.0), DT, True, saturation=(1, -1, 0))  # unwinding is allowed
    assert c.integral[0] < 0.0 and c.integral[1] > 0.0


def test_integral_fades_out_with_a_huge_rate_error():
    c = ctl(p=(0, 0, 0), i=(0.5, 0.5, 0.5))
    c.update((0, 0, 0), (I_FADE_RATE, 0.0, 0.0), DT, True)
    assert c.integral[0] == pytest.approx(0.0)
