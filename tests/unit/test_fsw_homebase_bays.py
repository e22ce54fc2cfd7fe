"""The Home-base's bays: every row of the table (raw and through the commands and the sensor), every
absent row refused, every refused command with its reason and nothing changed, what the sensor
says overriding what was asked, and the queries."""

import logging
import math

import pytest

from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_DENIED, RESULT_TEMPORARILY_REJECTED, mav
from fsw.homebase.bays import TABLE, BayEvent, Bays, BayState, BayStatus, Pose

S, E = BayState, BayEvent
TEMP = RESULT_TEMPORARILY_REJECTED
POSES = [Pose(-10.0 + 1e-5 * i, 20.0, 3.5, 90.0 * i) for i in range(4)]


def bays() -> Bays:
    return Bays(POSES)


def snapshot(b: Bays):
    return [(bay.state, bay.cobot) for bay in b.bays]


# Actions on bay 1, Cobot 3 (the same as the simulator's sensor and the Cobot's commands do them).
ACTIONS = {
    "request": lambda b: b.request(3.0, 1.0)[0],
    "release": lambda b: b.release(1.0),
    "charge": lambda b: b.charge(1.0, 1.0),
    "stop": lambda b: b.charge(1.0, 0.0),
    "latch": lambda b: b.sensed(1, 3, False),
    "leave": lambda b: b.sensed(1, 0, False),
    "full": lambda b: b.sensed(1, 3, True),
}


def run(b: Bays, route) -> None:
    for act in route:
        out = ACTIONS[act](b)
        assert isinstance(out, list) or out.result == RESULT_ACCEPTED, (act, out)


TO_CHARGING = ["latch", "charge"]
TO_FULL = [*TO_CHARGING, "full"]
ROUTES = {
    (S.FREE, E.ASSIGN): ["request"],
    (S.ASSIGNED, E.RELEASE): ["request", "release"],
    (S.FREE, E.LATCHED): ["latch"],
    (S.ASSIGNED, E.LATCHED): ["request", "latch"],
    (S.OCCUPIED, E.UNLATCHED): ["latch", "leave"],
    (S.CHARGING, E.UNLATCHED): [*TO_CHARGING, "leave"],
    (S.FULL, E.UNLATCHED): [*TO_FULL, "leave"],
    (S.OCCUPIED, E.CHARGE): TO_CHARGING,
    (S.FULL, E.CHARGE): [*TO_FULL, "charge"],
    (S.CHARGING, E.STOP): [*TO_CHARGING, "stop"],
    (S.CHARGING, E.ENDED): TO_FULL,
}
ROUTE_TO = {S.FREE: [], S.ASSIGNED: ["request"], S.OCCUPIED: ["latch"], S.CHARGING: TO_CHARGING, S.FULL: TO_FULL}


# --- the table ------------------------------------------------------------------------------
def test_every_bay_runs_the_one_table():
    b = bays()
    for bay in b.bays:
        assert sorted(bay.machine.rows(), key=str) == sorted(((s, e, t) for (s, e), t in TABLE.items()), key=str)
        assert bay.state is S.FREE and bay.cobot == 0


@pytest.mark.parametrize("state, event, target", [(s, e, t) for (s, e), t in TABLE.items()],
                         ids=[f"{s.name}-{e.name}" for s, e in TABLE])
def test_every_row_of_the_table(state, event, target):
    b = bays()
    bay = b.bays[1]
    bay.machine.state = state
    assert bay.handle(event, 7)
    assert bay.state is target and bay.cobot == (0 if target is S.FREE else 7)


def test_an_event_without_a_row_changes_nothing():
    for state in BayState:
        for event in BayEvent:
            if (state, event) in TABLE:
                continue
            b = bays()
            b.bays[0].machine.state, b.bays[0].cobot = state, 5
            before = snapshot(b)
            assert not b.bays[0].handle(event, 7) and snapshot(b) == before, (state, event)


def test_every_row_has_a_route_through_the_commands_and_the_sensor():
    assert set(ROUTES) == set(TABLE)


