"""The Cobot process: HIL steps in, actuators out, MAVLink over the radio, all on sim time.

Zenoh callbacks only store bytes: the latest HIL step goes into a one-slot mailbox (a Cobot
that falls behind skips to the newest step instead of queueing), radio frames are parsed and
dispatched in the loop. Any exception while handling one frame is counted and logged; it never
stops the process. Every frame sent and received, and the simulator's ground truth at 10 Hz,
go into the Cobot's telemetry log (logs/cobot-K.tlog). An injected MAVLINK_SIGNAL failure
silences the radio both ways; only the injection command that ends it still gets through.
"""

from __future__ import annotations

import asyncio
import logging
import time
from pathlib import Path

from fsw.core.keys import HOMEBASE_SYSID, Keys, cobot_node
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.node_status import encode_status
from fsw.core.params import ParamStore
from fsw.core.radio_port import RadioPort
from fsw.core.tlog import TlogWriter
from fsw.core.transport import Transport
from fsw.cobot.commands import command_of
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.mavlink_endpoint import MavlinkEndpoint
from hil.contract import decode_step, encode_actuators

log = logging.getLogger("cobot")

STATUS_PERIOD_US = 1_000_000
TRUTH_LOG_PERIOD_US = 100_000
RADIO_STATUS_PERIOD_S = 1.0
# Frames of 5 steps go out as one radio packet: each packet costs a Zenoh hop and the radio layer
# of every node that takes it in, so packets per second, not bytes, are what a swarm's air costs.
RADIO_BATCH_US = 20_000
COMMANDS = (mav.MAVLINK_MSG_ID_COMMAND_LONG, mav.MAVLINK_MSG_ID_COMMAND_INT)


def ends_signal_failure(msg) -> bool:
    """The one message a Cobot with its MAVLink signal failed still takes: the injection clearing it."""
    if msg.get_msgId() not in COMMANDS or msg.command != mav.MAV_CMD_INJECT_FAILURE:
        return False
    c = command_of(msg)
    return c.params[0] == mav.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL and c.params[1] == mav.FAILURE_TYPE_OK


