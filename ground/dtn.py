"""`shapeshifter dtn status|send|ls`: the swarm's DTN bundle agents from the command line.

`status`: each Cobot, the homebase and Earth put their SS_DTN_STATUS beside their node status
(ss/<swarm>/status/<node>) once a simulated second; the command listens for `--wait` wall
seconds and prints a row per node heard.

`send` and `ls` ask one node's agent on its queryable ss/<swarm>/dtn/<node> (fsw/dtn/requests.py
says the JSON both ways): a bundle from that node to an endpoint, or the bundles it holds. The
node answers in its next step, so `--wait` bounds a swarm that is stopped or slow.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import sys
from pathlib import Path

from fsw.core.cli_args import keys_from, positive_float
from fsw.core.keys import DEFAULT_SWARM, EARTH_NODE, HOMEBASE_NODE, MAX_COBOT_ID, Keys, is_cobot, sysid_of_cobot_node
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.transport import DEFAULT_ENDPOINT, Transport, TransportError

WAIT_S = 3.0
MAX_PAYLOAD = 16 * 1024 * 1024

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


def node_name(text: str) -> str:
    sysid = sysid_of_cobot_node(text)
    if text in (HOMEBASE_NODE, EARTH_NODE) or (sysid is not None and is_cobot(sysid) and f"cobot-{sysid}" == text):
        return text
    raise argparse.ArgumentTypeError(f"{text!r}: a node is cobot-1..cobot-{MAX_COBOT_ID}, {HOMEBASE_NODE} or {EARTH_NODE}")


def held_table(bundles: list[dict]) -> list[str]:
    """A header and a row per held bundle (the answer to `ls`), times as DTN seconds."""
    lines = [f"{'bundle id':<46} {'destination':<28} {'bytes':>8} {'copies':>6} {'expires s':>12}"]
    for b in bundles:
        lines.append(f"{b['id']:<46} {b['destination']:<28} {b['bytes']:>8} {b['copies']:>6} {b['expires_ms'] / 1000:>12.1f}")
    return lines


def _add_swarm_args(parser: argparse.ArgumentParser, wait_help: str) -> None:
    parser.add_argument("--wait", type=positive_float, default=WAIT_S, help=wait_help)
    parser.add_argument("--swarm", default=DEFAULT_SWARM, help="swarm name, the Zenoh key prefix ss/<swarm> (default %(default)s)")
    parser.add_argument("--router", default=DEFAULT_ENDPOINT, help="Zenoh router endpoint of the swarm (default %(default)s)")
    parser.set_defaults(dtn_parser=parser)


def add_parser(sub) -> None:
    dtn = sub.add_parser("dtn", help="the swarm's DTN bundle agents",
                         description="Look at and use the DTN bundle agents of a running swarm (each Cobot's, the "
                                     "homebase's and Earth's).")
    commands = dtn.add_subparsers(dest="dtn_command", metavar="COMMAND", required=True)
    status = commands.add_parser("status", help="print every node's bundle store and counters",
                                 description="Listen for the nodes' SS_DTN_STATUS (once a simulated second) and print "
                                             "a row per node: bundles stored, their size, the quota used, what it "
                                             "created, delivered, forwarded, expired, refused and could not decode.")
    _add_swarm_args(status, "wall seconds to listen (default %(default)g; more for a swarm slower than real time)")
    send = commands.add_parser("send", help="send a bundle from a node to an endpoint",
                               description="Have NODE's bundle agent create a bundle from dtn://NODE/SERVICE to "
                                           "DESTINATION with the content of FILE (- for standard input) and store it "
                                           "to go; prints its bundle id. Exit status 1 if the node does not answer or "
                                           "refuses (its store is full, the destination is not an endpoint).")
    send.add_argument("destination", metavar="DESTINATION", help="the endpoint, say dtn://cobot-3/mission")
    send.add_argument("file", metavar="FILE", help="the payload's file, - for standard input")
    send.add_argument("--from", dest="node", type=node_name, default=EARTH_NODE,
                      help="the node that sends it: cobot-K, homebase or earth (default %(default)s)")
    send.add_argument("--service", default="cli", help="the sending endpoint's service (default %(default)s)")
    send.add_argument("--lifetime", type=positive_float, default=24 * 3600.0,
                      help="the bundle's lifetime, simulated seconds (default %(default)g)")
    send.add_argument("--report", action="store_true", help="ask for delivery and deletion reports to the sending node")
    _add_swarm_args(send, "wall seconds to wait for the node's answer (default %(default)g)")
    ls = commands.add_parser("ls", help="list the bundles a node holds",
                             description="Print the bundles NODE's store holds: id, destination, size, copies, expiry.")
    ls.add_argument("node", metavar="NODE", type=node_name, help="cobot-K, homebase or earth")
    _add_swarm_args(ls, "wall seconds to wait for the node's answer (default %(default)g)")


def _read_payload(parser: argparse.ArgumentParser, name: str) -> bytes:
    try:
        data = sys.stdin.buffer.read(MAX_PAYLOAD + 1) if name == "-" else Path(name).read_bytes()
    except OSError as exc:
        parser.error(f"{name}: {exc.strerror}")
    if len(data) > MAX_PAYLOAD:
        parser.error(f"{name}: more than {MAX_PAYLOAD} bytes")
    return data


def _ask(router: str, key: str, request: dict, wait_s: float) -> dict | None:
    """The node's answer, or None (said on stderr) when the router or the node cannot be reached."""
    transport = Transport(router)
    try:
        transport.open()
    except TransportError as exc:
        print(f"shapeshifter: cannot reach the swarm's router at {router} (is `shapeshifter launch` running?): {exc}",
              file=sys.stderr)
        return None
    try:
        answer = transport.ask(key, wait_s, json.dumps(request).encode())
    finally:
        transport.close()
    if answer is None:
        print(f"shapeshifter: {key.rsplit('/', 1)[-1]} did not answer within {wait_s:g} s (is it running?)", file=sys.stderr)
        return None
    try:
        return json.loads(answer)
    except ValueError:
        print(f"shapeshifter: the node's answer is not JSON: {answer[:80]!r}", file=sys.stderr)
        return None


def run(args: argparse.Namespace) -> int:
    """`shapeshifter dtn ...`: 1 when the swarm cannot be reached, no node answered, or it refused."""
    keys = keys_from(args.dtn_parser, args)
    if args.dtn_command == "status":
        return _status(args, keys)
    if args.dtn_command == "send":
        payload = _read_payload(args.dtn_parser, args.file)
        request = {"op": "send", "to": args.destination, "service": args.service, "lifetime_s": args.lifetime,
                   "report": args.report, "payload": base64.b64encode(payload).decode()}
    else:
        request = {"op": "ls"}
    answer = _ask(args.router, keys.dtn(args.node), request, args.wait)
    if answer is None:
        return 1
    if not answer.get("ok"):
        print(f"shapeshifter: {args.node}: {answer.get('error', answer)}", file=sys.stderr)
        return 1
    if args.dtn_command == "send":
        print(f"{answer['id']}  {answer['bytes']} bytes, stored at {args.node}")
    else:
        print("\n".join(held_table(answer["bundles"])))
    return 0


def _status(args: argparse.Namespace, keys: Keys) -> int:
    statuses = asyncio.run(_listen(args.router, keys, args.wait))
    if statuses is None:
        return 1
    if not statuses:
        print(f"shapeshifter: no node reported its bundle agent within {args.wait:g} s (is the swarm running?)",
              file=sys.stderr)
        return 1
    print("\n".join(status_table(statuses)))
    return 0
