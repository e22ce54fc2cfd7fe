"""How many bundles one DTN node stores and forwards per second, every change committed to its
SQLite store (WAL, synchronous=FULL) before it is acknowledged.

    python -m bench.dtn_store [--bundles 2000] [--size 1024] [--folder DIR]

Stores: `BundleStore.add` alone, one transaction a bundle. Relays: an agent that takes each
bundle from a previous hop (decoded, checked, committed, acknowledged), forwards it to the next
hop, its destination, and releases it on that hop's acknowledgement: two commits a bundle.
`--folder` puts the store on a given file system (default: a temporary folder).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fsw.dtn.agent import ACK, BUNDLE, Agent, decode_frame, encode_frame
from fsw.dtn.bundle import CreationTimestamp, decode_bundle, encode_bundle, endpoint, make_bundle
from fsw.dtn.store import BundleStore, bundle_key

T0 = 800_000_000_000
HOUR = 3_600_000


def bundles(count: int, size: int) -> list[bytes]:
    source, destination = endpoint("cobot-1", "science"), endpoint("earth", "science")
    return [encode_bundle(make_bundle(source, destination, bytes(size), CreationTimestamp(T0, i), HOUR))
            for i in range(count)]


def store_rate(folder: Path, wire: list[bytes]) -> float:
    decoded = [decode_bundle(w) for w in wire]
    store = BundleStore(folder / "store.sqlite", quota_bytes=1 << 40)
    start = time.perf_counter()
    for b, w in zip(decoded, wire):
        store.add(b, w, T0, T0 + HOUR)
    elapsed = time.perf_counter() - start
    store.close()
    return len(wire) / elapsed


def relay_rate(folder: Path, wire: list[bytes], keys: list[str]) -> float:
    out: list[tuple[str, bytes]] = []
    relay = Agent("homebase", BundleStore(folder / "relay.sqlite", quota_bytes=1 << 40),
                  lambda peer, frame: out.append((peer, frame)), lambda b: None, max_in_flight=64)
    relay.contacts = {"earth"}  # the next hop is the destination: released on its acknowledgement
    start = time.perf_counter()
    for w, key in zip(wire, keys):
        relay.on_frame("cobot-1", encode_frame(BUNDLE, w, 1), T0)
        relay.tick(T0)
        if any(peer == "earth" and decode_frame(frame)[0] == BUNDLE for peer, frame in out):
            relay.on_frame("earth", encode_frame(ACK, key), T0)
        out.clear()
    elapsed = time.perf_counter() - start
    assert relay.counters.forwarded == len(wire) and relay.held() == [], relay.counters
    relay.store.close()
    return len(wire) / elapsed


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.dtn_store", description=__doc__.split("\n\n")[0])
    parser.add_argument("--bundles", type=int, default=2000)
    parser.add_argument("--size", type=int, default=1024, help="payload bytes a bundle (default %(default)s)")
    parser.add_argument("--folder", type=Path, default=None)
    args = parser.parse_args()
    if args.bundles < 1 or args.size < 0:
        parser.error("--bundles at least 1, --size at least 0")
    wire = bundles(args.bundles, args.size)
    with tempfile.TemporaryDirectory(dir=args.folder) as tmp:
        stored = store_rate(Path(tmp), wire)
        relayed = relay_rate(Path(tmp), wire, [bundle_key(decode_bundle(w).id) for w in wire])
    print(f"{args.bundles} bundles of {len(wire[0])} bytes: stored {stored:.0f}/s, relayed (in, committed, "
          f"acknowledged, forwarded, released) {relayed:.0f}/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
