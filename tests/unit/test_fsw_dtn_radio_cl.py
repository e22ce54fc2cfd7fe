"""Bundle agents on the radio mesh (tests/unit/test_fsw_core_radio.py's shared air): bundles cross
a chain of radio hops as the radio's own traffic, its loss and partitions apply, and what a
partition holds back arrives once it heals."""

from fsw.core.faults import PARTITION, Fault, FaultTable
from fsw.dtn.agent import Agent
from fsw.dtn.bundle import BundleFlag, endpoint
from fsw.dtn.radio_cl import RadioConvergence, node_name, radio_node
from fsw.dtn.store import BundleStore
from tests.unit.test_fsw_core_radio import HB, Air, entry

EPOCH_MS = 800_000_000_000
HOUR_MS = 3_600_000


class DtnAir(Air):
    """The shared air with a bundle agent on each node's radio."""

    def __init__(self, nodes, entries, mode="epidemic"):
        super().__init__(nodes, entries)
        self.delivered = {n: [] for n in nodes}
        self.cl = {}
        for n, mesh in self.nodes.items():
            agent = Agent(node_name(n), BundleStore(":memory:", 10_000_000), lambda peer, frame: None,
                          self.delivered[n].append, mode=mode)
            self.cl[n] = RadioConvergence(agent, mesh, EPOCH_MS)

    def step(self):
        super().step()
        for cl in self.cl.values():
            cl.step(self.now)

    def submit(self, src, dst, count):
        agent = self.cl[src].agent
        for i in range(count):
            agent.submit("science", endpoint(node_name(dst), "science"), f"{src}:{i}".encode(),
                         self.cl[src].dtn_time(self.now), HOUR_MS)

    def payloads(self, node):
        return sorted(b.payload for b in self.delivered[node] if not b.primary.flags & BundleFlag.ADMIN_RECORD)

    def fault(self, *faults):
        table = FaultTable()
        for f in faults:
            table.add(f)
        self.faults.update(table)


CHAIN = [entry(HB, 1), entry(1, 2)]


def test_names_of_radio_nodes():
    assert (node_name(HB), node_name(7), node_name(250)) == ("homebase", "cobot-7", None)
    assert (radio_node("homebase"), radio_node("cobot-7"), radio_node("earth")) == (HB, 7, None)


def test_bundles_cross_two_radio_hops_each_once():
    air = DtnAir([HB, 1, 2], CHAIN)
    air.run(3.0)  # beacons: the nodes learn their neighbours
    air.submit(2, HB, 20)
    air.run(10.0)
    assert air.payloads(HB) == sorted(f"2:{i}".encode() for i in range(20))
    assert air.cl[1].agent.counters.received == 20  # through the relay's store


def test_radio_loss_on_a_hop_costs_retransmissions_not_bundles():
    air = DtnAir([HB, 1, 2], [entry(HB, 1), entry(1, 2, loss=0.3)])
    air.run(3.0)
    air.submit(2, HB, 20)
    air.run(30.0)
    assert air.payloads(HB) == sorted(f"2:{i}".encode() for i in range(20))
    assert air.cl[2].agent.counters.sent > 20


def test_a_partition_holds_bundles_back_until_it_heals():
    air = DtnAir([HB, 1, 2], CHAIN)
    air.run(3.0)
    air.fault(Fault(PARTITION, groups=((HB, 1), (2,))))
    air.run(5.0)  # the partition shows in the contacts
    air.submit(2, HB, 5)
    air.run(20.0)
    assert air.payloads(HB) == [] and len(air.cl[2].agent.held()) == 5
    air.fault()
    air.run(15.0)
    assert air.payloads(HB) == sorted(f"2:{i}".encode() for i in range(5))


def test_a_bundle_for_a_node_not_on_the_radio_waits_in_the_store():
    air = DtnAir([HB, 1], [entry(HB, 1)], mode="spray")
    air.run(3.0)
    air.cl[HB].agent.submit("science", endpoint("earth", "science"), b"for earth", air.cl[HB].dtn_time(air.now), HOUR_MS)
    air.run(5.0)
    assert len(air.cl[HB].agent.held()) == 1  # spray: half its copies went to cobot-1, the rest waits for Earth
    assert air.cl[HB].unroutable == 0
