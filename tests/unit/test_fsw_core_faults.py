"""Link faults: node names, validation of every kind, the table, its wire form and its wording."""

import pytest

from fsw.core.faults import (
    ALL_NODES, BANDWIDTH, BLACKOUT, CORRUPTION, DUPLICATION, LATENCY, LOSS, MAX_FAULT_ID, PARTITION,
    Fault, FaultError, FaultTable, decode_table, describe, encode_table, fault_from, node_name, parse_group,
    parse_link, parse_node, timed,
)
from fsw.core.keys import HOMEBASE_SYSID
from fsw.core.mavlink import Codec, DatagramParser, mav


@pytest.fixture
def codec():
    return Codec(255, 190)


def round_trip(codec, table):
    return decode_table(DatagramParser().parse(encode_table(codec, table)))


# --- node names ----------------------------------------------------------------------------------

@pytest.mark.parametrize("text, node", [("cobot-3", 3), ("3", 3), (" cobot-12 ", 12), ("cobot-199", 199),
                                        ("homebase", HOMEBASE_SYSID), ("200", 200), ("all", ALL_NODES)])
def test_parse_node(text, node):
    assert parse_node(text) == node


@pytest.mark.parametrize("text", ["cobot-0", "cobot-200", "0", "201", "", "cobot-", "sim", "Homebase", "-1", "cobot-1.5"])
def test_parse_node_rejects_unknown_names(text):
    with pytest.raises(FaultError, match="unknown node"):
        parse_node(text)


@pytest.mark.parametrize("node", [0, 1, 57, 199, 200])
def test_node_name_inverts_parse_node(node):
    assert parse_node(node_name(node)) == node


@pytest.mark.parametrize("text, link", [("homebase-cobot-1", (200, 1)), ("cobot-1-homebase", (1, 200)),
                                        ("cobot-1-cobot-2", (1, 2)), ("1-2", (1, 2)), ("cobot-3-4", (3, 4)),
                                        ("12-cobot-7", (12, 7))])
def test_parse_link(text, link):
    assert parse_link(text) == link


@pytest.mark.parametrize("text", ["cobot-1", "homebase", "all-cobot-1", "cobot-1-all", "a-b", "cobot-1-cobot-2-cobot-3", "-", ""])
def test_parse_link_rejects(text):
    with pytest.raises(FaultError, match="bad link"):
        parse_link(text)


def test_parse_group():
    assert parse_group("homebase,cobot-1, 3") == (200, 1, 3)
    with pytest.raises(FaultError, match="unknown node 'x'"):
        parse_group("cobot-1,x")


# --- validation ----------------------------------------------------------------------------------

@pytest.mark.parametrize("fault", [
    Fault(LOSS, 200, 1, 0), Fault(LOSS, value1=100), Fault(LOSS, 3, value1=30),
    Fault(DUPLICATION, value1=0), Fault(DUPLICATION, 1, 2, value1=100),
    Fault(CORRUPTION, value1=0), Fault(CORRUPTION, value1=1), Fault(CORRUPTION, value1=1e-6),
    Fault(LATENCY, value1=0), Fault(LATENCY, value1=250, value2=50),
    Fault(BANDWIDTH, value1=1), Fault(BANDWIDTH, 200, 4, value1=9600),
    Fault(BLACKOUT, 4), Fault(BLACKOUT, 200),
    Fault(PARTITION, groups=((200, 1), (2, 3))), Fault(PARTITION, groups=((1,), (2,), (3,))),
    Fault(LOSS, value1=5, until_usec=2 ** 64 - 1),
])
def test_valid_faults(fault):
    assert Fault(**fault.__dict__) == fault


