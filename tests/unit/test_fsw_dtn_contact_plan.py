"""The Earth link's contact plan: light time, passes, earliest arrival, pacing, the delay line."""

import pytest

from fsw.dtn.contact_plan import AU_M, ContactPlan, DelayLine, Pass, Transmitter, light_time_ms

HOUR_MS = 3_600_000


def test_the_light_time_to_saturn_is_over_an_hour_and_never_early():
    assert light_time_ms(AU_M) == 499_005  # 499.0048 s, rounded up
    assert 1.2 * HOUR_MS < light_time_ms(9.0 * AU_M) < light_time_ms(10.5 * AU_M) < 1.5 * HOUR_MS
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            light_time_ms(bad)


def test_passes_must_hold_something_and_not_overlap():
    with pytest.raises(ValueError, match="empty"):
        Pass(10, 10, 1000.0)
    with pytest.raises(ValueError, match="empty"):
        Pass(0, 10, 0.0)
    with pytest.raises(ValueError, match="overlap"):
        ContactPlan((Pass(0, 100, 1.0), Pass(50, 150, 1.0)), 0)
    with pytest.raises(ValueError, match="impossible"):
        ContactPlan.periodic(0, 100, 200, 1.0, 3, AU_M)


PLAN = ContactPlan.periodic(first_ms=1000, period_ms=10_000, duration_ms=2000, rate_bps=8000.0, count=3, distance_m=AU_M)


def test_a_periodic_plan_opens_and_closes_on_schedule():
    assert [(p.start_ms, p.end_ms) for p in PLAN.passes] == [(1000, 3000), (11000, 13000), (21000, 23000)]
    assert PLAN.open_at(999) is None and PLAN.open_at(1000) is PLAN.passes[0] and PLAN.open_at(3000) is None
    assert PLAN.next_pass(5000) is PLAN.passes[1] and PLAN.next_pass(23000) is None


def test_the_earliest_arrival_walks_the_passes_capacity_and_adds_the_light_time():
    light = PLAN.light_ms
    assert PLAN.earliest_arrival(0, 1000) == 1000 + 1000 + light  # 8000 bits at 8 kbit/s from the pass's start
    assert PLAN.earliest_arrival(2000, 500) == 2000 + 500 + light  # inside the pass
    assert PLAN.earliest_arrival(2000, 500, queued_bytes=500) == 2000 + 1000 + light
    # 2 kB left in the first pass after 1 s of it: 3 kB spill into the second
    assert PLAN.earliest_arrival(2000, 3000) == 11000 + 2000 + light
    assert PLAN.earliest_arrival(0, 7000) is None  # more than the three passes carry
    assert PLAN.earliest_arrival(25000, 1) is None  # after the last pass


def test_the_transmitter_paces_bundles_at_the_pass_rate_and_banks_nothing_between_passes():
    tx = Transmitter(PLAN)
    assert tx.due(500, [500, 500]) == 0  # before the pass
    assert tx.due(1400, [500, 500]) == 0  # 3200 bits: not yet 4000
    assert tx.due(1500, [500, 500]) == 1
    assert tx.due(2000, [500]) == 1
    assert tx.due(2900, [2000]) == 0  # 7200 bits short of 16000 when the pass ends
    assert tx.due(11000, [2000]) == 0  # a new pass starts from nothing
    assert tx.due(12500, [1000, 3000]) == 1  # 12000 bits 1.5 s into it: the first goes, the second waits
    tx2 = Transmitter(PLAN)
    assert tx2.due(2500, []) == 0 and tx2.due(2600, [101]) == 0  # idle till 2.5 s: 0.1 s of airtime, 100 bytes, not 1.6 s


def test_the_delay_line_delivers_each_item_one_light_time_after_it_went_in_in_order():
    line = DelayLine(light_ms=5000)
    assert line.put(100, b"a") == 5100
    line.put(100, b"b")
    line.put(200, b"c")
    assert line.arrived(5099) == [] and len(line) == 3
    assert line.arrived(5100) == [b"a", b"b"]
    assert line.arrived(10_000) == [b"c"] and len(line) == 0
