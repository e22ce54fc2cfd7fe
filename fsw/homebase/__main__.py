"""`python -m fsw.homebase`: the Home-base lander and ground-control gateway process."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fsw.core.cli_args import add_common, keys_from, name_value, params_from
from fsw.core.runtime import run_node, setup_logging, yield_to_simulator
from fsw.dtn.radio_cl import MISSION_EPOCH_MS
from fsw.dtn.space_link import add_space_link_args, plan_from


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fsw.homebase", description="Home-base lander and UDP gateway to ground control.")
    parser.add_argument("--cobots", type=int, default=3, help="number of Cobot API links to open (default %(default)s)")
    parser.add_argument("--port-offset", type=int, default=0, help="shift every UDP port by this much (several swarms on one host)")
    parser.add_argument("--param", type=name_value, action="append", default=[], metavar="NAME=VALUE",
                        help="set a Home-base parameter (SS_HB_*, SS_LAB_*: its bays, power and lab)")
    add_space_link_args(parser)
    add_common(parser)
    args = parser.parse_args(argv)
    from fsw.homebase.station import ALL_PARAMS
    params = params_from(parser, ALL_PARAMS, args.param)
    if not 1 <= args.cobots <= 199:
        parser.error("--cobots must be within 1..199")
    if not 0 <= args.port_offset <= 10000:
        parser.error("--port-offset must be within 0..10000")
    keys = keys_from(parser, args)
    plan = plan_from(parser, args, MISSION_EPOCH_MS)
    setup_logging("homebase", args.run_dir)
    yield_to_simulator()
    from fsw.homebase.node import HomebaseNode

    async def node(transport, stop):
        run_dir = Path(args.run_dir) if args.run_dir else None
        return await HomebaseNode(transport, keys, args.cobots, args.port_offset, run_dir, plan, params).run(stop)

    return run_node(node, args.router)


if __name__ == "__main__":
    sys.exit(main())
