"""`shapeshifter fault`: inject, clear and list radio-link faults of a running swarm, or play a
timed scenario of them.

The `ctl/faults` protocol. The fault table is latest-value state carried by publish/subscribe
alone (`fsw/core/transport.py` offers no queryable):

- Payload: the whole table, `encode_table` of `fsw/core/faults.py` (SS_LINK_FAULT frames in one
  put, b"" for no faults). Every put replaces the whole table; there are no deltas.
- Keeper (the homebase): subscribes `ctl/faults` and takes every table it receives as the
  current one; republishes the current table once per wall second, so a process that starts
  late (this command, a radio layer) learns it within a second; and, on `sim/clock`, removes
  the faults whose `until_usec` has come and publishes the reduced table at once.
- Readers (radio layers): apply the latest table received; a fault whose `until_usec` has
  passed by their simulation time no longer applies, even before the keeper removes it.
- Writer (this command): subscribes `ctl/faults` and `sim/clock`, takes the first table that
  arrives within TABLE_WAIT_S (longer than the keeper's period) as current, or the empty table
  when none does (no keeper); drops the faults that have ended by the clock, if one arrived;
  makes its change; puts the whole new table once; waits PUT_SETTLE_S before closing (a session
  closed right after a put can lose it). `--duration` sets `until_usec` from the clock, so it
  needs a running simulator. A scenario keeps the subscriptions for its whole run: each step
  changes the latest table seen (its own puts included), at its time on `sim/clock`.
- Writers are not coordinated: the last put wins. Two writers changing the table at the same
  moment can lose one change until it is made again. A keeper's republish crossing a change on
  the wire undoes it for at most one period: the keeper never takes its own puts back (radio
  layers subscribe remote puts only), so it holds the change and republishes it next. A table
  equal to the one in force changes nothing. Without a keeper nothing republishes, so the next
  writer starts from the empty table and its put replaces what was there.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path
from typing import Awaitable, Callable

from fsw.core.cli_args import keys_from, non_negative_float
from fsw.core.clock import SimClock
from fsw.core.faults import FaultError, FaultTable, decode_table, encode_table, fault_from
from fsw.core.keys import DEFAULT_SWARM, Keys
from fsw.core.mavlink import Codec, DatagramParser, mav
from ground.scenario import ScenarioError, Step, parse_scenario, yaml_available
from fsw.core.transport import DEFAULT_ENDPOINT, Transport, TransportError

TABLE_WAIT_S = 1.5  # wall seconds to wait for the current table: the keeper republishes every second
CLOCK_WAIT_S = 5.0  # wall seconds of clock silence after which a scenario gives up (no simulator)
PUT_SETTLE_S = 0.3  # wall seconds between the last put and closing the session
CLI_SYSID = 255  # the usual ground-station system id: the source of the frames this command puts
CLI_COMPID = mav.MAV_COMP_ID_MISSIONPLANNER

Edit = Callable[[FaultTable, int], list[str]]  # changes the table at a simulation time; lines to print
Work = Callable[["FaultLink"], Awaitable[int]]


def _complain(message: str) -> None:
    print(f"shapeshifter: {message}", file=sys.stderr)


# --- the swarm's side ----------------------------------------------------------------------------

class FaultLink:
    """The fault table and the simulation time as the swarm publishes them, and table puts."""

    def __init__(self, transport: Transport, keys: Keys):
        self.keys = keys
        self.table: FaultTable | None = None
        self._codec = Codec(CLI_SYSID, CLI_COMPID)
        self._parser = DatagramParser()
        self._sample = asyncio.Event()
        self._publisher = transport.publisher(keys.ctl_faults)
        transport.subscribe(keys.ctl_faults, self._on_table)
        self.clock = SimClock(transport, keys, lambda usec: self._sample.set())

    @property
    def now_usec(self) -> int | None:
        return self.clock.usec

    def _on_table(self, key: str, payload: bytes) -> None:
        try:
            self.table = decode_table(self._parser.parse(payload))
        except FaultError as exc:
            _complain(f"ignoring a bad fault table on {key}: {exc}")
        self._sample.set()

    async def until(self, done: Callable[[], bool], timeout_s: float | None = None) -> bool:
        """Wait until `done()` holds after some sample, or `timeout_s` passes; whether it holds."""
        try:
            async with asyncio.timeout(timeout_s):
                while not done():
                    self._sample.clear()
                    await self._sample.wait()
        except TimeoutError:
            pass
        return done()

    async def learn(self) -> FaultTable:
        """The current table (empty when nobody answers), after waiting briefly for it and the clock."""
        await self.until(lambda: self.table is not None and self.now_usec is not None, TABLE_WAIT_S)
        if self.table is None:
            self.table = FaultTable()
        if self.now_usec is not None:
            self.table.expire(self.now_usec)
        return self.table

    async def reach(self, due_usec: int) -> bool:
        """Wait for simulation time `due_usec`; False if the clock falls silent for CLOCK_WAIT_S."""
        return await self.clock.until(due_usec, CLOCK_WAIT_S)

    def publish(self, table: FaultTable) -> None:
        self.table = table
        self._publisher.put(encode_table(self._codec, table))


# --- what a command does -------------------------------------------------------------------------

async def _change(link: FaultLink, edit: Edit, *, publish: bool, needs_clock: bool) -> int:
    """One edit of the current table (or a look at it), then one put of the result."""
    table = await link.learn()
    if needs_clock and link.now_usec is None:
        _complain(f"--duration counts simulation time, but nothing arrived on {link.keys.clock} "
                  f"within {TABLE_WAIT_S:g} s: is the simulator running?")
        return 1
    try:
        lines = edit(table, link.now_usec or 0)
    except FaultError as exc:
        _complain(str(exc))
        return 1
    print("\n".join(lines))
    if publish:
        link.publish(table)
        await asyncio.sleep(PUT_SETTLE_S)
    return 0


async def _play(link: FaultLink, path: Path, steps: list[Step]) -> int:
    """Apply each step when simulation time reaches its `at` from the first clock seen."""
    await link.learn()
    if not await link.reach(0):
        _complain(f"no simulation clock on {link.keys.clock} within {CLOCK_WAIT_S:g} s: is the simulator running?")
        return 1
    start = link.now_usec
    print(f"{path}: {len(steps)} step(s) from t={start / 1e6:.1f} s", flush=True)
    for number, step in enumerate(steps, start=1):
        if not await link.reach(start + round(step.at_s * 1e6)):
            _complain(f"the simulation clock stopped at t={link.now_usec / 1e6:.1f} s before step {number}; "
                      f"steps {number}..{len(steps)} were not applied")
            return 1
        table = link.table
        table.expire(link.now_usec)
        line = step.apply(table, link.now_usec)
        link.publish(table)
        print(f"t={link.now_usec / 1e6:.1f} s step {number}: {line}", flush=True)
    await asyncio.sleep(PUT_SETTLE_S)
    return 0


def _list(table: FaultTable, now_usec: int) -> list[str]:
    clock = f" at t={now_usec / 1e6:.1f} s" if now_usec else ""
    return [f"{len(table)} active fault(s){clock}", *table.lines()]


def _clear(fault_id: int | None) -> Edit:
    """Clear one fault by id, or every fault with None."""
    def edit(table: FaultTable, now_usec: int) -> list[str]:
        removed = table.clear(fault_id)
        return [f"cleared {', '.join(f'#{i}' for i in removed)}" if removed else "no active faults to clear"]
    return edit


async def _session(router: str, keys: Keys, work: Work) -> int:
    transport = Transport(router)
    try:
        transport.open(asyncio.get_running_loop())
    except TransportError as exc:
        _complain(f"cannot reach the swarm's router at {router} (is `shapeshifter launch` running?): {exc}")
        return 1
    try:
        return await work(FaultLink(transport, keys))
    finally:
        transport.close()


# --- arguments -----------------------------------------------------------------------------------

def _clear_target(text: str) -> int | None:
    """`all` -> None, else a fault id."""
    if text == "all":
        return None
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a fault id (1, 2, ...) or all")
    return int(text)


def _add_common(parser: argparse.ArgumentParser, *, defaults: bool) -> None:
    """--swarm and --router, before or after the fault subcommand (only the first sets defaults)."""
    parser.add_argument("--swarm", default=DEFAULT_SWARM if defaults else argparse.SUPPRESS,
                        help=f"swarm name, the Zenoh key prefix ss/<swarm> (default {DEFAULT_SWARM})")
    parser.add_argument("--router", default=DEFAULT_ENDPOINT if defaults else argparse.SUPPRESS,
                        help=f"Zenoh router endpoint of the swarm (default {DEFAULT_ENDPOINT})")


def _leaf(kinds, name: str, help_text: str) -> argparse.ArgumentParser:
    leaf = kinds.add_parser(name, help=help_text, description=help_text[0].upper() + help_text[1:] + ".")
    _add_common(leaf, defaults=False)
    leaf.set_defaults(fault_parser=leaf)
    return leaf


def _fault_leaf(kinds, name: str, help_text: str, *, scoped: bool = True) -> argparse.ArgumentParser:
    """A subcommand that adds one fault: --duration, and where it acts (--link, --node, --all)."""
    leaf = _leaf(kinds, name, help_text)
    leaf.set_defaults(link=None, node=None, all=False, groups=[])
    leaf.add_argument("--duration", type=non_negative_float, default=0.0, metavar="S",
                      help="end the fault after S simulation seconds (default 0: until cleared)")
    if scoped:
        scope = leaf.add_mutually_exclusive_group(required=True)
        scope.add_argument("--link", metavar="A-B", help="one link, e.g. homebase-cobot-1")
        scope.add_argument("--node", metavar="N", help="every link of node N (cobot-K, K, homebase)")
        scope.add_argument("--all", action="store_true", help="every link")
    return leaf


def _add_kinds(kinds) -> None:
    _fault_leaf(kinds, "loss", "lose a percentage of frames").add_argument("percent", type=float, metavar="PERCENT", help="0..100")
    latency = _fault_leaf(kinds, "latency", "delay frames")
    latency.add_argument("ms", type=float, metavar="MS", help="added latency in milliseconds")
    latency.add_argument("--jitter", type=float, default=0.0, metavar="MS", help="uniform ± jitter in milliseconds (default 0)")
    _fault_leaf(kinds, "bandwidth", "cap the bandwidth").add_argument("bits_per_s", type=float, metavar="BITS_PER_S", help="> 0")
    _fault_leaf(kinds, "partition", "split the nodes into groups that cannot hear each other", scoped=False).add_argument(
        "groups", nargs="+", metavar="GROUP", help="a comma list of nodes, e.g. homebase,cobot-1 cobot-2,cobot-3; nodes not listed form one more group")
    _fault_leaf(kinds, "blackout", "silence one node: it neither sends nor receives", scoped=False).add_argument(
        "node", metavar="NODE", help="cobot-K, K or homebase")
    _fault_leaf(kinds, "corrupt", "flip bits in frames").add_argument("ber", type=float, metavar="BER", help="probability per bit, 0..1")
    _fault_leaf(kinds, "duplicate", "deliver a percentage of frames twice").add_argument("percent", type=float, metavar="PERCENT", help="0..100")
    _leaf(kinds, "clear", "remove one fault or every fault").add_argument(
        "target", nargs="?", default=None, type=_clear_target, metavar="ID|all", help="a fault id from `list`, or all (default)")
    _leaf(kinds, "list", "print the active faults")


def add_parser(sub) -> None:
    """`shapeshifter fault ...` under the command's subparsers."""
    yaml_note = "or YAML (.yaml, .yml)" if yaml_available() else "only; YAML (.yaml, .yml) needs PyYAML, which is not installed"
    fault = sub.add_parser(
        "fault", help="inject, clear or list radio-link faults, or play a fault scenario",
        description="Change the swarm's radio-link fault table (Zenoh key ss/<swarm>/ctl/faults): each command waits "
                    f"up to {TABLE_WAIT_S:g} s for the current table, changes it and publishes it. Nodes: cobot-K (or K), "
                    "homebase, all. Durations and scenario times are simulation seconds.")
    fault.add_argument("--scenario", metavar="FILE", type=Path,
                       help=f"play the timed steps of FILE against simulation time: TOML (.toml) {yaml_note}")
    _add_common(fault, defaults=True)
    fault.set_defaults(fault_parser=fault)
    _add_kinds(fault.add_subparsers(dest="fault_command", metavar="FAULT"))


