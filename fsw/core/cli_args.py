"""Command-line arguments shared by every process, with errors that exit with status 2."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from fsw.core.keys import DEFAULT_SWARM, MAX_COBOT_ID, Keys, is_cobot
from fsw.core.params import ParamError, ParamSpec, ParamStore
from fsw.core.transport import DEFAULT_ENDPOINT


def add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--swarm", default=DEFAULT_SWARM, help="swarm name, the Zenoh key prefix ss/<swarm> (default %(default)s)")
    parser.add_argument("--router", default=DEFAULT_ENDPOINT, help="Zenoh router endpoint (default %(default)s)")
    parser.add_argument("--run-dir", type=Path, default=None, help="folder for logs and state (default: none, log to stderr only)")


def keys_from(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Keys:
    try:
        return Keys(args.swarm)
    except ValueError as exc:
        parser.error(str(exc))
        raise  # unreachable: parser.error exits


def non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value >= 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number >= 0")
    return value


def positive_float(text: str) -> float:
    value = non_negative_float(text)
    if value == 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def east_north(text: str) -> tuple[float, float]:
    """EAST,NORTH in metres (a place in the world): two finite numbers."""
    try:
        east, north = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: EAST,NORTH in metres") from None
    if not (math.isfinite(east) and math.isfinite(north)):
        raise argparse.ArgumentTypeError(f"{text!r}: finite metres")
    return east, north


def sysid(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not is_cobot(value):
        raise argparse.ArgumentTypeError(f"system id {value} outside 1..{MAX_COBOT_ID}")
    return value


def sysid_list(text: str) -> list[int]:
    """System ids as ranges and lists: "3", "1-16", "1-4,9,12-13"; each once, within 1..MAX_COBOT_ID."""
    ids: list[int] = []
    for part in text.split(","):
        first, dash, last = part.strip().partition("-")
        try:
            lo = hi = sysid(first)
            if dash:
                hi = sysid(last)
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None
        if hi < lo:
            raise argparse.ArgumentTypeError(f"{text!r}: range {part.strip()} runs backwards")
        ids += range(lo, hi + 1)
    repeated = sorted({k for k in ids if ids.count(k) > 1})
    if repeated:
        raise argparse.ArgumentTypeError(f"{text!r}: system id {repeated[0]} given twice")
    return ids


def name_value(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name or not value:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name.strip(), value.strip()


def params_from(parser: argparse.ArgumentParser, specs: list[ParamSpec], pairs: list[tuple[str, str]],
                option: str = "--param") -> ParamStore:
    """The parameters `specs` declare with the `option NAME=VALUE` overrides; a bad one is the
    parser's error (exit status 2)."""
    params = ParamStore(specs)
    for name, value in pairs:
        try:
            params.set(name, float(value))
        except (ParamError, ValueError) as exc:
            parser.error(f"{option} {name}={value}: {exc}")
    return params
