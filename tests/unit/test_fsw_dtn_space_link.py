"""The Home-base's link to Earth: bundles cross only during passes, at the pass rate, one light
time after they left; acknowledgements come back as late, and nothing is sent twice meanwhile."""

from fsw.dtn.agent import Agent
from fsw.dtn.bundle import BundleFlag, endpoint
from fsw.dtn.contact_plan import AU_M, ContactPlan
from fsw.dtn.space_link import SpaceLink, SpaceTerminal, decode_departure, encode_departure
from fsw.dtn.store import BundleStore

T0 = 800_000_000_000
MINUTE = 60_000
DAY = 24 * 60 * MINUTE


def link(rate_bps=100_000.0):
    earth_got, home_got = [], []
    home = Agent("homebase", BundleStore(":memory:", 10_000_000), lambda peer, frame: None, home_got.append)
    earth = Agent("earth", BundleStore(":memory:", 10_000_000), lambda peer, frame: None, earth_got.append)
    plan = ContactPlan.periodic(T0 + 3 * 60 * MINUTE, 12 * 60 * MINUTE, 8 * MINUTE, rate_bps, 4, 9.5 * AU_M)  # 8 min every 12 h
    return SpaceLink(plan, home, earth), home, earth, earth_got, home_got


def run(space, agents, start, end, step=1000):
    for now in range(start, end, step):
        space.step(now)
        for a in agents:
            a.tick(now)


def science(got):
    return sorted(b.payload for b in got if not b.primary.flags & BundleFlag.ADMIN_RECORD)


def test_bundles_wait_for_the_pass_and_arrive_one_light_time_after_they_left_each_once():
    space, home, earth, earth_got, _ = link()
    for i in range(10):
        home.submit("lab", endpoint("earth", "science"), f"result {i}".encode(), T0 + i, DAY)
    light = space.plan.light_ms
    opens = space.plan.passes[0].start_ms  # Earth's pass: the homebase sends a light time before
    run(space, [home, earth], T0 - light, opens - 1000, step=10_000)
    assert earth_got == []  # nothing before Earth's pass
    run(space, [home, earth], opens - 1000, opens + 60_000)
    assert science(earth_got) == sorted(f"result {i}".encode() for i in range(10))
    assert home.counters.sent == 10  # each sent once: the acknowledgement is a light time away
    assert len(home.held()) == 10  # still held: not yet acknowledged
    run(space, [home, earth], opens + 60_000, opens + light + 120_000, step=10_000)
    assert home.held() == [] and home.counters.forwarded == 10 and home.counters.sent == 10


def test_the_pass_rate_limits_what_crosses_and_the_rest_waits_for_the_next_pass():
    space, home, earth, earth_got, _ = link(rate_bps=2_000.0)  # 8 minutes at 2 kbit/s: 120 kB a pass
    for i in range(200):
        home.submit("lab", endpoint("earth", "science"), bytes(1000), T0 + i, 3 * DAY)
    first, second = space.plan.passes[:2]
    light = space.plan.light_ms
    run(space, [home, earth], T0 - light, first.end_ms + 1000, step=5_000)
    crossed = len(science(earth_got))
    assert 90 <= crossed < 110  # what a pass carries: 120 kB, bundles of 1.1 kB and summaries
    run(space, [home, earth], first.end_ms + 1000, second.end_ms + 1000, step=5_000)
    assert len(science(earth_got)) == 200


def test_earth_uplinks_across_the_same_link():
    space, home, earth, _, home_got = link()
    earth.submit("ops", endpoint("homebase", "mission"), b"mission plan", T0, DAY)
    run(space, [home, earth], T0, space.plan.passes[0].start_ms + space.plan.light_ms + 60_000, step=10_000)  # Earth sends in its pass
    assert science(home_got) == [b"mission plan"]


def test_the_link_carries_only_what_is_for_the_far_side_and_hands_it_over_whole():
    space, home, earth, earth_got, home_got = link()
    home.contacts.add("cobot-1")  # a radio contact: the homebase's epidemic copies stay for it
    home.submit("lab", endpoint("cobot-1", "ops"), b"for the swarm", T0, DAY)
    home.submit("lab", endpoint("earth", "science"), b"for earth", T0, DAY)
    opens = space.plan.passes[0].start_ms
    run(space, [home, earth], T0 - space.plan.light_ms, opens + space.plan.light_ms + 120_000, step=10_000)
    assert science(earth_got) == [b"for earth"]  # the Cobot's bundle never crossed to Earth
    assert [h.destination for h in home.held()] == ["dtn://cobot-1/ops"]  # Earth's was released, not kept as a copy
    assert earth.counters.received == 1


def test_a_frame_between_the_terminals_processes_keeps_when_it_left():
    assert decode_departure(encode_departure(T0 + 5, b"frame")) == (T0 + 5, b"frame")
    assert decode_departure(b"\x00" * 8) is None and decode_departure(b"") is None


def test_a_terminal_holds_what_arrives_for_the_light_time_after_it_left_not_after_it_came():
    got = []
    home = Agent("homebase", BundleStore(":memory:", 10_000_000), lambda peer, frame: None, got.append)
    plan = ContactPlan.periodic(T0, DAY, 8 * MINUTE, 2000.0, 2, 1.0 * AU_M)
    terminal = SpaceTerminal(plan, home, "earth", lambda departed, frame: None)
    earth = Agent("earth", BundleStore(":memory:", 10_000_000), lambda peer, frame: terminal.receive(T0, frame), [].append)
    earth.contacts.add("homebase")
    earth.submit("ops", endpoint("homebase", "mission"), b"uplink", T0, DAY)
    earth.tick(T0)
    terminal.step(T0 + plan.light_ms - 1)
    assert got == []
    terminal.step(T0 + plan.light_ms)
    assert [b.payload for b in got] == [b"uplink"]
