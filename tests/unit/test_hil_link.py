"""The lockstep link between the simulator and its hosts, over real loopback TCP: framing, the
newest step for a host that fell behind, a host that is not reading, garbage, a host connecting
again, and the wake-ups that free each end's waiting thread."""

import socket
import threading
import time

import pytest

from hil.link import HEADER, MAX_FRAME, HostLink, LinkError, SimLinks, frame, host_name_of, split_frames

DEADLINE_S = 10.0


def test_frames_split_whole_and_keep_a_partial_one_for_the_next_read():
    buffer = bytearray(frame(b"one") + frame(b"") + frame(b"three")[:5])
    assert split_frames(buffer) == [b"one", b""]
    assert split_frames(buffer) == []
    buffer += frame(b"three")[5:]
    assert split_frames(buffer) == [b"three"]
    assert buffer == bytearray()


def test_a_length_beyond_the_largest_frame_is_garbage():
    with pytest.raises(LinkError, match="frame of"):
        split_frames(bytearray(HEADER.pack(MAX_FRAME + 1)))
    assert split_frames(bytearray(HEADER.pack(MAX_FRAME))) == []  # the largest is waited for


@pytest.mark.parametrize("bad", [b"", b"host/1", b"host\n", "h\u00f6st".encode(), b"h" * 65])
def test_a_host_name_is_short_printable_ascii_without_a_slash(bad):
    with pytest.raises(LinkError):
        host_name_of(bad)
    assert host_name_of(b"host-17") == "host-17"


class Sim:
    """A SimLinks and what it reported."""

    def __init__(self):
        self.messages: list[tuple[str, bytes]] = []
        self.changes: list[tuple[str, bool]] = []
        self.links = SimLinks(lambda host, payload: self.messages.append((host, payload)),
                              lambda host, up: self.changes.append((host, up)))

    def address(self):
        return ("127.0.0.1", self.links.port)

    def until(self, condition) -> None:
        deadline = time.monotonic() + DEADLINE_S
        while not condition():
            assert time.monotonic() < deadline, f"never happened; messages {self.messages}, links {self.changes}"
            self.links.wait(0.05)


def take_within(host: HostLink) -> bytes | None:
    """`host.take()`, failing the test instead of hanging if nothing comes."""
    got = []
    reader = threading.Thread(target=lambda: got.append(host.take()), daemon=True)
    reader.start()
    reader.join(DEADLINE_S)
    assert got, "nothing came on the link"
    return got[0]


@pytest.fixture
def sim():
    s = Sim()
    yield s
    s.links.close()


def test_a_host_says_its_name_then_steps_go_each_way(sim):
    host = HostLink.connect(sim.address(), "host-1")
    try:
        sim.until(lambda: sim.changes == [("host-1", True)])
        assert sim.links.hosts == ["host-1"]
        assert sim.links.send("host-1", b"step 1")
        assert take_within(host) == b"step 1"
        assert host.put(b"answer 1") and host.put(b"answer 1b")
        sim.until(lambda: len(sim.messages) == 2)
        assert sim.messages == [("host-1", b"answer 1"), ("host-1", b"answer 1b")]
    finally:
        host.close()
    sim.until(lambda: sim.changes[-1] == ("host-1", False))
    assert sim.links.hosts == []


def test_a_host_that_fell_behind_takes_the_newest_step(sim):
    host = HostLink.connect(sim.address(), "host-1")
    try:
        sim.until(lambda: sim.links.hosts == ["host-1"])
        for k in range(1, 4):
            assert sim.links.send("host-1", b"step %d" % k)
        deadline = time.monotonic() + DEADLINE_S
        while (step := take_within(host)) != b"step 3":  # steps 1 and 2 may come first, but not after 3
            assert step in (b"step 1", b"step 2") and time.monotonic() < deadline
    finally:
        host.close()


def test_a_step_for_a_host_without_a_link_is_counted_not_sent(sim):
    assert not sim.links.send("host-9", b"step")
    assert sim.links.dropped_steps == 1


def test_a_host_that_does_not_read_loses_steps_and_never_blocks_the_simulator(sim):
    host = HostLink.connect(sim.address(), "host-1")
    try:
        sim.until(lambda: sim.links.hosts == ["host-1"])
        big = b"x" * 100_000
        sent = 0
        t0 = time.monotonic()
        while sim.links.dropped_steps == 0:
            assert time.monotonic() - t0 < DEADLINE_S, "the host's buffers never filled"
            sent += sim.links.send("host-1", big)
        assert sent > 0 and sim.links.dropped_steps == 1 and sim.links.hosts == ["host-1"]
    finally:
        host.close()


def test_garbage_closes_that_link_only(sim):
    good = HostLink.connect(sim.address(), "host-1")
    bad = socket.create_connection(sim.address())
    try:
        bad.sendall(HEADER.pack(MAX_FRAME + 1))
        sim.until(lambda: sim.links.bad_links == 1)
        assert bad.recv(10) == b""  # closed by the simulator
        sim.until(lambda: sim.links.hosts == ["host-1"])
        assert sim.links.send("host-1", b"step") and take_within(good) == b"step"
    finally:
        good.close()
        bad.close()


def test_a_host_connecting_again_replaces_its_old_link(sim):
    first = HostLink.connect(sim.address(), "host-1")
    sim.until(lambda: sim.changes == [("host-1", True)])
    second = HostLink.connect(sim.address(), "host-1")
    try:
        sim.until(lambda: len(sim.changes) == 3)
        assert sim.changes == [("host-1", True), ("host-1", False), ("host-1", True)]
        assert take_within(first) is None  # the old link is closed
        assert sim.links.send("host-1", b"step") and take_within(second) == b"step"
    finally:
        first.close()
        second.close()


def test_a_wake_from_another_thread_ends_the_simulators_wait(sim):
    waker = threading.Timer(0.05, sim.links.wake)
    waker.start()
    t0 = time.monotonic()
    sim.links.wait(DEADLINE_S)
    assert time.monotonic() - t0 < DEADLINE_S / 2
    waker.join()


def test_closing_a_host_link_from_another_thread_frees_its_reader(sim):
    host = HostLink.connect(sim.address(), "host-1")
    got = []
    reader = threading.Thread(target=lambda: got.append(host.take()))
    reader.start()
    sim.until(lambda: sim.links.hosts == ["host-1"])
    host.close()
    reader.join(DEADLINE_S)
    assert not reader.is_alive() and got == [None]
    assert not host.put(b"answer")


def test_a_simulator_that_goes_away_ends_its_hosts_take(sim):
    host = HostLink.connect(sim.address(), "host-1")
    try:
        sim.until(lambda: sim.links.hosts == ["host-1"])
        sim.links.close()
        assert take_within(host) is None
    finally:
        host.close()
