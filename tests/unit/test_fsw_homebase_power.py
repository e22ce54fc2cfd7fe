"""Home-base power: the MSRG against the report, the books at every step, the battery covering
peaks and never below empty, the grants' order, partial grants for the bays only, bad input."""

import random

import pytest

from fsw.core.params import ParamStore
from fsw.homebase.power import PARAMS, SECONDS_PER_YEAR, HomebasePower

DT = 10.0
HOUR = 3600.0


def watts(value):
    """A power to 1e-5 of it: the MSRG loses about that share of its power in a test's hours (1.2 %/yr)."""
    return pytest.approx(value, rel=1e-5)


def model(bays=4, soc=1.0, **values):
    store = ParamStore(PARAMS)
    for name, value in values.items():
        store.set(name, value)
    return store, HomebasePower(store, bays, soc)


def run(power, seconds, dt=DT):
    """Step `power` from its time for `seconds`, checking its books at every step; every step's snapshot."""
    t = power.total
    energy0 = power.energy_j - (t.battery_in_j - t.battery_out_j - t.battery_loss_j)
    snaps = []
    for _ in range(round(seconds / dt)):
        snaps.append(power.step(power.t_s, dt))
        check_books(power, energy0)
    return snaps


def test_the_supply_is_the_reports_at_the_beginning_of_life_and_after_17_years():
    assert model()[1].step(0.0, DT).supply_w == pytest.approx(369.0, abs=1e-9)
    assert model(SS_HB_MSN_YEAR=17.0)[1].step(0.0, DT).supply_w == pytest.approx(303.0, rel=1e-9)
    assert model()[1].supply_w(17 * SECONDS_PER_YEAR) == pytest.approx(303.0, rel=1e-9)  # the run's own time ages it
    assert 303.0 < model(SS_HB_MSN_YEAR=8.5)[1].supply_w(0.0) < (369.0 + 303.0) / 2  # exponential, below the chord


def test_the_battery_holds_its_mass_times_its_specific_energy():
    assert model()[1].step(0.0, DT).battery_wh == pytest.approx(11.4 * 150.0)
    assert model(SS_HB_BAT_SPEC=200.0, soc=0.5)[1].snapshot().battery_wh == pytest.approx(11.4 * 200.0 / 2)


def test_with_nothing_asked_the_surplus_charges_the_battery_and_the_rest_is_shunted():
    _, full = model()
    s = full.step(0.0, DT)
    assert s.fixed_w == 15.0 and s.battery_w == 0.0 and s.shunted_w == pytest.approx(369.0 - 15.0)
    _, half = model(soc=0.5)
    before = half.energy_j
    s = half.step(0.0, DT)
    assert s.battery_w == pytest.approx(354.0) and s.shunted_w == pytest.approx(0.0)
    assert half.energy_j - before == pytest.approx(354.0 * 0.95 * DT)


def check_books(power, energy0):
    step, total = power.last, power.total
    scale = max(total.supply_j, 1.0)  # rounding grows with the sums
    assert abs(step.imbalance_j()) <= 1e-9 * max(step.supply_j, 1.0)
    assert abs(total.imbalance_j()) <= 1e-9 * scale
    stored = total.battery_in_j - total.battery_out_j - total.battery_loss_j
    assert abs(power.energy_j - energy0 - stored) <= 1e-9 * scale
    assert 0.0 <= power.energy_j <= power.capacity_j
    assert min(step.battery_in_j, step.battery_out_j, step.shunted_j, step.charging_j) >= 0.0
    assert not (step.battery_out_j > 0.0 and step.shunted_j > 1e-9)  # never shunt while the battery gives
    assert abs(sum(power.bay_j) - total.charging_j) <= 1e-9 * scale


def random_action(rng, power, store, serial):
    roll = rng.random()
    if roll < 0.3:
        power.request_charge(rng.randrange(power.bays), rng.uniform(0.0, 400.0))
    elif roll < 0.4 and power.asks:
        power.release_charge(rng.choice(list(power.asks)))
    elif roll < 0.55:
        instrument = "SS_HB_P_GC" if rng.random() < 0.5 else "SS_HB_P_PIXL"
        power.request_lab(f"run-{serial}", store[instrument], rng.uniform(60.0, 1800.0))
    elif roll < 0.6 and power.lab:
        power.release_lab(rng.choice(power.lab).rid)


