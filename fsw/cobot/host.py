"""A Cobot host: one process running one or more Cobots, each isolated as a process would make it.

`CobotHost` is the logic: it takes one batched sensor message per step (every hosted Cobot's HIL
datagram, `hil.contract.decode_batch`), steps each Cobot, and answers with one message of their
HIL_ACTUATOR_CONTROLS frames; then it runs the work the simulator need not wait for (radio,
telemetry, logs). An exception in one Cobot stops that Cobot alone: it is closed, left out of
every later step, and reported through `on_failure`; the others go on. `run_host` is the thin
wrapper: the lockstep link to the simulator (`hil/link.py`, found through Zenoh and connected
again if it breaks), and on Zenoh per Cobot a presence token `alive/cobot-K` (supervisors) and
`hosted/<host>/cobot-K` (the simulator's lockstep roster), and after each step one put of its
Cobots' radio transmissions on `radio/<host>`.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Callable

from fsw.core.keys import Keys, cobot_node, host_name
from fsw.core.log_context import logging_as
from fsw.core.params import ParamStore
from fsw.core.radio_port import Air
from fsw.core.runtime import settle_heap
from fsw.core.transport import Transport, endpoint_host
from fsw.cobot.node import CobotNode
from fsw.cobot.params import ALL
from hil.contract import BatchError, decode_batch
from hil.link import HostLink

log = logging.getLogger("host")

ASK_TIMEOUT_S = 1.0  # for the simulator's answer to where its lockstep link listens
LINK_RETRY_S = 0.5  # between attempts to reach a simulator that is not up (yet, or again)


def cobot_params(sysid: int, run_dir: Path | None) -> ParamStore:
    """A Cobot's own parameters, persisted in <run_dir>/state/cobot-K.params.json."""
    path = None
    if run_dir is not None:
        state_dir = run_dir / "state"
        state_dir.mkdir(parents=True, exist_ok=True)
        path = state_dir / f"{cobot_node(sysid)}.params.json"
    params = ParamStore(ALL, path)
    if params["MAV_SYS_ID"] != sysid:
        params.set("MAV_SYS_ID", sysid)
    return params


class CobotHost:
    def __init__(self, sysids: list[int], run_dir: Path | None = None,
                 make_cobot: Callable[[int, ParamStore, Air, Path | None], CobotNode] = CobotNode):
        if not sysids or len(set(sysids)) != len(sysids):
            raise ValueError(f"a host needs distinct system ids, got {sysids}")
        self.name = host_name(sysids)
        self.air = Air(self.name)
        self.cobots: dict[int, CobotNode] = {}
        self.failed: dict[int, str] = {}  # system id -> what stopped it
        self.on_failure: Callable[[int], None] = lambda sysid: None
        self.bad_batches = 0
        self.strays = 0  # batch entries for a Cobot not (or no longer) hosted here
        self._stepped: list[CobotNode] = []
        for sysid in sysids:
            with logging_as(cobot_node(sysid)):
                self.cobots[sysid] = make_cobot(sysid, cobot_params(sysid, run_dir), self.air, run_dir)

    def step(self, payload: bytes) -> bytes:
        """One batched sensor message in, the batched actuator answer out (b"" if none)."""
        try:
            entries = decode_batch(payload)
        except BatchError as exc:
            self.bad_batches += 1
            log.warning("sensor batch dropped: %s", exc)
            return b""
        answers, stepped = [], self._stepped
        stepped.clear()
        for sysid, datagram in entries:
            cobot = self.cobots.get(sysid)
            if cobot is None:
                self.strays += 1
                continue
            frame = self._step_one(cobot, datagram)
            if frame is not None:
                answers.append(frame)
                stepped.append(cobot)
        return b"".join(answers)

    def after_step(self) -> list[tuple[CobotNode, bytes]]:
        """The rest of the step for each Cobot that stepped; the (Cobot, status frames) due."""
        statuses = []
        for cobot in self._stepped:
            status = self._after_step_one(cobot)
            if status is not None:
                statuses.append((cobot, status))
        return statuses

    def _step_one(self, cobot: CobotNode, datagram: bytes) -> bytes | None:
        with logging_as(cobot.node):
            try:
                return cobot.step(datagram)
            except Exception as exc:
                self._fail(cobot, exc)
                return None

    def _after_step_one(self, cobot: CobotNode) -> bytes | None:
        with logging_as(cobot.node):
            try:
                return cobot.after_step()
            except Exception as exc:
                self._fail(cobot, exc)
                return None

    def _fail(self, cobot: CobotNode, exc: Exception) -> None:
        log.error("%s stopped by an error in its flight software; the host's other Cobots go on",
                  cobot.node, exc_info=exc)
        del self.cobots[cobot.sysid]
        self.failed[cobot.sysid] = f"{type(exc).__name__}: {exc}"
        try:
            cobot.close()
        except Exception:
            log.exception("%s: error while closing", cobot.node)
        self.on_failure(cobot.sysid)

    def close(self) -> None:
        for cobot in list(self.cobots.values()):
            with logging_as(cobot.node):
                cobot.close()