class CobotNode:
    def __init__(self, sysid: int, params: ParamStore, transport: Transport, keys: Keys, run_dir: Path | None = None):
        self.sysid = sysid
        self.node = cobot_node(sysid)
        self.transport = transport
        self.keys = keys
        self.fsw = FlightSoftware(params, lambda severity, text: self.endpoint.statustext(severity, text), seed=sysid)
        self._outbox: list[bytes] = []
        mission_path = run_dir / "state" / f"{self.node}.mission.json" if run_dir is not None else None
        self.endpoint = MavlinkEndpoint(sysid, self.fsw, params, self._outbox.append, mission_path)
        self.tlog = TlogWriter(run_dir / "logs" / f"{self.node}.tlog", time.time_ns() // 1000) if run_dir else None
        self.radio = RadioPort(self.node, sysid, seed=sysid)
        self.endpoint.telemetry.add_builder(mav.MAVLINK_MSG_ID_RADIO_STATUS, self._radio_status, RADIO_STATUS_PERIOD_S)
        self.radio_queue_full = 0
        self.hil_parser = DatagramParser()
        self.radio_parser = DatagramParser()
        self.errors = 0
        self.silenced = 0  # frames dropped while the MAVLink signal is failed
        self._latest: bytes | None = None
        self._wake = asyncio.Event()
        self._next_status = 0
        self._next_truth_log = 0
        self._next_flush = 0

    def _on_sensor(self, key: str, payload: bytes) -> None:
        self._latest = payload
        self._wake.set()

    def _on_radio(self, payload: bytes) -> None:
        """MAVLink frames the radio delivered to this Cobot."""
        silent = self.fsw.injector.mavlink_signal_off
        for msg in self.radio_parser.parse(payload):
            if silent and not ends_signal_failure(msg):
                self.silenced += 1
                continue
            self._log(msg.get_msgbuf())
            try:
                self.endpoint.handle(msg)
            except Exception:  # one bad frame must not stop the flight software
                self.errors += 1
                log.exception("error handling %s", msg.get_type())
        self._flush(silent)

    def _flush(self, silent: bool) -> None:
        """Send the outbox; a Cobot whose signal was already failed sends nothing."""
        if not self._outbox:
            return
        if silent and self.fsw.injector.mavlink_signal_off:
            self.silenced += len(self._outbox)
        else:
            for frame in self._outbox:
                self._log(frame)
            # a Cobot's frames are for the ground: all go to the homebase's gateway
            if not self.radio.send(b"".join(self._outbox), HOMEBASE_SYSID):
                self.radio_queue_full += 1
        self._outbox.clear()

    def _log(self, frame: bytes) -> None:
        if self.tlog is not None:
            self.tlog.write(self.fsw.now, frame)

    async def run(self, stop: asyncio.Event) -> int:
        t = self.transport
        self.radio.open(t, self.keys)
        actuator = t.publisher(self.keys.hil_actuator(self.sysid))
        status = t.publisher(self.keys.status(self.node))
        t.subscribe(self.keys.hil_sensor(self.sysid), self._on_sensor)
        t.declare_presence(self.keys.alive(self.node))
        log.info("cobot %d up, waiting for the simulator", self.sysid)
        stopper = asyncio.create_task(self._wake_on(stop))
        try:
            while not stop.is_set():
                await self._wake.wait()
                if stop.is_set():
                    break
                self._wake.clear()
                payload, self._latest = self._latest, None
                if payload is None:
                    continue
                msgs = self.hil_parser.parse(payload)
                step = decode_step(msgs)
                if step is None:
                    self.hil_parser.dropped += 1
                    continue
                controls, armed = self.fsw.step(step)
                actuator.put(encode_actuators(self.endpoint.codec, step.time_usec, controls, armed))
                for delivered in self.radio.poll(step.time_usec):
                    self._on_radio(delivered)
                self.endpoint.after_step(step.time_usec)
                if step.time_usec >= self._next_flush:  # one radio packet per 20 ms, not per step
                    self._next_flush = step.time_usec + RADIO_BATCH_US
                    self._flush(self.fsw.injector.mavlink_signal_off)
                if step.time_usec >= self._next_truth_log:
                    self._next_truth_log = step.time_usec + TRUTH_LOG_PERIOD_US
                    self._log_truth(msgs)
                if step.time_usec >= self._next_status:
                    self._next_status = step.time_usec + STATUS_PERIOD_US
                    status.put(self._status_frame(step.time_usec))
        finally:
            stopper.cancel()
            if self.tlog is not None:
                self.tlog.close()
        return 0

    def _log_truth(self, msgs) -> None:
        for msg in msgs:
            if msg.get_msgId() == mav.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
                self._log(msg.get_msgbuf())

    async def _wake_on(self, stop: asyncio.Event) -> None:
        await stop.wait()
        self._wake.set()

    def _radio_status(self):
        """RADIO_STATUS as a SiK radio reports it, for the link toward the homebase (or the best
        peer): delivery ratio as RSSI, free queue as txbuf, frames lost as rxerrors."""
        rows = self.radio.stats()
        if not rows:
            return None
        row = next((r for r in rows if r.peer == HOMEBASE_SYSID), max(rows, key=lambda r: r.delivered))
        heard = row.delivered + row.lost
        rssi = int(254 * row.delivered / heard) if heard else 0
        tx = self.radio.mesh.tx
        txbuf = max(0, 100 - int(100 * tx.queued_bytes / tx.queue_limit_bytes))
        return self.endpoint.codec.mav.radio_status_encode(rssi, rssi, txbuf, 0, 0, row.lost % 65536, 0)

    def _status_frame(self, now: int) -> bytes:
        fsw = self.fsw
        state, home, bat = fsw.state.latest, fsw.home.latest, fsw.battery.latest
        alt = home.pos[2] - state.pos[2] if state is not None and home is not None else float("nan")
        battery = int(round(bat.remaining * 100)) if bat is not None and bat.remaining >= 0 else -1
        dropped = self.hil_parser.dropped + self.radio_parser.dropped + self.errors
        return encode_status(self.endpoint.codec, now, mav.SS_NODE_KIND_COBOT, armed=fsw.commander.armed,
                             custom_mode=self.endpoint.custom_mode(), altitude=alt, battery=battery,
                             dropped=dropped) + self.radio.stats_frames(self.endpoint.codec)