@pytest.mark.parametrize("state, event", list(TABLE), ids=[f"{s.name}-{e.name}" for s, e in TABLE])
def test_every_row_happens_through_the_commands_and_the_sensor(state, event, caplog):
    caplog.set_level(logging.INFO, logger="bay1")
    b = bays()
    run(b, ROUTES[(state, event)])
    target = TABLE[(state, event)]
    assert b.bays[0].state is target
    assert [r.getMessage() for r in caplog.records if r.name == "bay1"][-1] == \
        f"{state.name} -> {target.name} on {event.name}"


def test_the_states_are_the_dialects():
    names = {v.name for k, v in mav.enums["SS_BAY_STATE"].items() if not v.name.endswith("ENUM_END")}
    assert names == {f"SS_BAY_STATE_{s.name}" for s in BayState}
    assert all(s.value == getattr(mav, f"SS_BAY_STATE_{s.name}") for s in BayState)


# --- refusals -------------------------------------------------------------------------------
DENIED = RESULT_DENIED
REFUSALS = [
    ("request by Cobot nan", [], lambda b: b.request(math.nan, 0.0)[0], DENIED,
     "Bay request denied: Cobot nan is no system id 1..199"),
    ("request by Cobot inf", [], lambda b: b.request(math.inf, 0.0)[0], DENIED,
     "Bay request denied: Cobot inf is no system id 1..199"),
    ("request by Cobot 2.5", [], lambda b: b.request(2.5, 0.0)[0], DENIED,
     "Bay request denied: Cobot 2.5 is no system id 1..199"),
    ("request by Cobot 0", [], lambda b: b.request(0.0, 0.0)[0], DENIED,
     "Bay request denied: Cobot 0.0 is no system id 1..199"),
    ("request by the Home-base", [], lambda b: b.request(200.0, 0.0)[0], DENIED,
     "Bay request denied: Cobot 200.0 is no system id 1..199"),
    ("request bay nan", [], lambda b: b.request(3.0, math.nan)[0], DENIED, "Bay request denied: bay nan is no bay number"),
    ("request bay -inf", [], lambda b: b.request(3.0, -math.inf)[0], DENIED,
     "Bay request denied: bay -inf is no bay number"),
    ("request bay 1.5", [], lambda b: b.request(3.0, 1.5)[0], DENIED, "Bay request denied: bay 1.5 is no bay number"),
    ("request bay -1", [], lambda b: b.request(3.0, -1.0)[0], DENIED,
     "Bay request denied: no bay -1, the Home-base has bays 1 to 4"),
    ("request bay 5", [], lambda b: b.request(3.0, 5.0)[0], DENIED,
     "Bay request denied: no bay 5, the Home-base has bays 1 to 4"),
    ("request any, all taken", [(4, 0), (5, 0), (6, 0), (7, 0)], lambda b: b.request(3.0, 0.0)[0], TEMP,
     "Bay request denied: no free bay, all 4 taken"),
    ("request an assigned bay", [(5, 2)], lambda b: b.request(3.0, 2.0)[0], TEMP,
     "Bay request denied: bay 2 is held by Cobot 5 (assigned)"),
    ("request an occupied bay", [("latch", 2, 5)], lambda b: b.request(3.0, 2.0)[0], TEMP,
     "Bay request denied: bay 2 is held by Cobot 5 (occupied)"),
    ("request a charging bay", [("latch", 2, 5), ("charge", 2)], lambda b: b.request(3.0, 2.0)[0], TEMP,
     "Bay request denied: bay 2 is held by Cobot 5 (charging)"),
    ("release bay nan", [], lambda b: b.release(math.nan), DENIED, "Bay release denied: bay nan is no bay number"),
    ("release bay 0", [], lambda b: b.release(0.0), DENIED, "Bay release denied: no bay 0, the Home-base has bays 1 to 4"),
    ("release bay 9", [], lambda b: b.release(9.0), DENIED, "Bay release denied: no bay 9, the Home-base has bays 1 to 4"),
    ("release while occupied", [("latch", 2, 5)], lambda b: b.release(2.0), TEMP,
     "Bay release denied: Cobot 5 is latched on bay 2"),
    ("release while charging", [("latch", 2, 5), ("charge", 2)], lambda b: b.release(2.0), TEMP,
     "Bay release denied: Cobot 5 is latched on bay 2"),
    ("release while full", [("latch", 2, 5), ("charge", 2), ("full", 2, 5)], lambda b: b.release(2.0), TEMP,
     "Bay release denied: Cobot 5 is latched on bay 2"),
    ("charge bay inf", [], lambda b: b.charge(math.inf, 1.0), DENIED, "Charge denied: bay inf is no bay number"),
    ("charge bay 0", [], lambda b: b.charge(0.0, 1.0), DENIED, "Charge denied: no bay 0, the Home-base has bays 1 to 4"),
    ("charge 0.5", [("latch", 2, 5)], lambda b: b.charge(2.0, 0.5), DENIED,
     "Charge denied: 0.5 is neither 1 (charge) nor 0 (stop)"),
    ("charge nan", [("latch", 2, 5)], lambda b: b.charge(2.0, math.nan), DENIED,
     "Charge denied: nan is neither 1 (charge) nor 0 (stop)"),
    ("charge 2", [("latch", 2, 5)], lambda b: b.charge(2.0, 2.0), DENIED,
     "Charge denied: 2.0 is neither 1 (charge) nor 0 (stop)"),
    ("charge a free bay", [], lambda b: b.charge(2.0, 1.0), TEMP, "Charge denied: bay 2 is empty"),
    ("charge an assigned bay", [(5, 2)], lambda b: b.charge(2.0, 1.0), TEMP,
     "Charge denied: bay 2 is empty (assigned to Cobot 5, not latched)"),
]


