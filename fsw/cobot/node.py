"""The Cobot process: HIL steps in, actuators out, MAVLink over the radio, all on sim time.

Zenoh callbacks only store bytes: the latest HIL step goes into a one-slot mailbox (a Cobot
that falls behind skips to the newest step instead of queueing), radio frames are parsed and
dispatched in the loop. Any exception while handling one frame is counted and logged; it never
stops the process.
"""

from __future__ import annotations

import asyncio
import logging

from fsw.core.keys import HOMEBASE_NODE, Keys, cobot_node
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.node_status import encode_status
from fsw.core.params import ParamStore
from fsw.core.transport import Transport
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.mavlink_endpoint import MavlinkEndpoint
from hil.contract import decode_step, encode_actuators

log = logging.getLogger("cobot")

STATUS_PERIOD_US = 1_000_000


class CobotNode:
    def __init__(self, sysid: int, params: ParamStore, transport: Transport, keys: Keys):
        self.sysid = sysid
        self.node = cobot_node(sysid)
        self.transport = transport
        self.keys = keys
        self.fsw = FlightSoftware(params, lambda severity, text: self.endpoint.statustext(severity, text))
        self._outbox: list[bytes] = []
        self.endpoint = MavlinkEndpoint(sysid, self.fsw, params, self._outbox.append)
        self.hil_parser = DatagramParser()
        self.radio_parser = DatagramParser()
        self.errors = 0
        self._latest: bytes | None = None
        self._wake = asyncio.Event()
        self._next_status = 0

    def _on_sensor(self, key: str, payload: bytes) -> None:
        self._latest = payload
        self._wake.set()

    def _on_radio(self, key: str, payload: bytes) -> None:
        for msg in self.radio_parser.parse(payload):
            try:
                self.endpoint.handle(msg)
            except Exception:  # one bad frame must not stop the flight software
                self.errors += 1
                log.exception("error handling %s", msg.get_type())
        self._flush()

    def _flush(self) -> None:
        if self._outbox:
            self.radio.put(b"".join(self._outbox))
            self._outbox.clear()

    async def run(self, stop: asyncio.Event) -> int:
        t = self.transport
        self.radio = t.publisher(self.keys.radio(self.node))
        actuator = t.publisher(self.keys.hil_actuator(self.sysid))
        status = t.publisher(self.keys.status(self.node))
        t.subscribe(self.keys.hil_sensor(self.sysid), self._on_sensor)
        t.subscribe(self.keys.radio(HOMEBASE_NODE), self._on_radio)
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
                step = decode_step(self.hil_parser.parse(payload))
                if step is None:
                    self.hil_parser.dropped += 1
                    continue
                controls, armed = self.fsw.step(step)
                actuator.put(encode_actuators(self.endpoint.codec, step.time_usec, controls, armed))
                self.endpoint.run_streams(step.time_usec)
                self._flush()
                if step.time_usec >= self._next_status:
                    self._next_status = step.time_usec + STATUS_PERIOD_US
                    status.put(self._status_frame(step.time_usec))
        finally:
            stopper.cancel()
        return 0

    async def _wake_on(self, stop: asyncio.Event) -> None:
        await stop.wait()
        self._wake.set()

    def _status_frame(self, now: int) -> bytes:
        fsw = self.fsw
        state, home, bat = fsw.state.latest, fsw.home.latest, fsw.battery.latest
        alt = home.pos[2] - state.pos[2] if state is not None and home is not None else float("nan")
        battery = int(round(bat.remaining * 100)) if bat is not None and bat.remaining >= 0 else -1
        dropped = self.hil_parser.dropped + self.radio_parser.dropped + self.errors
        return encode_status(self.endpoint.codec, now, mav.SS_NODE_KIND_COBOT, armed=fsw.commander.armed,
                             custom_mode=self.endpoint.custom_mode(), altitude=alt, battery=battery, dropped=dropped)