def test_the_books_balance_at_every_step_of_a_long_random_scenario():
    rng = random.Random(11)
    store, power = model(bays=4, soc=0.3, SS_HB_MSRG_BOL=200.0, SS_HB_BAT_MASS=1.0, SS_HB_BAT_RSV=0.0)
    energy0, seen, started = power.energy_j, set(), set()
    for serial in range(3000):
        if rng.random() < 0.2:
            random_action(rng, power, store, serial)
        s = power.step(power.t_s, rng.uniform(1.0, 60.0))
        check_books(power, energy0)
        assert all(g <= a + 1e-12 for g, a in zip(s.charging_w, s.charge_asked_w, strict=True))
        running = [r.running for r in s.lab]
        assert running == sorted(running, reverse=True)  # strict FIFO: running runs, then the waiting ones
        assert all(r.running for r in s.lab if r.rid in started)  # a run keeps its power to its end
        started |= {r.rid for r in s.lab if r.running}
        seen |= {"discharge" if s.battery_w < 0 else "charge" if s.battery_w > 0 else "idle"}
        seen |= {"shunt"} if s.shunted_w > 0 else set()
        seen |= {"waiting"} if not all(running) else set()
        seen |= {"partial"} if any(0 < g < a for g, a in zip(s.charging_w, s.charge_asked_w, strict=True)) else set()
        seen |= {"empty"} if power.energy_j < 1.0 else set()
    assert {"discharge", "charge", "shunt", "waiting", "partial", "empty"} <= seen  # the scenario saw every case


def test_the_battery_covers_a_chromatograph_run_above_the_supply_and_recharges_after():
    store, power = model(bays=1, SS_HB_MSRG_BOL=123.0)  # four of the six modules lost: 123 W < 15 + 170 W
    full = power.energy_j
    power.request_lab("gc", store["SS_HB_P_GC"], HOUR)
    during = run(power, HOUR)
    assert all(s.lab_w == pytest.approx(170.0) for s in during)
    assert all(s.battery_w == watts(123.0 - 185.0) for s in during)
    assert during[-1].lab_done == ("gc",) and during[-1].lab == ()
    assert full - power.energy_j == watts(62.0 * HOUR / 0.95)
    after = run(power, HOUR)
    assert after[0].lab_w == 0.0 and after[0].battery_w == watts(123.0 - 15.0)
    assert power.energy_j == pytest.approx(full)  # 65 Wh back at 108 W x 0.95 in under an hour
    assert after[-1].battery_w == 0.0 and after[-1].shunted_w == watts(108.0)


def test_a_run_that_would_drain_the_battery_waits_until_it_has_the_energy():
    store, power = model(bays=1, soc=0.3, SS_HB_MSRG_BOL=123.0)  # 513 Wh; the run needs 62 W x 10 h / 0.95
    power.request_lab("gc", store["SS_HB_P_GC"], 10 * HOUR)
    power.request_charge(0, 50.0)
    waited = run(power, 2 * HOUR, dt=60.0)
    started = next(i for i, s in enumerate(waited) if s.lab_w > 0)
    assert started > 60
    for s in waited[:started]:
        assert s.lab_w == 0.0 and not s.lab[0].running
        assert s.charging_w == (0.0,)  # above its reserve, the battery still fills first for the waiting run
        assert s.battery_w == watts(108.0)

    def need_j(t_s):  # the fixed loads and the run less the supply at the run's end, for 10 h
        return (185.0 - power.supply_w(t_s + 10 * HOUR)) * 10 * HOUR / 0.95

    refused, admitted = waited[started - 2], waited[started - 1]  # the energies at the two steps' starts
    assert refused.battery_wh * 3600 < need_j(refused.time_s) and need_j(admitted.time_s) <= admitted.battery_wh * 3600
    rest = run(power, 10 * HOUR, dt=60.0)
    assert 0.0 <= min(s.battery_wh for s in rest) < 1.0  # nearly empty, never below
    assert all(s.charging_w == (0.0,) for s in rest if s.lab)  # the run's energy is not the bays'
    assert [s.lab_done for s in rest if s.lab_done] == [("gc",)] and power.total.lab_j == pytest.approx(170.0 * 10 * HOUR)


