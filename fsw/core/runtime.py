"""Process runtime shared by every node: logging, signals, the transport, orderly shutdown.

`run_node` opens the Zenoh transport, runs the node's coroutine until it returns or SIGINT/SIGTERM
arrives, and closes the transport on every path (a session left open hangs the interpreter at
exit). The exit status is the node's return value.
"""

from __future__ import annotations

import asyncio
import logging
import signal
import sys
from pathlib import Path
from typing import Awaitable, Callable

from fsw.core.transport import Transport, TransportError

NodeMain = Callable[[Transport, asyncio.Event], Awaitable[int]]


def setup_logging(name: str, run_dir: Path | None, level: int = logging.INFO) -> None:
    """Log to stderr and, with a run folder, to <run_dir>/logs/<name>.log."""
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if run_dir is not None:
        (run_dir / "logs").mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(run_dir / "logs" / f"{name}.log"))
    logging.basicConfig(level=level, format=f"%(asctime)s {name} %(name)s %(levelname)s %(message)s",
                        handlers=handlers, force=True)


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
