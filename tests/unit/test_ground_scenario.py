"""Fault scenarios: TOML and YAML files, every error naming file, step and problem, nothing partial."""

import re
import sys
import types

import pytest

from fsw.core.faults import BLACKOUT, LATENCY, LOSS, PARTITION, Fault, FaultTable
from ground.scenario import ScenarioError, Step, parse_scenario

TOML = """
[[steps]]
fault = "loss"
percent = 30
link = "homebase-cobot-1"
duration = 20
at = 5.0

[[steps]]
at = 8
fault = "latency"
node = 2
ms = 200
jitter = 50

[[steps]]
at = 10
fault = "partition"
groups = ["homebase,cobot-1", ["cobot-2", 3]]

[[steps]]
at = 12
fault = "blackout"
node = "cobot-4"

[[steps]]
at = 30
clear = "all"
"""

STEPS = [
    Step(5.0, Fault(LOSS, 200, 1, 30), 20.0),
    Step(8.0, Fault(LATENCY, 2, 0, 200, 50)),
    Step(10.0, Fault(PARTITION, groups=((200, 1), (2, 3)))),
    Step(12.0, Fault(BLACKOUT, 4)),
    Step(30.0, None),
]

YAML = """
- {at: 5.0, fault: loss, link: homebase-cobot-1, percent: 30, duration: 20}
- {at: 8, fault: latency, node: 2, ms: 200, jitter: 50}
- {at: 10, fault: partition, groups: ["homebase,cobot-1", [cobot-2, 3]]}
- {at: 12, fault: blackout, node: cobot-4}
- {at: 30, clear: all}
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def toml_step(body):
    return f'[[steps]]\nat = 1\nfault = "loss"\nnode = "all"\npercent = 5\n\n[[steps]]\n{body}\n'


def test_toml_example(tmp_path):
    assert parse_scenario(write(tmp_path, TOML)) == STEPS


def test_yaml_example(tmp_path):
    pytest.importorskip("yaml")
    assert parse_scenario(write(tmp_path, YAML, "s.yaml")) == STEPS
    assert parse_scenario(write(tmp_path, "steps:\n" + YAML.replace("\n-", "\n  -"), "s.yml")) == STEPS


def test_yaml_is_read_with_safe_load_when_pyyaml_is_there(tmp_path, monkeypatch):
    stub = types.SimpleNamespace(safe_load=lambda text: [{"at": 1, "clear": "all"}], YAMLError=ValueError)
    monkeypatch.setitem(sys.modules, "yaml", stub)
    assert parse_scenario(write(tmp_path, "ignored", "s.yaml")) == [Step(1.0, None)]


def test_yaml_without_pyyaml_says_so(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "yaml", None)
    path = write(tmp_path, YAML, "s.yml")
    with pytest.raises(ScenarioError, match=f"^{re.escape(str(path))}: YAML needs PyYAML, which is not installed; write the scenario in TOML"):
        parse_scenario(path)


def test_steps_apply_on_simulation_time():
    table = FaultTable([(1, Fault(BLACKOUT, 9))])
    assert STEPS[0].apply(table, 3_000_000) == "added #2 30% loss on homebase-cobot-1 until t=23.0 s"
    assert STEPS[1].apply(table, 4_000_000) == "added #3 200 ms ±50 ms latency on every link of cobot-2 until cleared"
    assert STEPS[4].apply(table, 5_000_000) == "cleared 3 fault(s)"
    assert len(table) == 0


@pytest.mark.parametrize("body, problem", [
    ('fault = "loss"\nnode = "all"\npercent = 5', "'at' is missing"),
    ('at = "soon"\nclear = "all"', "'at' must be a number, not 'soon'"),
    ('at = true\nclear = "all"', "'at' must be a number, not True"),
    ('at = -1\nclear = "all"', "at -1 s is negative"),
    ('at = 0.5\nclear = "all"', r"at 0.5 s is before step 1 \(at 1 s\)"),
    ("at = 2", "a step has exactly one of 'fault' or 'clear'"),
    ('at = 2\nclear = "all"\nfault = "loss"', "a step has exactly one of 'fault' or 'clear'"),
    ('at = 2\nclear = 3', "'clear' must be all, not 3"),
    ('at = 2\nclear = "all"\nnode = "all"', "unknown key\\(s\\) 'node': expected at, clear"),
    ('at = 2\nfault = "jam"', "'fault' must be one of loss, latency, .*, not 'jam'"),
    ('at = 2\nfault = "loss"\nnode = "all"\nprecent = 5', "unknown key\\(s\\) 'precent'"),
    ('at = 2\nfault = "loss"\nnode = "all"', "'percent' is missing"),
    ('at = 2\nfault = "loss"\nnode = "all"\npercent = "lots"', "'percent' must be a number, not 'lots'"),
    ('at = 2\nfault = "loss"\nnode = "all"\npercent = 130', r"loss 130% outside 0\.\.100"),
    ('at = 2\nfault = "duplicate"\nnode = "all"\npercent = -3', r"duplication -3% outside 0\.\.100"),
    ('at = 2\nfault = "corrupt"\nnode = "all"\nber = 2', r"bit error rate 2 outside 0\.\.1"),
    ('at = 2\nfault = "latency"\nnode = "all"\nms = -1', "latency -1 ms is negative"),
    ('at = 2\nfault = "latency"\nnode = "all"\nms = 1\njitter = -1', "jitter -1 ms is negative"),
    ('at = 2\nfault = "bandwidth"\nnode = "all"\nbits_per_s = 0', "bandwidth 0 bit/s must be > 0"),
    ('at = 2\nfault = "loss"\npercent = 5', "loss needs exactly one of link or node"),
    ('at = 2\nfault = "loss"\nlink = "1-2"\nnode = "3"\npercent = 5', "loss needs exactly one of link or node"),
    ('at = 2\nfault = "loss"\nnode = "cobot-x"\npercent = 5', "unknown node 'cobot-x'"),
    ('at = 2\nfault = "loss"\nnode = [1]\npercent = 5', r"'node' must be a node name, not \[1\]"),
    ('at = 2\nfault = "loss"\nlink = "cobot-1"\npercent = 5', "bad link 'cobot-1'"),
    ('at = 2\nfault = "loss"\nnode = "all"\npercent = 5\nduration = -2', "duration -2 s is negative"),
    ('at = 2\nfault = "blackout"', "'node' is missing"),
    ('at = 2\nfault = "blackout"\nnode = "all"', "a blackout needs one node, not all"),
    ('at = 2\nfault = "blackout"\nlink = "1-2"', "unknown key\\(s\\) 'link'"),
    ('at = 2\nfault = "partition"\ngroups = "1,2"', "'groups' must be a list of groups"),
    ('at = 2\nfault = "partition"\ngroups = ["1,2"]', "a partition needs at least two groups"),
    ('at = 2\nfault = "partition"\ngroups = ["1,2", "2,3"]', "cobot-2 is in two partition groups"),
    ('at = 2\nfault = "partition"\nnode = "all"\ngroups = ["1", "2"]', "unknown key\\(s\\) 'node'"),
])
def test_a_bad_step_names_file_step_and_problem(tmp_path, body, problem):
    path = write(tmp_path, toml_step(body))
    with pytest.raises(ScenarioError, match=f"^{re.escape(str(path))}: step 2: {problem}"):
        parse_scenario(path)


def test_a_step_that_is_not_a_mapping(tmp_path):
    path = write(tmp_path, "steps = [1]")
    with pytest.raises(ScenarioError, match=f"^{re.escape(str(path))}: step 1: a step is a mapping of keys, not 1"):
        parse_scenario(path)


@pytest.mark.parametrize("name, text, problem", [
    ("s.toml", "", "a scenario is a non-empty list of steps under 'steps'"),
    ("s.toml", "steps = []", "a scenario is a non-empty list of steps"),
    ("s.toml", "steps = [{at = 1, clear = 'all'}]\nspeed = 2", "a scenario is a non-empty list of steps"),
    ("s.toml", "[[steps]\nat = 1", "not valid TOML"),
    ("s.json", "{}", "unknown scenario format '.json': use .toml, .yaml or .yml"),
])
def test_bad_files(tmp_path, name, text, problem):
    path = write(tmp_path, text, name)
    with pytest.raises(ScenarioError, match=f"^{re.escape(str(path))}: {problem}"):
        parse_scenario(path)


def test_a_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=f"^{re.escape(str(tmp_path / 'nope.toml'))}: cannot read"):
        parse_scenario(tmp_path / "nope.toml")


def test_nothing_is_returned_when_a_late_step_is_bad(tmp_path):
    path = write(tmp_path, TOML + '\n[[steps]]\nat = 40\nfault = "loss"\nnode = "all"\npercent = 101\n')
    with pytest.raises(ScenarioError, match="step 6: loss 101%"):
        parse_scenario(path)
