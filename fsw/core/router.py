"""`python -m fsw.core.router --listen ENDPOINT`: the swarm's Zenoh router, a process of its own.

It runs no Python code while it routes: a router inside a process with Python subscribers hands
each of their samples to Python on the router's own threads, and while one waits for the GIL (up
to the interpreter's 5 ms switch interval) nothing else that thread carries moves, lockstep
steps included. It exits 0 on SIGINT or SIGTERM, 3 if it cannot listen on the endpoint.
"""

from __future__ import annotations

import argparse
import signal
import sys

from fsw.core.transport import DEFAULT_ENDPOINT, Transport, TransportError

READY = "router listening on"  # the line a launcher waits for


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fsw.core.router", description="The Zenoh router of a swarm.")
    parser.add_argument("--listen", default=DEFAULT_ENDPOINT, help="endpoint to listen on (default %(default)s)")
    args = parser.parse_args(argv)
    signals = (signal.SIGINT, signal.SIGTERM)
    signal.pthread_sigmask(signal.SIG_BLOCK, signals)  # taken by sigwait below, on every thread
    router = Transport(args.listen, router=True)
    try:
        router.open()
    except TransportError as exc:
        print(f"router: {exc}", file=sys.stderr, flush=True)
        return 3
    print(f"{READY} {args.listen}", flush=True)
    try:
        signal.sigwait(signals)
    finally:
        router.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
