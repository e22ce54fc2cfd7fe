"""The launcher's plan: how Cobots are spread over hosts, which processes a launch (or a join)
starts, one status row per Cobot, and what it says when a host or a Cobot stops."""

from pathlib import Path

import pytest

from fsw.core.keys import Keys
from fsw.launcher import Launcher, default_hosts, spread


def launcher(**kw):
    args = dict(cobots=5, speed=1.0, duration=None, run_dir=Path("/tmp/run"), keys=Keys(), router="tcp/127.0.0.1:7447",
                batteries=[], table=False)
    args.update(kw)
    return Launcher(**args)


def test_spread_keeps_consecutive_ids_in_groups_that_differ_by_one_at_most():
    assert spread([1, 2, 3, 4, 5], 2) == [[1, 2, 3], [4, 5]]
    assert spread(list(range(1, 49)), 2) == [list(range(1, 25)), list(range(25, 49))]
    assert spread([7], 1) == [[7]]
    assert spread([1, 2, 3], 3) == [[1], [2], [3]]
    with pytest.raises(ValueError):
        spread([1, 2], 3)


@pytest.mark.parametrize("cobots,cpus,hosts", [(48, 2, 2), (1, 2, 1), (6, 2, 1), (16, 2, 1), (31, 2, 1), (32, 2, 2),
                                               (40, 8, 2), (100, 4, 4), (3, None, 1)])
def test_one_host_per_core_while_each_gets_16_cobots_and_at_least_one(cobots, cpus, hosts):
    assert default_hosts(cobots, cpus) == hosts


def _hosts(lau):
    return {c.name: (c.cobots, c.argv[c.argv.index("--sysid") + 1]) for c in lau.children if c.cobots}


def test_a_launch_starts_sim_homebase_and_the_hosts():
    lau = launcher(hosts=2)
    assert [c.name for c in lau.children] == ["sim", "homebase", "host-1", "host-4"]
    assert _hosts(lau) == {"host-1": ([1, 2, 3], "1-3"), "host-4": ([4, 5], "4-5")}
    assert list(lau.views) == ["sim", "homebase", "cobot-1", "cobot-2", "cobot-3", "cobot-4", "cobot-5"]
    sim = lau.children[0].argv
    assert sim[sim.index("--await-cobots") + 1] == "5"  # simulation time starts once they are up


def test_process_per_cobot():
    lau = launcher(cobots=3, process_per_cobot=True)
    assert _hosts(lau) == {"host-1": ([1], "1"), "host-2": ([2], "2"), "host-3": ([3], "3")}


def test_a_join_starts_hosts_only_for_its_own_system_ids():
    lau = launcher(cobots=8, hosts=2, first_sysid=17, join=True, router="tcp/192.0.2.7:7447")
    assert [c.name for c in lau.children] == ["host-17", "host-21"]
    assert _hosts(lau) == {"host-17": ([17, 18, 19, 20], "17-20"), "host-21": ([21, 22, 23, 24], "21-24")}
    assert all(c.argv[c.argv.index("--router") + 1] == "tcp/192.0.2.7:7447" for c in lau.children)
    assert list(lau.views) == [f"cobot-{k}" for k in range(17, 25)]


def test_the_status_table_has_a_row_per_cobot():
    rows = launcher(hosts=2).rows()
    assert [r.split()[0] for r in rows[1:-1]] == ["sim", "homebase", "cobot-1", "cobot-2", "cobot-3", "cobot-4", "cobot-5"]


def test_a_host_that_exits_is_reported_with_each_of_its_cobots(capsys):
    lau = launcher(hosts=2)
    host = next(c for c in lau.children if c.name == "host-4")
    lau._report_exit(host, -9)
    out = capsys.readouterr().out
    assert "!! host-4 exited with status -9 (cobots 4, 5); log: /tmp/run/logs/host-4.out" in out
    assert "!! cobot-4 exited with status -9; log: /tmp/run/logs/cobot-4.log" in out
    assert "!! cobot-5 exited with status -9; log: /tmp/run/logs/cobot-5.log" in out
    assert "cobot-3" not in out
    assert not lau.views["cobot-4"].alive


def test_a_cobot_joined_from_another_machine_gets_a_row():
    lau = launcher(cobots=2)
    lau._on_presence("ss/titan/alive/cobot-17", True)
    lau._on_presence("ss/titan/alive/homebase", True)
    rows = {r.split()[0]: r.split()[1] for r in lau.rows()[1:-1]}
    assert rows["cobot-17"] == "yes" and rows["cobot-1"] == "NO"
    lau._on_presence("ss/titan/alive/cobot-17", False)
    assert {r.split()[0]: r.split()[1] for r in lau.rows()[1:-1]}["cobot-17"] == "NO"