def setup(b: Bays, steps) -> None:
    """Requests (cobot, bay), sensor reports ("latch"/"full", bay, cobot) and charges ("charge", bay)."""
    for step in steps:
        if step[0] == "latch":
            b.sensed(step[1], step[2], False)
        elif step[0] == "full":
            b.sensed(step[1], step[2], True)
        elif step[0] == "charge":
            assert b.charge(float(step[1]), 1.0).ok
        else:
            assert b.request(float(step[0]), float(step[1]))[0].ok


@pytest.mark.parametrize("steps, command, result, reason", [c[1:] for c in REFUSALS], ids=[c[0] for c in REFUSALS])
def test_a_refused_command_says_why_and_changes_nothing(steps, command, result, reason):
    b = bays()
    setup(b, steps)
    before = snapshot(b)
    answer = command(b)
    assert (answer.result, answer.reason) == (result, reason)
    assert snapshot(b) == before


def test_a_refused_request_gives_no_bay():
    b = bays()
    assert b.request(math.nan, 0.0)[1] == 0 and b.request(3.0, 7.0)[1] == 0
    setup(b, [(5, 2)])
    assert b.request(3.0, 2.0)[1] == 0


# --- accepted without change: commands are resent until answered ----------------------------
NO_OPS = [
    ("the holder asks again for its bay", [(3, 2)], lambda b: b.request(3.0, 2.0), (RESULT_ACCEPTED, 2)),
    ("the holder asks for any bay", [(3, 2)], lambda b: b.request(3.0, 0.0), (RESULT_ACCEPTED, 2)),
    ("the holder asks for another bay", [(3, 2)], lambda b: b.request(3.0, 4.0), (RESULT_ACCEPTED, 2)),
    ("a latched Cobot asks for a bay", [("latch", 3, 3)], lambda b: b.request(3.0, 0.0), (RESULT_ACCEPTED, 3)),
    ("release a free bay", [], lambda b: b.release(1.0), RESULT_ACCEPTED),
    ("charge while charging", [("latch", 1, 3), ("charge", 1)], lambda b: b.charge(1.0, 1.0), RESULT_ACCEPTED),
    ("stop while occupied", [("latch", 1, 3)], lambda b: b.charge(1.0, 0.0), RESULT_ACCEPTED),
    ("stop while full", [("latch", 1, 3), ("charge", 1), ("full", 1, 3)], lambda b: b.charge(1.0, 0.0), RESULT_ACCEPTED),
    ("stop a free bay", [], lambda b: b.charge(1.0, 0.0), RESULT_ACCEPTED),
    ("stop an assigned bay", [(3, 1)], lambda b: b.charge(1.0, False), RESULT_ACCEPTED),
]


