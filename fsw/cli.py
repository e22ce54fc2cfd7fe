"""`shapeshifter`: the command line of the emulator."""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys

from fsw.core.cli_args import keys_from, name_value, non_negative_float, positive_float
from fsw.core.keys import DEFAULT_SWARM
from fsw.core.transport import DEFAULT_ENDPOINT


def _cobot_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= 199:
        raise argparse.ArgumentTypeError(f"{value} cobots: use 1..199")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="shapeshifter", description="Shapeshifter flight-software emulator: a Titan Cobot swarm that ground-control programs fly like PX4 SITL.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    launch = sub.add_parser("launch", help="start a swarm: Zenoh router, sim, homebase and N cobots", description="Start a swarm and show its live status until Ctrl-C or --duration.")
    launch.add_argument("--cobots", type=_cobot_count, default=3, help="number of Cobots (default %(default)s)")
    launch.add_argument("--speed", type=non_negative_float, default=1.0, help="simulation speed: 1 real time (default), 0 as fast as possible")
    launch.add_argument("--duration", type=positive_float, default=None, help="stop cleanly after this many simulation seconds (exit status 0)")
    launch.add_argument("--run-dir", default=None, help="folder for logs and state (default: a new folder under runs/)")
    launch.add_argument("--swarm", default=DEFAULT_SWARM, help="swarm name, the Zenoh key prefix ss/<swarm> (default %(default)s)")
    launch.add_argument("--router", default=DEFAULT_ENDPOINT, help="Zenoh endpoint the router listens on (default %(default)s)")
    launch.add_argument("--battery", type=name_value, action="append", default=[], metavar="SYSID=FRACTION", help="initial state of charge of one Cobot, 0..1 (repeatable)")
    launch.add_argument("--no-table", action="store_true", help="print plain status lines instead of redrawing a table")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s launcher %(levelname)s %(message)s")
    if args.command == "launch":
        from pathlib import Path

        from fsw.launcher import Launcher, default_run_dir

        keys = keys_from(parser, args)
        for key, value in args.battery:
            if not key.isdigit() or not 1 <= int(key) <= args.cobots:
                parser.error(f"--battery {key}={value}: system id must be one of 1..{args.cobots}")
            try:
                fraction = float(value)
            except ValueError:
                parser.error(f"--battery {key}={value}: {value!r} is not a number")
            if not 0.0 <= fraction <= 1.0:
                parser.error(f"--battery {key}={value}: fraction outside 0..1")
        run_dir = Path(args.run_dir) if args.run_dir else default_run_dir(keys.swarm)
        launcher = Launcher(cobots=args.cobots, speed=args.speed, duration=args.duration, run_dir=run_dir, keys=keys,
                            router=args.router, batteries=[f"{k}={v}" for k, v in args.battery],
                            table=sys.stdout.isatty() and not args.no_table)
        return asyncio.run(launcher.run())
    return 2


if __name__ == "__main__":
    sys.exit(main())
