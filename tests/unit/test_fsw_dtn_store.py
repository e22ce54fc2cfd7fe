"""The bundle store: duplicates, the quota, release and remembered ids, expiry, and a node killed
(SIGKILL) while storing keeps every bundle it had acknowledged."""

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from fsw.dtn.bundle import CreationTimestamp, encode_bundle, endpoint, make_bundle
from fsw.dtn.store import BundleStore, QuotaFull, bundle_key

SOURCE, EARTH = endpoint("cobot-4", "science"), endpoint("earth", "science")


def bundle(seq: int, size: int = 100):
    b = make_bundle(SOURCE, EARTH, bytes(size), CreationTimestamp(800_000_000_000, seq), 3_600_000)
    return b, encode_bundle(b)


@pytest.fixture
def store():
    s = BundleStore(":memory:", quota_bytes=1000)
    yield s
    s.close()


def test_a_bundle_is_stored_once_and_a_second_copy_is_a_duplicate(store):
    b, data = bundle(1)
    assert store.add(b, data, received_ms=10, expires_ms=500)
    assert not store.add(b, data, received_ms=20, expires_ms=500)
    key = bundle_key(b.id)
    assert store.holds(key) and store.data(key) == data
    (held,) = store.held()
    assert (held.destination, held.size, held.received_ms, held.expires_ms, held.copies) == (EARTH.uri, len(data), 10, 500, 1)
    assert store.stats().bundles == 1 and store.stats().bytes == len(data)


def test_a_full_quota_refuses_and_stores_nothing(store):
    stored = 0
    with pytest.raises(QuotaFull, match="do not fit"):
        for seq in range(100):
            b, data = bundle(seq)
            store.add(b, data, 0, 500)
            stored += 1
    assert stored == store.stats().bundles and store.stats().bytes <= 1000
    assert stored == 1000 // len(bundle(0)[1])


def test_a_released_bundle_frees_its_bytes_and_its_remembered_id_refuses_a_late_copy(store):
    b, data = bundle(1)
    store.add(b, data, 0, 500)
    key = bundle_key(b.id)
    store.release(key, remember_until_ms=500)
    assert not store.holds(key) and store.stats().bytes == 0
    assert not store.add(b, data, 100, 500)  # delivered already: a duplicate
    store.forget(now_ms=500)
    assert store.add(b, data, 600, 900)  # past its lifetime the id is forgotten
    other, other_data = bundle(2)
    store.add(other, other_data, 0, 500)
    store.release(bundle_key(other.id))  # deleted without remembering: may come again
    assert store.add(other, other_data, 0, 500)


def test_expired_bundles_are_listed_by_expiry(store):
    for seq, expires in ((1, 300), (2, 100), (3, 900)):
        b, data = bundle(seq)
        store.add(b, data, 0, expires)
    assert [h.expires_ms for h in store.expired(now_ms=300)] == [100, 300]
    assert store.expired(now_ms=99) == []


def test_copies_left_to_hand_out_are_kept(store):
    b, data = bundle(1)
    store.add(b, data, 0, 500, copies=8)
    store.set_copies(bundle_key(b.id), 4)
    assert store.held()[0].copies == 4


def test_an_unknown_key_and_a_bad_quota_are_refused(store):
    with pytest.raises(KeyError):
        store.data("nothing")
    with pytest.raises(ValueError, match="positive"):
        BundleStore(":memory:", 0)


WRITER = textwrap.dedent("""
    import sys
    from tests.unit.test_fsw_dtn_store import bundle
    from fsw.dtn.store import BundleStore
    store = BundleStore(sys.argv[1], quota_bytes=10_000_000)
    for seq in range(100_000):
        b, data = bundle(seq)
        store.add(b, data, seq, 10_000_000)
        print(seq, flush=True)  # acknowledged: only now may the previous hop forget it
""")


def test_a_node_killed_while_storing_keeps_every_bundle_it_acknowledged(tmp_path):
    path = tmp_path / "node.sqlite"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True,
                            cwd=os.getcwd())
    acknowledged = []
    assert proc.stdout is not None
    for line in proc.stdout:
        acknowledged.append(int(line))
        if len(acknowledged) == 200:
            proc.send_signal(signal.SIGKILL)  # in the middle of its next transaction
            break
    proc.wait(timeout=10)
    acknowledged += [int(line) for line in proc.stdout]  # what it printed before it died
    reopened = BundleStore(path, quota_bytes=10_000_000)
    try:
        assert all(reopened.holds(bundle_key(bundle(seq)[0].id)) for seq in acknowledged)
        assert reopened.stats().bytes == sum(h.size for h in reopened.held())
    finally:
        reopened.close()