@pytest.mark.parametrize("steps, command, expected", [c[1:] for c in NO_OPS], ids=[c[0] for c in NO_OPS])
def test_asking_for_what_is_already_so_is_accepted_and_changes_nothing(steps, command, expected):
    b = bays()
    setup(b, steps)
    before = snapshot(b)
    out = command(b)
    got = (out[0].result, out[1]) if isinstance(out, tuple) else out.result
    assert got == expected and snapshot(b) == before


# --- requests -------------------------------------------------------------------------------
def test_any_bay_is_the_free_one_of_lowest_number():
    b = bays()
    assert b.request(3.0, 2.0)[1] == 2
    assert b.request(4.0, 0.0)[1] == 1
    assert b.request(5, 0)[1] == 3  # integers do as well as floats
    assert b.release(1.0).ok
    assert b.request(6.0, 0.0)[1] == 1
    assert [(s.state, s.cobot) for s in map(b.status, range(1, 5))] == \
        [(S.ASSIGNED, 6), (S.ASSIGNED, 3), (S.ASSIGNED, 5), (S.FREE, 0)]
    assert b.free_count() == 1


def test_a_released_bay_can_go_to_another_cobot():
    b = bays()
    b.request(3.0, 1.0)
    assert b.release(1.0).ok and b.status(1) == BayStatus(1, S.FREE, 0, POSES[0])
    assert b.request(5.0, 1.0)[1] == 1 and b.of_cobot(5) == 1 and b.of_cobot(3) is None


# --- the sensor -----------------------------------------------------------------------------
def test_a_cobot_docks_charges_to_full_and_leaves():
    b = bays()
    assert b.request(3.0, 0.0)[1] == 1
    assert b.sensed(1, 0, False) == []  # not there yet
    assert b.sensed(1, 3, False) == ["Bay 1: Cobot 3 latched"]
    assert b.sensed(1, 3, True) == []  # the charger's flag counts only while charging
    assert not b.wants_charge(1)
    assert b.charge(1.0, 1.0).ok and b.wants_charge(1)
    assert b.sensed(1, 3, False) == []
    assert b.sensed(1, 3, True) == ["Bay 1: Cobot 3 charged full"]
    assert b.status(1).state is S.FULL and not b.wants_charge(1)
    assert b.sensed(1, 3, True) == []
    assert b.sensed(1, 0, True) == ["Bay 1: Cobot 3 left"]
    assert b.status(1) == BayStatus(1, S.FREE, 0, POSES[0]) and b.of_cobot(3) is None


def test_undocking_ends_the_charge():
    b = bays()
    setup(b, [("latch", 2, 3), ("charge", 2)])
    assert b.sensed(2, 0, False) == ["Bay 2: Cobot 3 left, its charge ended"]
    assert b.status(2).state is S.FREE and not b.wants_charge(2)
    assert b.charge(2.0, 1.0).reason == "Charge denied: bay 2 is empty"


def test_a_top_up_of_a_battery_still_full_ends_at_the_next_report():
    b = bays()
    setup(b, [("latch", 1, 3), ("charge", 1), ("full", 1, 3)])
    assert b.charge(1.0, 1.0).ok and b.wants_charge(1)
    assert b.sensed(1, 3, True) == ["Bay 1: Cobot 3 charged full"]
    assert b.charge(1.0, 1.0).ok and b.sensed(1, 3, False) == [] and b.wants_charge(1)  # it had drawn some


