"""`python -m fsw.cobot --sysid K`: one Cobot's flight software process."""

from __future__ import annotations

import argparse
import sys

from fsw.core.cli_args import add_common, keys_from, sysid
from fsw.core.params import ParamStore
from fsw.core.runtime import run_node, setup_logging
from fsw.core.keys import cobot_node
from fsw.cobot.params import ALL


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fsw.cobot", description="PX4-like flight software of one Cobot.")
    parser.add_argument("--sysid", type=sysid, required=True, help="MAVLink system id (instance i has sysid i+1)")
    add_common(parser)
    args = parser.parse_args(argv)
    keys = keys_from(parser, args)
    node_name = cobot_node(args.sysid)
    setup_logging(node_name, args.run_dir)
    path = None
    if args.run_dir is not None:
        state_dir = args.run_dir / "state"
        state_dir.mkdir(parents=True, exist_ok=True)
        path = state_dir / f"{node_name}.params.json"
    params = ParamStore(ALL, path)
    if params["MAV_SYS_ID"] != args.sysid:
        params.set("MAV_SYS_ID", args.sysid)
    from fsw.cobot.node import CobotNode

    async def node(transport, stop):
        return await CobotNode(args.sysid, params, transport, keys, args.run_dir).run(stop)

    return run_node(node, args.router)


if __name__ == "__main__":
    sys.exit(main())
