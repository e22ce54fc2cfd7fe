"""`shapeshifter fault`: bad input exits 2 before any transport exists; the table protocol on a fake transport."""

import re

import pytest

import ground.fault
from fsw.cli import main
from fsw.core.faults import BLACKOUT, LOSS, Fault, FaultTable, decode_table, encode_table
from fsw.core.keys import Keys
from fsw.core.mavlink import Codec, DatagramParser
from fsw.core.transport import TransportError

KEYS = Keys()
SWARM_CODEC = Codec(200, 191)


class FakeTransport:
    """Stands in for Transport: replays given samples on subscribe, records puts."""

    instances: list["FakeTransport"] = []
    samples: dict[str, list[bytes]] = {}
    reachable = True
    spacing_s = 0.001

    def __init__(self, endpoint):
        self.endpoint = endpoint
        self.puts: list[tuple[str, bytes]] = []
        self.closed = False
        FakeTransport.instances.append(self)

    def open(self, loop):
        if not self.reachable:
            raise TransportError(f"cannot open Zenoh client session on {self.endpoint}: timeout")
        self.loop = loop
        return self

    def publisher(self, key):
        transport = self

        class Publisher:
            def put(self, payload):
                transport.puts.append((key, payload))
        return Publisher()

    def subscribe(self, key, handler):
        for n, payload in enumerate(self.samples.get(key, [])):
            self.loop.call_later(self.spacing_s * (n + 1), handler, key, payload)

    def close(self):
        self.closed = True


@pytest.fixture
def fake(monkeypatch):
    monkeypatch.setattr(ground.fault, "Transport", FakeTransport)
    monkeypatch.setattr(ground.fault, "TABLE_WAIT_S", 0.05)
    monkeypatch.setattr(ground.fault, "CLOCK_WAIT_S", 0.05)
    monkeypatch.setattr(ground.fault, "PUT_SETTLE_S", 0.0)
    FakeTransport.instances, FakeTransport.samples, FakeTransport.reachable, FakeTransport.spacing_s = [], {}, True, 0.001
    return FakeTransport


def clock(ms):
    return SWARM_CODEC.encode(SWARM_CODEC.mav.system_time_encode(0, ms))


def tables(fake):
    return [decode_table(DatagramParser().parse(payload)) for t in fake.instances for key, payload in t.puts
            if key == KEYS.ctl_faults]


# --- bad input: exit 2, no transport -------------------------------------------------------------

@pytest.mark.parametrize("argv, problem", [
    ([], "give a fault command"),
    (["loss", "30"], "one of the arguments --link --node --all is required"),
    (["loss", "30", "--all", "--node", "cobot-1"], "not allowed with argument"),
    (["loss", "lots", "--all"], "invalid float value: 'lots'"),
    (["loss", "150", "--all"], r"loss 150% outside 0\.\.100"),
    (["loss", "30", "--link", "cobot-1"], "bad link 'cobot-1'"),
    (["loss", "30", "--node", "cobot-x"], "unknown node 'cobot-x'"),
    (["latency", "-5", "--all"], "latency -5 ms is negative"),
    (["latency", "5", "--jitter", "-1", "--all"], "jitter -1 ms is negative"),
    (["bandwidth", "0", "--all"], "bandwidth 0 bit/s must be > 0"),
    (["corrupt", "1.5", "--all"], r"bit error rate 1.5 outside 0\.\.1"),
    (["duplicate", "101", "--all"], r"duplication 101% outside"),
    (["partition", "homebase,cobot-1"], "at least two groups"),
    (["partition", "homebase,cobot-1", "cobot-1,cobot-2"], "cobot-1 is in two partition groups"),
    (["blackout", "all"], "a blackout needs one node, not all"),
    (["blackout", "sim"], "unknown node 'sim'"),
    (["loss", "30", "--all", "--duration", "-1"], "argument --duration"),
    (["clear", "x"], "'x' is not a fault id"),
    (["clear", "0"], "'0' is not a fault id"),
    (["loss", "30", "--all", "--swarm", "a/b"], "invalid swarm name 'a/b'"),
    (["--scenario", "missing.toml"], "missing.toml: cannot read"),
    (["--scenario", "s.toml", "list"], "give either --scenario or the list command, not both"),
])
def test_bad_arguments_exit_2_and_touch_nothing(fake, capsys, argv, problem):
    with pytest.raises(SystemExit) as exit_:
        main(["fault", *argv])
    assert exit_.value.code == 2
    assert fake.instances == []
    assert re.search(problem, capsys.readouterr().err)


