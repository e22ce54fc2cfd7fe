"""The radios of one process: neighbours in the process hear each other through the same mesh
layer as across processes (links, faults), floods reach every other node, unicast only its hop."""

from fsw.core.faults import BLACKOUT, Fault, FaultTable, encode_table
from fsw.core.mavlink import Codec
from fsw.core.radio import BROADCAST
from fsw.core.radio_port import Air, RadioPort
from fsw.core.transport import Publisher
from sim_bridge.radio_model import Link as SimLink, encode_link_frames, node_shares
from tests.unit.test_fsw_core_radio import data, entry

STEP_US = 4000


def ports(*nodes):
    air = Air("host-test")
    return air, {n: RadioPort(f"cobot-{n}", n, n, air) for n in nodes}


def with_links(ports_by_node, *entries, now=0):
    for port in ports_by_node.values():
        port.links.update(entries, now)


def test_every_transmission_reaches_every_other_node_of_the_process_and_only_its_hop_takes_a_unicast():
    air, p = ports(1, 2, 3)
    with_links(p, entry(1, 2), entry(1, 3))
    air.transmit(p[1], data(tx=1, dst=BROADCAST, next_hop=BROADCAST, payload=b"all"))
    assert (len(p[1].heard), len(p[2].heard), len(p[3].heard)) == (0, 1, 1)
    air.transmit(p[1], data(tx=1, dst=3, next_hop=3, seq=1, payload=b"three"))
    air.transmit(p[1], data(tx=1, dst=9, next_hop=9, seq=2, payload=b"nine"))  # a node of another process
    assert (len(p[1].heard), len(p[2].heard), len(p[3].heard)) == (0, 3, 3)  # all occupy the air
    got = {n: p[n].poll(STEP_US) + p[n].poll(2 * STEP_US) for n in (2, 3)}  # after the radio's own delay
    assert got == {2: [b"all"], 3: [b"all", b"three"]}


def test_neighbours_in_a_process_talk_through_the_mesh_layer():
    air, p = ports(1, 2)
    with_links(p, entry(1, 2))
    now = 0
    for k in range(400):  # beacons find the route; frames then go unicast
        now = k * STEP_US
        for port in p.values():
            port.poll(now)
    assert p[1].send(b"frames for two", 2)
    got = []
    for k in range(400, 410):
        got += p[2].poll(k * STEP_US)
        p[1].poll(k * STEP_US)
        got += p[2].poll(k * STEP_US)
    assert got == [b"frames for two"]
    assert p[1].mesh.router.next_hop(2) == 2


def test_the_nodes_of_a_process_share_one_beacon_decode():
    air, p = ports(1, 2, 3)
    assert p[1].mesh.beacons is p[2].mesh.beacons is p[3].mesh.beacons is air.beacons
    with_links(p, entry(1, 2), entry(1, 3), entry(2, 3))
    for k in range(300):  # a second of beacons: each node learns the others' link state
        for port in p.values():
            port.poll(k * STEP_US)
    assert all(sorted(port.mesh.lsdb.reported(n)) == sorted({1, 2, 3} - {n})
               for port in p.values() for n in p if n != port.node_id)


def test_the_channel_applies_to_neighbours_in_a_process_too():
    """No entry in the propagation table, no hearing: a local neighbour is no exception."""
    air, p = ports(1, 2)
    with_links(p, entry(1, 3))
    p[1].send(b"x", BROADCAST)
    delivered = []
    for k in range(50):
        for port in p.values():
            delivered += port.poll(k * STEP_US)
    assert delivered == []
    assert p[2].mesh.book.peer(1).lost > 0


def test_a_fault_table_reaches_every_node_and_cuts_them():
    air, p = ports(1, 2)
    with_links(p, entry(1, 2))
    table = FaultTable()
    table.add(Fault(BLACKOUT, 2))
    air._fault_table.put(encode_table(Codec(200, 191), table))
    p[1].poll(0)
    assert all(port.faults.effect(1, 2, 0).cut for port in p.values())
    assert [f.kind for _, f in p[2].fault_table] == [BLACKOUT]