@pytest.mark.parametrize("kwargs, problem", [
    (dict(kind=9), "unknown fault kind 9"),
    (dict(kind=0), "unknown fault kind 0"),
    (dict(kind=LOSS, value1=-1), r"loss -1% outside 0\.\.100"),
    (dict(kind=LOSS, value1=100.5), r"loss 100.5% outside 0\.\.100"),
    (dict(kind=DUPLICATION, value1=101), r"duplication 101% outside 0\.\.100"),
    (dict(kind=DUPLICATION, value1=-0.1), r"duplication -0.1% outside"),
    (dict(kind=CORRUPTION, value1=1.5), r"bit error rate 1.5 outside 0\.\.1"),
    (dict(kind=CORRUPTION, value1=-1e-3), "bit error rate -0.001 outside"),
    (dict(kind=LATENCY, value1=-5), "latency -5 ms is negative"),
    (dict(kind=LATENCY, value1=5, value2=-1), "jitter -1 ms is negative"),
    (dict(kind=BANDWIDTH, value1=0), "bandwidth 0 bit/s must be > 0"),
    (dict(kind=BANDWIDTH, value1=-10), "bandwidth -10 bit/s must be > 0"),
    (dict(kind=LOSS, value1=float("nan")), "must be finite"),
    (dict(kind=LATENCY, value1=float("inf")), "must be finite"),
    (dict(kind=BLACKOUT), "a blackout needs one node, not all"),
    (dict(kind=BLACKOUT, node_a=1, node_b=2), "a blackout is of one node, not of a link"),
    (dict(kind=PARTITION, groups=((1, 2),)), "at least two groups"),
    (dict(kind=PARTITION), "at least two groups"),
    (dict(kind=PARTITION, groups=((1, 2), (2, 3))), "cobot-2 is in two partition groups"),
    (dict(kind=PARTITION, groups=((1,), ())), "a partition group is empty"),
    (dict(kind=PARTITION, groups=((1,), (0,))), "'all' cannot be in a partition group"),
    (dict(kind=PARTITION, groups=((1,), (201,))), "node 201 is not a radio node"),
    (dict(kind=PARTITION, node_a=1, groups=((1,), (2,))), "a partition takes groups, not nodes"),
    (dict(kind=LOSS, value1=1, groups=((1,), (2,))), "only a partition has groups"),
    (dict(kind=LOSS, node_a=201), "node 201 is not a radio node"),
    (dict(kind=LOSS, node_a=1, node_b=1), "a link needs two different nodes, not cobot-1-cobot-1"),
    (dict(kind=LOSS, node_b=1), "a link needs two different nodes, not all-cobot-1"),
    (dict(kind=LOSS, until_usec=-1), "end time -1 us"),
])
def test_invalid_faults_name_the_problem(kwargs, problem):
    with pytest.raises(FaultError, match=problem):
        Fault(**kwargs)


def test_values_are_float32_as_on_the_wire():
    value = Fault(CORRUPTION, value1=1e-5).value1
    assert value != 1e-5 and value == pytest.approx(1e-5)


def test_fault_from_user_words():
    assert fault_from("loss", {"percent": 30}, link="homebase-cobot-1") == Fault(LOSS, 200, 1, 30)
    assert fault_from("latency", {"ms": 100, "jitter": 20}, node="cobot-2") == Fault(LATENCY, 2, 0, 100, 20)
    assert fault_from("latency", {"ms": 100}, node="all") == Fault(LATENCY, value1=100)
    assert fault_from("bandwidth", {"bits_per_s": 9600}, node="homebase") == Fault(BANDWIDTH, 200, value1=9600)
    assert fault_from("corrupt", {"ber": 0.5}, node="all") == Fault(CORRUPTION, value1=0.5)
    assert fault_from("duplicate", {"percent": 5}, link="1-2") == Fault(DUPLICATION, 1, 2, 5)
    assert fault_from("blackout", {}, node="cobot-4") == Fault(BLACKOUT, 4)
    assert fault_from("partition", {}, groups=["homebase,cobot-1", "2,3"]) == Fault(PARTITION, groups=((200, 1), (2, 3)))


@pytest.mark.parametrize("name, kwargs, problem", [
    ("jam", {}, "unknown fault 'jam': use one of loss, latency"),
    ("loss", {}, "loss needs exactly one of link or node"),
    ("loss", {"link": "1-2", "node": "3"}, "loss needs exactly one of link or node"),
    ("loss", {"link": "1"}, "bad link '1'"),
    ("blackout", {"node": "all"}, "a blackout needs one node"),
])
def test_fault_from_errors(name, kwargs, problem):
    with pytest.raises(FaultError, match=problem):
        fault_from(name, {"percent": 1}, **kwargs)


