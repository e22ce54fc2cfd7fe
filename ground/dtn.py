"""`shapeshifter dtn status`: every node's DTN bundle agent, as its SS_DTN_STATUS says.

Each Cobot and the homebase put their SS_DTN_STATUS beside their node status
(ss/<swarm>/status/<node>) once a simulated second; the command listens for `--wait` wall
seconds and prints a row per node heard.
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from fsw.core.cli_args import keys_from, positive_float
from fsw.core.keys import DEFAULT_SWARM, Keys
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.transport import DEFAULT_ENDPOINT, Transport, TransportError

WAIT_S = 3.0



def status_table(statuses: dict) -> list[str]:
    """A header and a row per node (Cobots by system id, then the others), from SS_DTN_STATUS messages."""
    def order(name: str):
        number = name.removeprefix("cobot-")
        return (0, int(number), name) if number.isdigit() else (1, 0, name)
    lines = [f"{'node':<11} {'stored':>7} {'MB':>8} {'quota':>6} {'created':>8} {'delivered':>9} {'forwarded':>9} "
             f"{'expired':>7} {'refused':>7} {'malformed':>9} {'contacts':>8}"]
    for name in sorted(statuses, key=order):
        s = statuses[name]
        used = f"{100 * s.stored_bytes / s.quota:5.1f}%" if s.quota else "    -"
        lines.append(f"{name:<11} {s.stored:>7} {s.stored_bytes / 1e6:>8.2f} {used:>6} {s.created:>8} {s.delivered:>9} "
                     f"{s.forwarded:>9} {s.expired:>7} {s.refused:>7} {s.malformed:>9} {s.contacts:>8}")
    return lines


async def _listen(router: str, keys: Keys, wait_s: float) -> dict | None:
    transport = Transport(router)
    try:
        transport.open(asyncio.get_running_loop())
    except TransportError as exc:
        print(f"shapeshifter: cannot reach the swarm's router at {router} (is `shapeshifter launch` running?): {exc}",
              file=sys.stderr)
        return None
    statuses: dict = {}
    parser = DatagramParser()

    def on_status(key: str, payload: bytes) -> None:
        for msg in parser.parse(payload):
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_SS_DTN_STATUS:
                statuses[keys.node_of(key)] = msg
    try:
        transport.subscribe(keys.status("*"), on_status)
        await asyncio.sleep(wait_s)
    finally:
        transport.close()
    return statuses


def add_parser(sub) -> None:
    dtn = sub.add_parser("dtn", help="the swarm's DTN bundle agents",
                         description="Look at the DTN bundle agents of a running swarm (each Cobot's and the homebase's).")
    commands = dtn.add_subparsers(dest="dtn_command", metavar="COMMAND", required=True)
    status = commands.add_parser("status", help="print every node's bundle store and counters",
                                 description="Listen for the nodes' SS_DTN_STATUS (once a simulated second) and print "
                                             "a row per node: bundles stored, their size, the quota used, what it "
                                             "created, delivered, forwarded, expired, refused and could not decode.")
    status.add_argument("--wait", type=positive_float, default=WAIT_S,
                        help="wall seconds to listen (default %(default)g; more for a swarm slower than real time)")
    status.add_argument("--swarm", default=DEFAULT_SWARM, help="swarm name, the Zenoh key prefix ss/<swarm> (default %(default)s)")
    status.add_argument("--router", default=DEFAULT_ENDPOINT, help="Zenoh router endpoint of the swarm (default %(default)s)")
    status.set_defaults(dtn_parser=status)


def run(args: argparse.Namespace) -> int:
    """`shapeshifter dtn status`: 1 when the swarm cannot be reached or no node answered."""
    keys = keys_from(args.dtn_parser, args)
    statuses = asyncio.run(_listen(args.router, keys, args.wait))
    if statuses is None:
        return 1
    if not statuses:
        print(f"shapeshifter: no node reported its bundle agent within {args.wait:g} s (is the swarm running?)",
              file=sys.stderr)
        return 1
    print("\n".join(status_table(statuses)))
    return 0