def test_the_cobot_on_the_plate_takes_the_bay_from_the_one_it_was_assigned_to():
    b = bays()
    assert b.request(5.0, 1.0)[1] == 1
    assert b.sensed(1, 3, False) == ["Bay 1: Cobot 3 latched, the bay was Cobot 5's"]
    assert b.status(1).cobot == 3 and b.of_cobot(5) is None
    assert b.request(5.0, 0.0)[1] == 2


def test_a_cobot_latching_elsewhere_gives_up_the_bay_assigned_to_it():
    b = bays()
    assert b.request(3.0, 2.0)[1] == 2
    assert b.sensed(4, 3, False) == ["Bay 4: Cobot 3 latched", "Bay 2: released, Cobot 3 is on bay 4"]
    assert b.status(2).state is S.FREE and b.of_cobot(3) == 4


def test_a_cobot_latching_on_a_free_bay_occupies_it_unasked():
    b = bays()
    assert b.sensed(3, 9, False) == ["Bay 3: Cobot 9 latched"]
    assert b.status(3) == BayStatus(3, S.OCCUPIED, 9, POSES[2]) and b.of_cobot(9) == 3
    answer, bay = b.request(9.0, 0.0)
    assert answer.ok and bay == 3 and b.status(3).state is S.OCCUPIED


def test_another_cobot_on_a_plate_means_the_first_has_left():
    b = bays()
    setup(b, [("latch", 1, 3), ("charge", 1)])
    assert b.sensed(1, 5, False) == ["Bay 1: Cobot 3 left, its charge ended", "Bay 1: Cobot 5 latched"]
    assert b.status(1) == BayStatus(1, S.OCCUPIED, 5, POSES[0]) and not b.wants_charge(1)


def test_a_report_repeated_changes_nothing():
    for route in ROUTE_TO.values():
        b = bays()
        run(b, route)
        before = snapshot(b)
        full = b.bays[0].state is S.FULL
        cobot = b.bays[0].cobot if b.bays[0].state in (S.OCCUPIED, S.CHARGING, S.FULL) else 0
        assert b.sensed(1, cobot, full) == [] and snapshot(b) == before, route


def test_a_report_for_no_bay_is_ignored():
    b = bays()
    assert b.sensed(0, 3, False) == ["Bay sense ignored: no bay 0"]
    assert b.sensed(5, 3, True) == ["Bay sense ignored: no bay 5"]
    assert snapshot(b) == snapshot(bays())


# --- queries and construction ---------------------------------------------------------------
def test_the_queries():
    b = bays()
    setup(b, [(3, 1), ("latch", 2, 4), ("charge", 2), ("latch", 3, 5), ("charge", 3), ("full", 3, 5)])
    assert b.free_count() == 1 and b.count == 4
    assert [b.of_cobot(c) for c in (3, 4, 5, 6, 0)] == [1, 2, 3, None, None]
    assert [b.wants_charge(n) for n in range(1, 5)] == [False, True, False, False]
    assert [b.status(n).state for n in range(1, 5)] == [S.ASSIGNED, S.CHARGING, S.FULL, S.FREE]
    assert b.status(4).pose == Pose(-10.0 + 3e-5, 20.0, 3.5, 270.0)
    for bad in (0, 5):
        with pytest.raises(ValueError, match=f"no bay {bad}"):
            b.status(bad)
        with pytest.raises(ValueError, match=f"no bay {bad}"):
            b.wants_charge(bad)


@pytest.mark.parametrize("poses, match", [
    ([], "1 to 8 bays, got 0"),
    ([POSES[0]] * 9, "1 to 8 bays, got 9"),
    ([Pose(math.nan, 0.0, 0.0, 0.0)], "bay 1"),
    ([POSES[0], Pose(0.0, 0.0, math.inf, 0.0)], "bay 2"),
    ([Pose(0.0, 0.0, 0.0, math.nan)], "bay 1"),
    ([Pose(91.0, 0.0, 0.0, 0.0)], "bay 1"),
    ([Pose(0.0, -181.0, 0.0, 0.0)], "bay 1"),
])
def test_bays_are_declared_in_the_world(poses, match):
    with pytest.raises(ValueError, match=match):
        Bays(poses)