def test_timed():
    fault = Fault(LOSS, value1=1)
    assert timed(fault, 20, 5_000_000).until_usec == 25_000_000
    assert timed(fault, 0.0015, 0).until_usec == 1500
    assert timed(Fault(LOSS, value1=1, until_usec=9), 0, 5_000_000).until_usec == 0


# --- the table -----------------------------------------------------------------------------------

def test_add_assigns_increasing_ids_in_order():
    table = FaultTable()
    a, b, c = Fault(LOSS, value1=1), Fault(BLACKOUT, 3), Fault(LOSS, value1=2)
    assert [table.add(a), table.add(b), table.add(c)] == [1, 2, 3]
    assert list(table) == [(1, a), (2, b), (3, c)] and len(table) == 3 and table[2] == b


def test_ids_are_not_reused_at_once_and_wrap_when_the_top_is_used():
    table = FaultTable([(2, Fault(LOSS, value1=1)), (MAX_FAULT_ID - 1, Fault(LOSS, value1=2))])
    table.clear(MAX_FAULT_ID - 1)
    assert table.add(Fault(LOSS, value1=3)) == 3
    table.insert(MAX_FAULT_ID, Fault(LOSS, value1=4))
    assert table.add(Fault(LOSS, value1=5)) == 1


def test_a_full_table_refuses_more():
    table = FaultTable((i, Fault(LOSS, value1=1)) for i in range(1, MAX_FAULT_ID + 1))
    with pytest.raises(FaultError, match="table is full"):
        table.add(Fault(LOSS, value1=1))


def test_insert_rejects_duplicate_and_out_of_range_ids():
    table = FaultTable([(4, Fault(LOSS, value1=1))])
    with pytest.raises(FaultError, match="duplicate fault id 4"):
        table.insert(4, Fault(LOSS, value1=2))
    for bad in (0, MAX_FAULT_ID + 1):
        with pytest.raises(FaultError, match=f"fault id {bad} outside"):
            table.insert(bad, Fault(LOSS, value1=2))


def test_clear_by_id_and_all():
    table = FaultTable([(1, Fault(LOSS, value1=1)), (2, Fault(BLACKOUT, 3)), (5, Fault(LOSS, value1=2))])
    assert table.clear(2) == [2]
    with pytest.raises(FaultError, match=r"no fault #2 \(active: #1, #5\)"):
        table.clear(2)
    assert table.clear() == [1, 5] and len(table) == 0
    assert table.clear() == []
    with pytest.raises(FaultError, match=r"no fault #1 \(active: none\)"):
        table.clear(1)


def test_expire_removes_what_has_ended():
    table = FaultTable([(1, Fault(LOSS, value1=1, until_usec=10)), (2, Fault(LOSS, value1=2)),
                        (3, Fault(LOSS, value1=3, until_usec=20))])
    assert table.expire(9) == []
    assert table.expire(10) == [1]
    assert table.expire(10 ** 12) == [3]
    assert [i for i, _ in table] == [2]


# --- wire form -----------------------------------------------------------------------------------

def test_round_trip_of_every_kind(codec):
    table = FaultTable()
    for fault in (Fault(LOSS, 200, 1, 30, until_usec=42_000_000), Fault(LATENCY, 2, 0, 120, 20), Fault(BANDWIDTH, value1=9600),
                  Fault(PARTITION, groups=((200, 1), (2, 3, 4)), until_usec=7), Fault(BLACKOUT, 5),
                  Fault(CORRUPTION, 1, 2, 1e-5), Fault(DUPLICATION, value1=12.5)):
        table.add(fault)
    table.clear(1)
    assert round_trip(codec, table) == table


def test_the_empty_table_is_the_empty_datagram(codec):
    assert encode_table(codec, FaultTable()) == b""
    assert decode_table(DatagramParser().parse(b"")) == FaultTable()


