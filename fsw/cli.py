"""`shapeshifter`: the command line of the emulator."""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
import sys
from pathlib import Path

from fsw.core.cli_args import east_north, keys_from, name_value, non_negative_float, params_from, positive_float, sysid
from fsw.core.keys import DEFAULT_SWARM, HOMEBASE_SYSID, MAX_BAYS, MAX_COBOT_ID
from fsw.core.transport import DEFAULT_ENDPOINT
from fsw.dtn.radio_cl import MISSION_EPOCH_MS
from fsw.dtn.space_link import add_space_link_args, plan_from, space_link_argv
from fsw.earth.__main__ import DEFAULT_MTCP, add_earth_args, as_option, listen_address, run as run_earth
from ground.dtn import add_parser as add_dtn_parser, run as run_dtn
from ground.fault import add_parser as add_fault_parser, run as run_fault
from fsw.launcher import COBOTS_PER_HOST_MIN


def _count(limit: int, what: str):
    """An argparse type: a number of `what` in 1..limit."""
    def count(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not 1 <= value <= limit:
            raise argparse.ArgumentTypeError(f"{value} {what}: use 1..{limit}")
        return value
    return count


def _cobot_count(limit: int):
    return _count(limit, "cobots")


def _run_folder(text: str) -> Path:
    path = Path(text)
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: no such folder")
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="shapeshifter", description="Shapeshifter flight-software emulator: a Titan Cobot swarm that ground-control programs fly like PX4 SITL.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    launch = sub.add_parser("launch", help="start a swarm: Zenoh router, sim, homebase and N cobots", description="Start a swarm and show its live status until Ctrl-C or --duration.")
    launch.add_argument("--cobots", type=_cobot_count(MAX_COBOT_ID), default=3, help="number of Cobots (default %(default)s)")
    launch.add_argument("--speed", type=non_negative_float, default=1.0, help="simulation speed: 1 real time (default), 0 as fast as possible")
    launch.add_argument("--duration", type=positive_float, default=None, help="stop cleanly after this many simulation seconds (exit status 0)")
    launch.add_argument("--run-dir", default=None, help="folder for logs and state (default: a new folder under runs/)")
    launch.add_argument("--swarm", default=DEFAULT_SWARM, help="swarm name, the Zenoh key prefix ss/<swarm> (default %(default)s)")
    launch.add_argument("--router", default=None, help=f"Zenoh endpoint the router listens on (default {DEFAULT_ENDPOINT}; "
                        "tcp/0.0.0.0:7447 lets other machines --join)")
    launch.add_argument("--join", default=None, metavar="ENDPOINT",
                        help="join the running swarm whose router is ENDPOINT (say tcp/ADDR:7447) with Cobot hosts only: "
                             "its simulator, homebase and router fly them, and its ground-control ports reach them")
    launch.add_argument("--first-sysid", type=sysid, default=1, metavar="K",
                        help="system id of the first Cobot; the others follow (default %(default)s)")
    launch.add_argument("--battery", type=name_value, action="append", default=[], metavar="SYSID=FRACTION", help="initial state of charge of one Cobot, 0..1 (repeatable)")
    launch.add_argument("--spawn", type=name_value, action="append", default=[], metavar="SYSID=EAST,NORTH",
                        help="where a Cobot starts, metres east and north of the Home-base (default: its row on the pad; repeatable)")
    launch.add_argument("--bays", type=_count(MAX_BAYS, "bays"), default=4, metavar="N",
                        help="charging bays round the Home-base (default %(default)s)")
    launch.add_argument("--hb-param", type=name_value, action="append", default=[], metavar="NAME=VALUE",
                        help="set a Home-base parameter (SS_HB_*, SS_LAB_*; repeatable)")
    launch.add_argument("--no-table", action="store_true", help="print plain status lines instead of redrawing a table")
    launch.add_argument("--earth", action="store_true",
                        help="start the Earth ground station too (`shapeshifter earth`): a DTN node across the light time")
    launch.add_argument("--earth-mtcp", type=listen_address, default=DEFAULT_MTCP, metavar="HOST:PORT|off",
                        help="with --earth: where Earth listens for MTCP (default %(default)s)")
    add_space_link_args(launch)
    hosting = launch.add_mutually_exclusive_group()
    hosting.add_argument("--hosts", type=_cobot_count(MAX_COBOT_ID), default=None, metavar="H",
                         help="spread the Cobots over H host processes (default: one per core, here "
                              f"{os.cpu_count() or 1}, while each gets {COBOTS_PER_HOST_MIN} Cobots or more, and at least one: "
                              "while the simulator waits at the lockstep barrier every core can step Cobots, but each host "
                              "adds a wake-up and a round trip to every step)")
    hosting.add_argument("--process-per-cobot", action="store_true",
                         help="one host process per Cobot (isolation by the operating system; slower)")
    plot = sub.add_parser("plot", help="plot the telemetry logs (logs/cobot-K.tlog) of a run", description="Write PNG plots of every Cobot's telemetry log in a run folder: trajectory, attitude, battery, modes.")
    plot.add_argument("run_dir", metavar="RUN_DIR", type=_run_folder, help="the run folder of a launch")
    plot.add_argument("--out", metavar="DIR", type=Path, default=None, help="folder for the PNG files (default RUN_DIR/plots)")
    demo = sub.add_parser("demo", help="launch a swarm, fly a short MAVSDK mission with cobot 1, print what happened", description="Launch a swarm as `launch` does, fly a five-stop MAVSDK mission with Cobot 1 (UDP 14540), print a timeline and a summary, and stop the swarm. Exit status 0 if the mission was flown, 1 if not (or after --timeout), 130 on Ctrl-C.")
    demo.add_argument("--cobots", type=_cobot_count(6), default=3, help="number of Cobots, 1..6 (default %(default)s)")
    demo.add_argument("--speed", type=non_negative_float, default=3.0, help="simulation speed (default %(default)g), 0 as fast as possible")
    demo.add_argument("--run-dir", default=None, help="folder for logs and state (default: a new folder under runs/)")
    demo.add_argument("--swarm", default=DEFAULT_SWARM, help="swarm name, the Zenoh key prefix ss/<swarm> (default %(default)s)")
    demo.add_argument("--router", default=DEFAULT_ENDPOINT, help="Zenoh endpoint of the swarm's router (default %(default)s)")
    demo.add_argument("--timeout", type=positive_float, default=300.0, help="give up after this many wall seconds (default %(default)g)")
    scenario = sub.add_parser("scenario", help="run a whole mission scenario against a swarm it launches",
                              description="sample-return: launch one Cobot, the Home-base and Earth; as a ground station on "
                                          "the GCS link (UDP 14550) fly Cobot 1 100 m out, land, take a sample, fly back, "
                                          "dock in a charging bay and charge to full, and have the Home-base's lab analyse "
                                          "the sample and send the results to Earth; print a timeline (simulation and wall "
                                          "time) with the battery, temperatures and the Home-base's power. Exit status 0 when "
                                          "the results reached Earth and the Cobot is full and warm in its bay, 1 if not (or "
                                          "after --timeout), 130 on Ctrl-C.")
    scenario.add_argument("name", choices=["sample-return"], help="the scenario")
    scenario.add_argument("--speed", type=non_negative_float, default=0.0,
                          help="simulation speed (default %(default)g: as fast as possible)")
    scenario.add_argument("--pixl-s", type=positive_float, default=120.0,
                          help="declared duration of the PIXL run, simulation seconds (default %(default)g)")
    scenario.add_argument("--gc-s", type=positive_float, default=300.0,
                          help="declared duration of the chromatograph run (default %(default)g)")
    scenario.add_argument("--run-dir", default=None, help="folder for logs and state (default: a new folder under runs/)")
    scenario.add_argument("--swarm", default=DEFAULT_SWARM, help="swarm name (default %(default)s)")
    scenario.add_argument("--router", default=DEFAULT_ENDPOINT, help="Zenoh endpoint of the swarm's router (default %(default)s)")
    scenario.add_argument("--timeout", type=positive_float, default=1800.0,
                          help="give up after this many wall seconds (default %(default)g)")
    energy = sub.add_parser("energy", help="the report's energy-efficiency analysis from the simulator's models: PNGs and a table",
                            description="Compute the steady-state energy of flying and rolling Cobots from the simulator's own rotor, "
                                        "drag and battery models (ground/energy.py): optimal speeds, powers and ranges, the rolling "
                                        "advantage against terrain and against the number of Cobots. Writes PNGs into docs/energy/ "
                                        "and the table beside the report's numbers into docs/energy.md (relative to the current "
                                        "folder), or both into --out DIR.")
    energy.add_argument("--out", metavar="DIR", type=_out_folder, default=None,
                        help="folder for the PNGs and energy.md (default: docs/energy/ and docs/energy.md)")
    earth = sub.add_parser("earth", help="run the Earth ground station of a running swarm (a DTN node)",
                           description="The Earth ground station: a DTN bundle agent across the light time from the "
                                       "Home-base on the declared contact plan (give the same link options as the swarm's "
                                       "launch), archiving what it receives under RUN_DIR/earth and speaking MTCP for other "
                                       "DTN daemons. `launch --earth` starts it with the swarm.")
    add_earth_args(earth)
    earth.set_defaults(earth_parser=earth)
    add_fault_parser(sub)
    add_dtn_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "plot":
        return _plot(args)
    if args.command == "demo":
        return _demo(parser, args)
    if args.command == "scenario":
        return _scenario(parser, args)
    if args.command == "fault":
        return run_fault(args)
    if args.command == "dtn":
        return run_dtn(args)
    if args.command == "energy":
        return _energy(args)
    if args.command == "earth":
        return run_earth(args.earth_parser, args)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s launcher %(levelname)s %(message)s")
    if args.command == "launch":
        from fsw.launcher import Launcher, default_run_dir

        keys = keys_from(parser, args)
        _check_launch(parser, args)
        run_dir = Path(args.run_dir) if args.run_dir else default_run_dir(keys.swarm)
        launcher = Launcher(cobots=args.cobots, speed=args.speed, duration=args.duration, run_dir=run_dir, keys=keys,
                            router=args.join or args.router or DEFAULT_ENDPOINT, batteries=[f"{k}={v}" for k, v in args.battery],
                            spawns=[f"{k}={v}" for k, v in args.spawn],
                            table=sys.stdout.isatty() and not args.no_table, hosts=args.hosts,
                            process_per_cobot=args.process_per_cobot, first_sysid=args.first_sysid,
                            join=args.join is not None, space=space_link_argv(args), bays=args.bays,
                            homebase_params=[f"{k}={v}" for k, v in args.hb_param],
                            earth=["--mtcp", as_option(args.earth_mtcp)] if args.earth else None)
        return asyncio.run(launcher.run())
    return 2


def _check_launch(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """What the options of `launch` must agree on; parser.error (exit status 2) when they do not."""
    last = args.first_sysid + args.cobots - 1
    if last > MAX_COBOT_ID:
        parser.error(f"--first-sysid {args.first_sysid} with {args.cobots} cobots reaches system id {last}: at most {MAX_COBOT_ID}")
    if args.hosts is not None and args.hosts > args.cobots:
        parser.error(f"--hosts {args.hosts}: more hosts than the {args.cobots} cobots")
    plan_from(parser, args, MISSION_EPOCH_MS)  # the link's options, checked before anything starts
    from fsw.homebase.station import ALL_PARAMS
    params_from(parser, ALL_PARAMS, args.hb_param, "--hb-param")  # the Home-base's, too
    if any(name == "SS_HB_BAYS" for name, _ in args.hb_param):
        parser.error("--hb-param SS_HB_BAYS: give --bays, which the simulator builds and the Home-base knows")
    if args.join is not None:
        if args.earth:
            parser.error("--join runs Cobot hosts only: --earth belongs to the swarm being joined")
        if args.router is not None or args.battery or args.spawn:
            parser.error("--join runs Cobot hosts only: --router, --battery and --spawn belong to the swarm being joined")
        if not args.join.startswith(("tcp/", "udp/", "tls/", "quic/")):
            parser.error(f"--join {args.join}: give a Zenoh endpoint such as tcp/192.0.2.1:7447")
    for key, value in args.battery:
        if not key.isdigit() or not args.first_sysid <= int(key) <= last:
            parser.error(f"--battery {key}={value}: system id must be one of {args.first_sysid}..{last}")
        try:
            fraction = float(value)
        except ValueError:
            parser.error(f"--battery {key}={value}: {value!r} is not a number")
        if not 0.0 <= fraction <= 1.0:
            parser.error(f"--battery {key}={value}: fraction outside 0..1")
    for key, value in args.spawn:
        if not key.isdigit() or not args.first_sysid <= int(key) <= last:
            parser.error(f"--spawn {key}={value}: system id must be one of {args.first_sysid}..{last}")
        try:
            east_north(value)
        except argparse.ArgumentTypeError as exc:
            parser.error(f"--spawn {key}={value}: {exc}")


def _demo(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """`shapeshifter demo`: MAVSDK and the flight code are imported only when it runs."""
    from ground.demo import run
    from fsw.launcher import default_run_dir

    keys = keys_from(parser, args)
    return run(args, Path(args.run_dir) if args.run_dir else default_run_dir(keys.swarm))


def _scenario(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """`shapeshifter scenario`: the ground program is imported only when it runs."""
    from ground.sample_return import run
    from fsw.launcher import default_run_dir

    keys = keys_from(parser, args)
    return run(args, Path(args.run_dir) if args.run_dir else default_run_dir(keys.swarm))


def _out_folder(text: str) -> Path:
    """An argparse type: a folder to write into, made if missing; not an existing file."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: exists and is not a folder")
    return path


def _energy(args: argparse.Namespace) -> int:
    """`shapeshifter energy`: numpy, scipy and matplotlib are imported only when it runs."""
    from ground.energy_report import run

    try:
        files = run(args.out)
    except OSError as exc:
        _complain(str(exc))
        return 1
    for file in files:
        print(file)
    return 0


def _plot(args: argparse.Namespace) -> int:
    """`shapeshifter plot`: exit status 1 when there is no log, or a log is unreadable or has no data."""
    from ground.plot import find_tlogs

    from ground.plot import plot_cobot, plot_homebase

    logs = find_tlogs(args.run_dir)
    if not logs:
        _complain(f"no telemetry logs (logs/cobot-*.tlog) in {args.run_dir}")
        return 1
    out_dir = args.out or args.run_dir / "plots"
    results = [_plot_one(sysid, path, out_dir, plot_cobot) for sysid, path in logs]
    homebase = args.run_dir / "logs" / "homebase.tlog"
    if homebase.is_file():
        results.append(_plot_one(HOMEBASE_SYSID, homebase, out_dir, plot_homebase))
    return 0 if all(results) else 1


def _plot_one(sysid: int, path: Path, out_dir: Path, plot) -> bool:
    """Plot one system's log and print the files written; False (with a message) if nothing was."""
    from fsw.core.tlog import TlogError, read_tlog
    from ground.plot import split_log

    try:
        tlog = read_tlog(path)
        if tlog.truncated:
            _complain(f"{path}: the last record is cut short; plotting what precedes it")
        files = plot(split_log(sysid, tlog.records), out_dir)
    except (TlogError, OSError) as exc:
        _complain(str(exc))
        return False
    if not files:
        _complain(f"{path}: no telemetry from system {sysid}")
        return False
    for file in files:
        print(file)
    return True


def _complain(message: str) -> None:
    print(f"shapeshifter: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