def _work(args: argparse.Namespace) -> Work:
    """What the command will do, checked whole before the network is touched (FaultError, ScenarioError)."""
    if args.scenario is not None:
        steps = parse_scenario(args.scenario)
        return lambda link: _play(link, args.scenario, steps)
    if args.fault_command == "list":
        return lambda link: _change(link, _list, publish=False, needs_clock=False)
    if args.fault_command == "clear":
        return lambda link: _change(link, _clear(args.target), publish=True, needs_clock=False)
    node = "all" if args.all else args.node
    step = Step(0.0, fault_from(args.fault_command, vars(args), link=args.link, node=node, groups=args.groups), args.duration)
    return lambda link: _change(link, lambda table, now: [step.apply(table, now)], publish=True, needs_clock=args.duration > 0)


def run(args: argparse.Namespace) -> int:
    """`shapeshifter fault`: 2 for bad arguments (nothing published), 1 when the swarm cannot be reached."""
    parser = args.fault_parser
    if args.scenario is None and args.fault_command is None:
        parser.error("give a fault command (loss, latency, ..., clear, list) or --scenario FILE")
    if args.scenario is not None and args.fault_command is not None:
        parser.error(f"give either --scenario or the {args.fault_command} command, not both")
    keys = keys_from(parser, args)
    try:
        work = _work(args)
    except (FaultError, ScenarioError) as exc:
        parser.error(str(exc))
    try:
        return asyncio.run(_session(args.router, keys, work))
    except KeyboardInterrupt:
        return 130