def test_frames_follow_the_dialect(codec):
    table = FaultTable([(7, Fault(LOSS, 200, 1, 30, until_usec=5)), (9, Fault(PARTITION, groups=((200, 1), (2,))))])
    msgs = DatagramParser().parse(encode_table(codec, table))
    assert {m.get_msgId() for m in msgs} == {mav.MAVLINK_MSG_ID_SS_LINK_FAULT}
    assert [(m.fault_id, m.kind, m.node_a, m.node_b, m.value1, m.until_usec) for m in msgs] == [
        (7, LOSS, 200, 1, 30.0, 5), (9, PARTITION, 200, 0, 1.0, 0), (9, PARTITION, 1, 0, 1.0, 0), (9, PARTITION, 2, 0, 2.0, 0)]


def test_decode_ignores_other_messages(codec):
    data = codec.encode(codec.mav.system_time_encode(0, 5)) + encode_table(codec, FaultTable([(3, Fault(BLACKOUT, 2))]))
    assert list(decode_table(DatagramParser().parse(data))) == [(3, Fault(BLACKOUT, 2))]


def frame(codec, fault_id, kind, node_a=0, node_b=0, value1=0.0, until=0):
    return codec.encode(codec.mav.ss_link_fault_encode(fault_id, kind, node_a, node_b, value1, 0.0, until))


@pytest.mark.parametrize("frames, problem", [
    ([(3, LOSS, 0, 0, 1.0), (3, LOSS, 0, 0, 2.0)], "duplicate fault id 3"),
    ([(3, PARTITION, 1, 0, 1.0), (3, LOSS, 0, 0, 2.0)], "duplicate fault id 3"),
    ([(3, LOSS, 0, 0, 2.0), (3, PARTITION, 1, 0, 1.0)], "duplicate fault id 3"),
    ([(3, PARTITION, 1, 0, 1.0, 5), (3, PARTITION, 2, 0, 2.0, 6)], "duplicate fault id 3"),
    ([(3, PARTITION, 1, 0, 1.0), (3, PARTITION, 1, 0, 2.0)], "cobot-1 is in two partition groups"),
    ([(3, PARTITION, 1, 0, 1.0), (3, PARTITION, 2, 0, 1.0)], "at least two groups"),
    ([(0, LOSS, 0, 0, 1.0)], "fault id 0 outside"),
    ([(1, LOSS, 0, 0, 300.0)], "loss 300% outside"),
    ([(1, 42)], "unknown fault kind 42"),
])
def test_decode_rejects_bad_tables(codec, frames, problem):
    data = b"".join(frame(codec, *f) for f in frames)
    with pytest.raises(FaultError, match=problem):
        decode_table(DatagramParser().parse(data))


# --- wording -------------------------------------------------------------------------------------

@pytest.mark.parametrize("fault, text", [
    (Fault(LOSS, 200, 1, 30, until_usec=42_000_000), "30% loss on homebase-cobot-1 until t=42.0 s"),
    (Fault(LOSS, 3, value1=2.5), "2.5% loss on every link of cobot-3 until cleared"),
    (Fault(LATENCY, value1=120, value2=20), "120 ms ±20 ms latency on every link until cleared"),
    (Fault(LATENCY, 1, 2, 80), "80 ms latency on cobot-1-cobot-2 until cleared"),
    (Fault(BANDWIDTH, value1=9600, until_usec=1_250_000), "9600 bit/s bandwidth on every link until t=1.2 s"),
    (Fault(PARTITION, groups=((200, 1), (2, 3))), "partition homebase,cobot-1 | cobot-2,cobot-3 until cleared"),
    (Fault(BLACKOUT, 4), "blackout of cobot-4 until cleared"),
    (Fault(CORRUPTION, value1=1e-5), "bit error rate 1e-05 on every link until cleared"),
    (Fault(DUPLICATION, 200, value1=5), "5% duplication on every link of homebase until cleared"),
])
def test_describe(fault, text):
    assert describe(fault) == text


def test_table_lines():
    table = FaultTable([(2, Fault(BLACKOUT, 4)), (5, Fault(LOSS, value1=1))])
    assert table.lines() == ["#2 blackout of cobot-4 until cleared", "#5 1% loss on every link until cleared"]