def test_a_bad_scenario_step_publishes_nothing(fake, tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[[steps]]\nat = 1\nclear = "all"\n\n[[steps]]\nat = 2\nfault = "loss"\nnode = "all"\npercent = 500\n')
    with pytest.raises(SystemExit) as exit_:
        main(["fault", "--scenario", str(path)])
    assert exit_.value.code == 2 and fake.instances == []
    assert f"{path}: step 2: loss 500% outside 0..100" in capsys.readouterr().err


# --- the table protocol --------------------------------------------------------------------------

def test_no_router_is_exit_1_with_a_message(fake, capsys):
    fake.reachable = False
    assert main(["fault", "list", "--router", "tcp/127.0.0.1:1"]) == 1
    assert "cannot reach the swarm's router at tcp/127.0.0.1:1" in capsys.readouterr().err


def test_a_new_fault_adds_to_the_current_table(fake, capsys):
    current = FaultTable([(4, Fault(BLACKOUT, 3))])
    fake.samples = {KEYS.ctl_faults: [encode_table(SWARM_CODEC, current)], KEYS.clock: [clock(10_000)]}
    assert main(["fault", "loss", "30", "--link", "homebase-cobot-1", "--duration", "20"]) == 0
    assert tables(fake) == [FaultTable([(4, Fault(BLACKOUT, 3)), (5, Fault(LOSS, 200, 1, 30, until_usec=30_000_000))])]
    assert capsys.readouterr().out == "added #5 30% loss on homebase-cobot-1 until t=30.0 s\n"
    assert fake.instances[0].closed


def test_with_nobody_answering_the_table_starts_empty(fake):
    assert main(["fault", "--swarm", "other", "blackout", "cobot-2", "--router", "tcp/127.0.0.1:7448"]) == 0
    transport = fake.instances[0]
    assert transport.endpoint == "tcp/127.0.0.1:7448"
    assert [key for key, _ in transport.puts] == ["ss/other/ctl/faults"]
    assert decode_table(DatagramParser().parse(transport.puts[0][1])) == FaultTable([(1, Fault(BLACKOUT, 2))])


def test_duration_without_a_clock_is_exit_1_and_publishes_nothing(fake, capsys):
    assert main(["fault", "loss", "30", "--all", "--duration", "5"]) == 1
    assert tables(fake) == [] and "is the simulator running?" in capsys.readouterr().err


def test_ended_faults_are_dropped_before_the_change(fake):
    current = FaultTable([(1, Fault(LOSS, value1=1, until_usec=5_000_000)), (2, Fault(BLACKOUT, 3))])
    fake.samples = {KEYS.ctl_faults: [encode_table(SWARM_CODEC, current)], KEYS.clock: [clock(6_000)]}
    assert main(["fault", "clear", "2"]) == 0
    assert tables(fake) == [FaultTable()]


def test_clear_all_and_clear_of_an_unknown_id(fake, capsys):
    fake.samples = {KEYS.ctl_faults: [encode_table(SWARM_CODEC, FaultTable([(1, Fault(BLACKOUT, 3)), (2, Fault(BLACKOUT, 4))]))]}
    assert main(["fault", "clear", "7"]) == 1
    assert tables(fake) == [] and "no fault #7 (active: #1, #2)" in capsys.readouterr().err
    assert main(["fault", "clear"]) == 0
    assert tables(fake) == [FaultTable()] and capsys.readouterr().out == "cleared #1, #2\n"


def test_list_prints_and_publishes_nothing(fake, capsys):
    fake.samples = {KEYS.ctl_faults: [encode_table(SWARM_CODEC, FaultTable([(3, Fault(BLACKOUT, 3))]))],
                    KEYS.clock: [clock(2_500)]}
    assert main(["fault", "list"]) == 0
    assert capsys.readouterr().out == "1 active fault(s) at t=2.5 s\n#3 blackout of cobot-3 until cleared\n"
    assert tables(fake) == []


def test_a_scenario_plays_on_simulation_time(fake, tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[[steps]]\nat = 0\nfault = "loss"\nnode = "all"\npercent = 10\nduration = 5\n\n'
                    '[[steps]]\nat = 2\nclear = "all"\n')
    fake.spacing_s = 0.01  # the table and the first clock come together: the scenario starts at t=1.0 s
    fake.samples = {KEYS.ctl_faults: [b""], KEYS.clock: [clock(ms) for ms in (1000, 1500, 2000, 2500, 3000, 3500)]}
    assert main(["fault", "--scenario", str(path)]) == 0
    assert tables(fake) == [FaultTable([(1, Fault(LOSS, value1=10, until_usec=6_000_000))]), FaultTable()]
    out = capsys.readouterr().out.splitlines()
    assert out == [f"{path}: 2 step(s) from t=1.0 s", "t=1.0 s step 1: added #1 10% loss on every link until t=6.0 s",
                   "t=3.0 s step 2: cleared 1 fault(s)"]


def test_a_scenario_without_a_clock_is_exit_1(fake, tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[[steps]]\nat = 0\nclear = "all"\n')
    assert main(["fault", "--scenario", str(path)]) == 1
    assert tables(fake) == [] and "no simulation clock" in capsys.readouterr().err



def test_a_scenario_stops_when_the_clock_does(fake, tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[[steps]]\nat = 0\nclear = "all"\n\n[[steps]]\nat = 60\nclear = "all"\n')
    fake.samples = {KEYS.ctl_faults: [b""], KEYS.clock: [clock(1000)]}
    assert main(["fault", "--scenario", str(path)]) == 1
    assert tables(fake) == [FaultTable()]
    assert "the simulation clock stopped at t=1.0 s before step 2; steps 2..2 were not applied" in capsys.readouterr().err
