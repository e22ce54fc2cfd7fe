"""Process runtime shared by every node: logging, signals, the transport, orderly shutdown.

`run_node` opens the Zenoh transport, runs the node's coroutine until it returns or SIGINT/SIGTERM
arrives, and closes the transport on every path (a session left open hangs the interpreter at
exit). The exit status is the node's return value.

A process that runs several nodes (a Cobot host) says whose code runs with
`fsw.core.log_context.logging_as(node)`: every record carries that node's name, and each node
also gets a log file of its own.
"""

from __future__ import annotations

import asyncio
import gc
import logging
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Awaitable, Callable

from fsw.core.log_context import running_node
from fsw.core.transport import Transport, TransportError

NodeMain = Callable[[Transport, asyncio.Event], Awaitable[int]]

# A young-generation collection every this many net new container objects (CPython's default is
# 700). A swarm's step keeps hundreds for a while (radio statistics windows, queues, heaps): at
# 700 one ran every step and, with the older generations, took 6.5 % of a 100-Cobot step.
GC_YOUNG_THRESHOLD = 20_000
# How much lower than the simulator the Cobot hosts and the homebase run (a nice value; 0..19).
# The simulator's sensing and pybullet are the serial part of every step; a host's work off that
# path (radio, telemetry, logs after it answered) overlaps it. At the same priority, on two cores,
# two hosts' after-step work took the simulator's core often enough to stretch a 48-Cobot step by
# 1-2 ms of 6.5 (its puts returned late, its wake-ups waited for a core).
YIELD_TO_SIM_NICE = 10


class _NodeFilter(logging.Filter):
    """Stamps each record with the node whose code runs; with `only`, keeps only that node's."""

    def __init__(self, only: str | None = None):
        super().__init__()
        self.only = only

    def filter(self, record: logging.LogRecord) -> bool:
        record.node = running_node.get() or "-"
        return self.only is None or record.node == self.only


def setup_logging(name: str, run_dir: Path | None, level: int = logging.INFO, nodes: list[str] = ()) -> None:
    """Log to stderr and, with a run folder, to <run_dir>/logs/<name>.log; each of `nodes` (the
    Cobots of a host) also to <run_dir>/logs/<node>.log, with the records logged as that node."""
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    only: list[str | None] = [None]
    if run_dir is not None:
        (run_dir / "logs").mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(run_dir / "logs" / f"{name}.log"))
        only.append(None)
        for node in nodes:
            handlers.append(logging.FileHandler(run_dir / "logs" / f"{node}.log"))
            only.append(node)
    node_field = " %(node)s" if nodes else ""
    formatter = logging.Formatter(f"%(asctime)s {name}{node_field} %(name)s %(levelname)s %(message)s")
    for handler, node in zip(handlers, only):
        handler.addFilter(_NodeFilter(node))
        handler.setFormatter(formatter)
    logging.basicConfig(level=level, handlers=handlers, force=True)


async def _serve(main: NodeMain, endpoint: str, router: bool) -> int:
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    transport = Transport(endpoint, router=router)
    try:
        transport.open(loop)
    except TransportError as exc:
        logging.getLogger("runtime").error("%s", exc)
        return 3
    try:
        return await main(transport, stop)
    finally:
        transport.close()


def settle_heap() -> None:
    """Called by a stepping node before its loop: what it has built by then (modules, the world,
    its Cobots) lives as long as the process, so it leaves the collector's generations for good
    (`gc.freeze`) instead of being traversed by every full collection, and young collections come
    every GC_YOUNG_THRESHOLD net allocations. Garbage in reference cycles is still collected."""
    gc.collect()
    gc.freeze()
    gc.set_threshold(GC_YOUNG_THRESHOLD, 10, 10)


def yield_to_simulator() -> None:
    """Run this process YIELD_TO_SIM_NICE below the simulator's priority. Call it before any
    thread starts: Linux keeps a nice value per thread, and new threads take their creator's."""
    try:
        os.nice(YIELD_TO_SIM_NICE)
    except OSError as exc:  # a platform without nice values: the swarm runs, only slower
        logging.getLogger("runtime").warning("cannot lower this process's priority: %s", exc)


def run_stepping_node(main: Callable[[Transport, threading.Event], int], endpoint: str) -> int:
    """Run a node whose loop is the lockstep step, in this thread without asyncio (the sim and
    the Cobot hosts: see `transport.Inbox` for why), as a Zenoh peer (the lockstep goes straight
    between peers, not through the router). SIGINT and SIGTERM set `stop` and interrupt the
    transport's mailboxes; the node's loop must look at `stop` at least every half second when
    it is not blocked in one. A thread of its own does it, woken through Python's signal wake-up
    pipe: a thread blocked in a mailbox runs no Python signal handler until it returns."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    woken, wake = os.pipe()
    os.set_blocking(wake, False)
    signal.set_wakeup_fd(wake)  # written in the signal handler's C part, whichever thread it ran on
    transport = Transport(endpoint, peer=True)

    def take_signals() -> None:
        os.read(woken, 1)
        stop.set()
        transport.interrupt()

    threading.Thread(target=take_signals, name="signals", daemon=True).start()
    try:
        transport.open()
    except TransportError as exc:
        logging.getLogger("runtime").error("%s", exc)
        return 3
    try:
        return main(transport, stop)
    finally:
        transport.close()


def run_node(main: NodeMain, endpoint: str, *, router: bool = False) -> int:
    try:
        return asyncio.run(_serve(main, endpoint, router))
    except KeyboardInterrupt:
        return 130


async def wait_or_stop(stop: asyncio.Event, delay: float) -> bool:
    """Sleep up to `delay` seconds; True if `stop` was set meanwhile."""
    try:
        await asyncio.wait_for(stop.wait(), delay)
        return True
    except asyncio.TimeoutError:
        return False