def test_what_arrives_from_other_processes_is_handed_to_every_node_and_a_bad_batch_counted():
    air, p = ports(1, 2)
    air._remote._items.extend([
        data(tx=7, dst=BROADCAST, next_hop=BROADCAST) + data(tx=7, dst=2, next_hop=2, seq=1),  # one step of a process
        data(tx=8, dst=5, next_hop=5, seq=2) + b"\xa1\x01"])  # a packet, then garbage
    air.pump()
    assert (len(p[1].heard), len(p[2].heard)) == (3, 3)
    assert air.malformed == 1 and air.dropped == 1
    assert p[2].heard[1].dst == 2  # handed over decoded, once for every receiver


class Sent:
    """Stands in for a Zenoh publisher: what was put."""

    def __init__(self):
        self.puts = []

    def put(self, payload):
        self.puts.append(payload)


def test_a_step_of_transmissions_leaves_the_process_as_one_message():
    air, p = ports(1, 2)
    sent = Sent()
    air._publisher = Publisher(sent)
    packets = [data(tx=1, dst=BROADCAST, next_hop=BROADCAST), data(tx=2, dst=9, next_hop=9, seq=1)]
    air.transmit(p[1], packets[0])
    air.transmit(p[2], packets[1])
    assert sent.puts == []  # nothing crosses Zenoh before the step ends
    air.flush()
    air.flush()  # an empty step sends nothing
    assert sent.puts == [b"".join(packets)]
    assert [len(p[1].heard), len(p[2].heard)] == [1, 1]  # the process's own nodes heard it at once


def test_a_stopped_node_hears_nothing_more():
    air, p = ports(1, 2)
    p[2].close()
    air.transmit(p[1], data(tx=1, dst=BROADCAST, next_hop=BROADCAST))
    assert p[2].heard == []


def test_the_link_share_from_the_simulator_is_read_and_a_bad_frame_in_it_counted():
    sim = Codec(250, 0)
    links = [SimLink(1, 2, True, 0, 12.5, 80.0, 0.25, 700_000), SimLink(1, 200, False, 1, 30.0, 40.0, 0.5, 350_000)]
    share = node_shares(encode_link_frames(sim, 1_000_000, links), [1, 2, 200])[1]
    air, p = ports(1)
    p[1].link_table.put(share)
    p[1].poll(1_000_000)
    assert p[1].links.link(2, 1, 1_000_000) == (1, 2, 0.25, 700_000, 80.0, 12.5, 1, 0)
    assert p[1].links.link(1, 200, 1_000_000).loss == 0.5 and p[1].links.peers(1, 1_000_000)[1][0] == 200
    assert p[1]._links_parser.dropped == 0
    p[1].link_table.put(share[:-1] + bytes([share[-1] ^ 0xFF]))  # the last frame's CRC broken
    p[1].poll(1_100_000)
    assert p[1]._links_parser.dropped == 1
    assert p[1].links.link(1, 2, 1_100_000) is not None and p[1].links.link(1, 200, 1_100_000) is None


def test_a_fault_table_republished_unchanged_changes_nothing():
    air, p = ports(1, 2)
    table = FaultTable()
    table.add(Fault(BLACKOUT, 2))
    payload = encode_table(Codec(200, 191), table)
    air._fault_table.put(payload)
    p[1].poll(0)
    version = p[1].faults.version
    air._fault_table.put(payload)  # the keeper's republish, every second
    p[1].poll(STEP_US)
    assert p[1].faults.version == version
    air._fault_table.put(b"")  # cleared
    p[1].poll(2 * STEP_US)
    assert p[1].faults.version != version and not p[1].faults.effect(1, 2, 2 * STEP_US).cut
