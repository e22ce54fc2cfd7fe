"""`python -m fsw.earth` (`shapeshifter earth`): the Earth ground-station process."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fsw.core.cli_args import add_common, keys_from
from fsw.core.runtime import run_node, setup_logging
from fsw.dtn.radio_cl import MISSION_EPOCH_MS
from fsw.dtn.space_link import add_space_link_args, plan_from

DEFAULT_MTCP = "127.0.0.1:4224"  # µD3TN's MTCP port
DEFAULT_QUOTA_MB = 1024


def address(text: str) -> tuple[str, int]:
    host, colon, port = text.rpartition(":")
    if not colon or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r}: HOST:PORT, the port within 0..65535")
    return host, int(port)


def listen_address(text: str) -> tuple[str, int] | None:
    """HOST:PORT to listen on, or None for "off"."""
    return None if text == "off" else address(text)


def as_option(where: tuple[str, int] | None) -> str:
    """A `listen_address` as the option's text again, for a child process's command line."""
    return "off" if where is None else f"{where[0]}:{where[1]}"


def peer(text: str) -> tuple[str, tuple[str, int]]:
    node, equals, where = text.partition("=")
    if not equals or not node or "/" in node:
        raise argparse.ArgumentTypeError(f"{text!r}: NODE=HOST:PORT, the node as in its dtn://NODE/ endpoint")
    return node, address(where)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m fsw.earth", description="The Earth ground station: a DTN node across the light time "
                                     "from the Home-base, archiving what it receives under RUN_DIR/earth and speaking "
                                     "MTCP for other DTN daemons.")
    add_earth_args(parser)
    return parser


def add_earth_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mtcp", type=listen_address, default=DEFAULT_MTCP, metavar="HOST:PORT|off",
                        help="listen for MTCP (µD3TN's TCP convergence layer) there (default %(default)s; port 0: any)")
    parser.add_argument("--mtcp-peer", type=peer, action="append", default=[], metavar="NODE=HOST:PORT",
                        help="a DTN daemon to keep an MTCP connection open to, for bundles to dtn://NODE/ (repeatable)")
    parser.add_argument("--quota", type=int, default=DEFAULT_QUOTA_MB, metavar="MB",
                        help="the bundle store's quota, MiB (default %(default)s)")
    add_space_link_args(parser)
    add_common(parser)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return run(parser, args)


def run(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    keys = keys_from(parser, args)
    plan = plan_from(parser, args, MISSION_EPOCH_MS)
    if not 1 <= args.quota <= 1_000_000:
        parser.error(f"--quota {args.quota}: within 1..1000000 MiB")
    peers = dict(args.mtcp_peer)
    if len(peers) != len(args.mtcp_peer):
        parser.error("--mtcp-peer: each node once")
    setup_logging("earth", args.run_dir)
    from fsw.earth.node import EarthNode

    async def node(transport, stop):
        run_dir = Path(args.run_dir) if args.run_dir else None
        return await EarthNode(transport, keys, plan, run_dir, args.quota * 1024 * 1024, args.mtcp, peers).run(stop)

    return run_node(node, args.router)


if __name__ == "__main__":
    sys.exit(main())