def connect_to_simulator(name: str, transport: Transport, keys: Keys, stop: threading.Event) -> HostLink | None:
    """The lockstep link of host `name`: ask Zenoh for the simulator's port and connect to it on
    the router's machine (where the simulator runs), again and again until it works; None once
    `stop` is set."""
    while not stop.is_set():
        answer = transport.ask(keys.sim_lockstep, ASK_TIMEOUT_S)
        if answer is not None:
            try:
                link = HostLink.connect((endpoint_host(transport.endpoint), int(answer)), name)
                log.info("%s linked to the simulator (port %d)", name, int(answer))
                return link
            except (ValueError, OSError) as exc:
                log.warning("%s cannot reach the simulator's lockstep link at port %r: %s", name, answer, exc)
        stop.wait(LINK_RETRY_S)
    return None


def run_host(host: CobotHost, transport: Transport, keys: Keys, stop: threading.Event) -> int:
    """Serve the host until `stop`; exit status 1 if every Cobot of it failed."""
    t = transport
    host.air.open(t, keys)
    held: list[HostLink] = []  # the link in use, for the interrupt to close

    def interrupt() -> None:
        if held:
            held[0].close()

    t.on_interrupt(interrupt)
    link = connect_to_simulator(host.name, t, keys, stop)  # before the simulator learns of the Cobots
    if link is None:
        host.close()
        return 0
    held.append(link)
    status = {sysid: t.publisher(keys.status(cobot.node)) for sysid, cobot in host.cobots.items()}
    for cobot in host.cobots.values():
        cobot.dtn.requests = t.requests(keys.dtn(cobot.node))  # the command line's `dtn send` and `dtn ls`
    presence = {sysid: (t.declare_presence(keys.alive(cobot.node)), t.declare_presence(keys.hosted(host.name, cobot.node)))
                for sysid, cobot in host.cobots.items()}

    def withdraw(sysid: int) -> None:
        for token in presence.pop(sysid):
            token.withdraw()

    host.on_failure = withdraw
    log.info("%s up with %s, waiting for the simulator", host.name, ", ".join(c.node for c in host.cobots.values()))
    settle_heap()
    try:
        while not stop.is_set() and host.cobots:
            payload = held[0].take()
            if payload is None:  # interrupted (the process is stopping), or the link broke
                held[0].close()
                if stop.is_set():
                    break
                log.warning("%s lost its lockstep link; connecting again", host.name)
                link = connect_to_simulator(host.name, t, keys, stop)
                if link is None:
                    break
                held[0] = link
                continue
            answer = host.step(payload)
            if answer:
                held[0].put(answer)
            for cobot, frames in host.after_step():
                status[cobot.sysid].put(frames)
            host.air.flush()
    finally:
        held[0].close()
        host.close()
    if not host.cobots:
        log.error("%s: every Cobot stopped (%s)", host.name, "; ".join(f"cobot-{k}: {why}" for k, why in host.failed.items()))
        return 1
    return 0