@pytest.mark.parametrize("margin_j,starts", [(-100.0, False), (100.0, True)])
def test_a_run_starts_only_with_the_energy_to_its_end_at_the_supplys_lowest(margin_j, starts):
    """With a fast decay the supply falls 0.03 W over the run: 500 J more than at its start."""
    length = 10 * HOUR
    store, probe = model(bays=0, SS_HB_MSRG_BOL=123.0, SS_HB_MSRG_DEC=0.2)
    need_j = (185.0 - probe.supply_w(length)) * length / 0.95
    assert need_j - (185.0 - probe.supply_w(0.0)) * length / 0.95 > 4 * abs(margin_j)
    _, power = model(bays=0, soc=(need_j + margin_j) / probe.capacity_j, SS_HB_MSRG_BOL=123.0, SS_HB_MSRG_DEC=0.2)
    power.request_lab("gc", store["SS_HB_P_GC"], length)
    assert (power.step(0.0, DT).lab_w > 0) == starts
    if starts:
        rest = run(power, length, dt=60.0)  # the books' check: the battery gave it all, never clamped at empty
        assert [s.lab_done for s in rest if s.lab_done] == [("gc",)] and 0.0 < min(s.battery_wh for s in rest) < 0.5


def test_the_bays_draw_the_battery_down_to_its_reserve_and_no_further():
    _, power = model(bays=1, SS_HB_MSN_YEAR=17.0, SS_HB_BAT_RSV=0.25)
    power.request_charge(0, 600.0)
    snaps = run(power, 6 * HOUR, dt=60.0)
    assert snaps[0].charging_w == (600.0,) and snaps[0].battery_w == watts(-(600.0 - 288.0))
    assert min(s.battery_soc for s in snaps) >= 0.25 - 1e-12
    assert snaps[-1].battery_soc == pytest.approx(0.25) and snaps[-1].charging_w == (watts(288.0),)


def test_the_battery_never_goes_below_empty_nor_gives_more_than_its_power_limit():
    _, power = model(bays=1, SS_HB_BAT_RSV=0.0)
    power.request_charge(0, 5000.0)
    snaps = run(power, 3 * HOUR, dt=60.0)
    assert snaps[0].charging_w == (watts(354.0 + 855.0),)  # the surplus and 0.5 C
    assert min(s.battery_wh for s in snaps) >= 0.0 and snaps[-1].battery_wh == 0.0
    assert snaps[-1].charging_w == (watts(354.0),)


def test_lab_runs_start_in_queue_order_and_one_that_waits_holds_the_rest():
    _, power = model(soc=0.0, SS_HB_BAT_RSV=0.0)  # no battery: 354 W for the lab
    for rid, asked in (("a", 170.0), ("b", 170.0), ("c", 25.0), ("d", 5.0)):
        power.request_lab(rid, asked, HOUR)
    s = power.step(0.0, DT)
    assert [(r.rid, r.running) for r in s.lab] == [("a", True), ("b", True), ("c", False), ("d", False)]
    assert s.lab_w == 340.0  # "d" would fit, but it waits behind "c"
    power.release_lab("a")
    s = power.step(power.t_s, DT)
    assert [(r.rid, r.running) for r in s.lab] == [("b", True), ("c", True), ("d", True)] and s.lab_w == 200.0


