"""`python -m fsw.cobot --sysid 1-16`: a host process of one or more Cobots' flight software."""

from __future__ import annotations

import argparse
import sys

from fsw.core.cli_args import add_common, keys_from, sysid_list
from fsw.core.keys import cobot_node, host_name
from fsw.core.runtime import run_stepping_node, setup_logging, yield_to_simulator


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m fsw.cobot", description="Host the PX4-like flight software of one or more Cobots in one process.")
    parser.add_argument("--sysid", type=sysid_list, required=True, metavar="IDS",
                        help="MAVLink system ids of the hosted Cobots (instance i has sysid i+1): 3, 1-16 or 1-4,9")
    add_common(parser)
    args = parser.parse_args(argv)
    keys = keys_from(parser, args)
    setup_logging(host_name(args.sysid), args.run_dir, nodes=[cobot_node(k) for k in args.sysid])
    yield_to_simulator()
    from fsw.cobot.host import CobotHost, run_host

    return run_stepping_node(lambda transport, stop: run_host(CobotHost(args.sysid, args.run_dir), transport, keys, stop),
                             args.router)


if __name__ == "__main__":
    sys.exit(main())
