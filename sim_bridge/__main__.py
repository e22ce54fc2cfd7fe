"""`python -m sim_bridge`: the Titan physics simulator process."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from fsw.core.cli_args import add_common, east_north, keys_from, name_value, non_negative_float, params_from, sysid
from fsw.core.params import ParamStore
from fsw.core.runtime import run_stepping_node, setup_logging
from sim_bridge.params import ALL


def parse_args(argv: list[str] | None = None) -> tuple[argparse.Namespace, ParamStore, dict[int, float]]:
    parser = argparse.ArgumentParser(prog="python -m sim_bridge", description="Titan physics simulator (pybullet) in lockstep with the Cobots.")
    add_common(parser)
    parser.add_argument("--speed", type=non_negative_float, default=1.0, help="simulation speed: 1 real time, 0 as fast as possible")
    parser.add_argument("--duration", type=non_negative_float, default=None, help="stop after this many simulation seconds")
    parser.add_argument("--param", type=name_value, action="append", default=[], metavar="NAME=VALUE", help="override a SIM_* parameter")
    parser.add_argument("--await-cobots", type=int, default=0, metavar="N",
                        help="hold simulation time at 0 until N Cobots are present, a wall minute at most (default 0: start at once)")
    parser.add_argument("--battery", type=name_value, action="append", default=[], metavar="SYSID=FRACTION", help="initial state of charge of a Cobot (0..1)")
    parser.add_argument("--spawn", type=name_value, action="append", default=[], metavar="SYSID=EAST,NORTH",
                        help="where a Cobot starts, metres east and north of the Home-base, on the ground "
                             "(default: its row on the landing pad; repeatable)")
    args = parser.parse_args(argv)
    keys_from(parser, args)
    if not 0 <= args.await_cobots <= 199:
        parser.error("--await-cobots must be within 0..199")
    params = params_from(parser, ALL, args.param)
    soc: dict[int, float] = {}
    for key, value in args.battery:
        try:
            k, fraction = sysid(key), float(value)
        except (argparse.ArgumentTypeError, ValueError) as exc:
            parser.error(f"--battery {key}={value}: {exc}")
        if not 0.0 <= fraction <= 1.0:
            parser.error(f"--battery {key}={value}: fraction outside 0..1")
        soc[k] = fraction
    args.spawn_at = {}
    for key, value in args.spawn:
        try:
            args.spawn_at[sysid(key)] = east_north(value)
        except argparse.ArgumentTypeError as exc:
            parser.error(f"--spawn {key}={value}: {exc}")
    return args, params, soc


def main(argv: list[str] | None = None) -> int:
    args, params, soc = parse_args(argv)
    keys = keys_from(argparse.ArgumentParser(), args)
    setup_logging("sim", args.run_dir)
    from sim_bridge.bridge import SimBridge  # pybullet loads only once the arguments are good

    def node(transport, stop):
        try:
            bridge = SimBridge(params, transport, keys, speed=args.speed, duration=args.duration, initial_soc=soc,
                               await_cobots=args.await_cobots, spawn_at=args.spawn_at,
                               run_dir=Path(args.run_dir) if args.run_dir else None)
        except ValueError as exc:  # what only the scene can check (a spawn beyond its terrain)
            logging.getLogger("sim").error("%s", exc)
            return 2
        return bridge.run(stop)

    return run_stepping_node(node, args.router)


if __name__ == "__main__":
    sys.exit(main())