def test_the_bays_are_granted_in_request_order_and_may_get_part():
    _, power = model(SS_HB_BAT_RSV=1.0)  # the bays get the supply only: 354 W
    power.request_charge(2, 300.0)
    power.request_charge(0, 300.0)
    power.request_charge(3, 300.0)
    s = power.step(0.0, DT)
    assert s.charging_w == (pytest.approx(54.0), 0.0, 300.0, 0.0) and s.shunted_w == pytest.approx(0.0)
    power.request_charge(2, 100.0)  # tapering: the same place, a smaller ask
    s = power.step(power.t_s, DT)
    assert s.charging_w == (pytest.approx(254.0), 0.0, 100.0, 0.0)
    power.release_charge(2)
    s = power.step(power.t_s, DT)
    assert s.charging_w == (300.0, 0.0, 0.0, pytest.approx(54.0)) and s.charge_asked_w == (300.0, 0.0, 0.0, 300.0)


def test_the_lab_is_never_granted_part_of_what_it_asks():
    store, power = model(bays=1, soc=0.0, SS_HB_MSRG_BOL=123.0)
    power.request_lab("gc", store["SS_HB_P_GC"], HOUR)
    s = power.step(0.0, DT)
    assert s.lab_w == 0.0 and not s.lab[0].running
    assert s.battery_w == pytest.approx(108.0)  # what it could have had goes to the battery for it


def test_the_lab_takes_its_power_before_the_bays():
    store, power = model(bays=1, SS_HB_BAT_RSV=1.0)
    power.request_charge(0, 400.0)
    power.request_lab("gc", store["SS_HB_P_GC"], HOUR)
    s = power.step(0.0, DT)
    assert s.lab_w == 170.0 and s.charging_w == (pytest.approx(354.0 - 170.0),)


BAD = [
    ("negative charge", lambda p: p.request_charge(0, -1.0), "charge request must be a finite power"),
    ("not-a-number charge", lambda p: p.request_charge(0, float("nan")), "charge request must be a finite power"),
    ("bay past the last", lambda p: p.request_charge(4, 10.0), "unknown bay 4"),
    ("negative bay", lambda p: p.request_charge(-1, 10.0), "unknown bay -1"),
    ("bay not an integer", lambda p: p.request_charge(True, 10.0), "unknown bay True"),
    ("release an empty bay", lambda p: p.release_charge(3), "bay 3 has no charge request"),
    ("release an unknown bay", lambda p: p.release_charge(9), "unknown bay 9"),
    ("negative lab", lambda p: p.request_lab("x", -25.0, HOUR), "lab request must be a finite power"),
    ("no power for the lab", lambda p: p.request_lab("x", 0.0, HOUR), "asks for no power"),
    ("no duration", lambda p: p.request_lab("x", 25.0, 0.0), "duration must be positive"),
    ("duplicate lab id", lambda p: p.request_lab("gc", 25.0, HOUR), "'gc' is already in the queue"),
    ("a run no battery can carry", lambda p: p.request_lab("x", 2000.0, HOUR), "more than the supply and a full battery"),
    ("release an unknown run", lambda p: p.release_lab("nope"), "no lab request 'nope'"),
    ("a step of no time", lambda p: p.step(p.t_s, 0.0), "a step needs"),
    ("a step before time began", lambda p: p.step(-1.0, DT), "a step needs"),
]


def busy():
    store, power = model(soc=0.5)
    power.request_charge(1, 200.0)
    power.request_lab("gc", store["SS_HB_P_GC"], HOUR)
    power.request_lab("pixl", store["SS_HB_P_PIXL"], HOUR)
    power.step(0.0, DT)
    return power


@pytest.mark.parametrize("bad,reason", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_is_refused_with_its_reason_and_changes_nothing(bad, reason):
    power, twin = busy(), busy()
    before = power.snapshot()
    with pytest.raises(ValueError, match=reason):
        bad(power)
    assert power.snapshot() == before and power.asks == twin.asks and power.lab == twin.lab
    assert power.step(power.t_s, DT) == twin.step(twin.t_s, DT)


@pytest.mark.parametrize("args,reason", [(dict(bays=-1), "bay count"), (dict(soc=1.5), "state of charge"),
                                         (dict(SS_HB_MSRG_BOL=10.0), "fixed loads of 15 W exceed")],
                         ids=["negative bay count", "charge above full", "fixed loads above the supply"])
def test_a_model_that_cannot_be_is_refused(args, reason):
    with pytest.raises(ValueError, match=reason):
        model(**args)
