"""Zenoh key layout of a swarm."""

import pytest

from fsw.core.keys import (
    DEFAULT_SWARM, HOMEBASE_NODE, HOMEBASE_SYSID, SIM_NODE, Keys, cobot_node, host_name, radio_node_name, sysid_of_cobot_node,
)


def test_default_swarm_layout():
    k = Keys()
    assert k.swarm == DEFAULT_SWARM == "titan"
    assert k.root == "ss/titan"
    assert k.alive("cobot-1") == "ss/titan/alive/cobot-1"
    assert k.hosted("host-1", "cobot-2") == "ss/titan/hosted/host-1/cobot-2"
    assert k.radio("homebase") == "ss/titan/radio/homebase"
    assert k.status("sim") == "ss/titan/status/sim"
    assert k.clock == "ss/titan/sim/clock"
    assert k.sim_links == "ss/titan/sim/links"
    assert k.sim_links_of("cobot-3") == "ss/titan/sim/links/cobot-3"
    assert k.sim_lockstep == "ss/titan/sim/lockstep"


def test_other_swarm():
    k = Keys("test-run_2")
    assert k.alive("x") == "ss/test-run_2/alive/x"


@pytest.mark.parametrize("bad", ["", "a/b", "a*", "$x", "a?", "#"])
def test_invalid_swarm_names(bad):
    with pytest.raises(ValueError):
        Keys(bad)


def test_parsers_invert_builders():
    k = Keys("s1")
    for sysid in (1, 7, 250):
        host = host_name([sysid, sysid + 3])
        assert host == f"host-{sysid}"
        node = cobot_node(sysid)
        assert k.host_of(k.hosted(host, node)) == host
        assert k.node_of(k.hosted(host, node)) == node
        assert k.node_of(k.alive(node)) == node
        assert k.node_of(k.radio(node)) == node
        assert sysid_of_cobot_node(node) == sysid


def test_cobot_node_names():
    assert cobot_node(12) == "cobot-12"
    assert sysid_of_cobot_node(HOMEBASE_NODE) is None
    assert sysid_of_cobot_node(SIM_NODE) is None
    assert sysid_of_cobot_node("cobot-") is None
    assert sysid_of_cobot_node("cobot-x1") is None
    assert sysid_of_cobot_node("xcobot-1") is None


def test_radio_node_names():
    assert radio_node_name(HOMEBASE_SYSID) == HOMEBASE_NODE
    assert radio_node_name(7) == "cobot-7"
    assert sysid_of_cobot_node(radio_node_name(7)) == 7
