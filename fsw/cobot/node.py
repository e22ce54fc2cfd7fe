"""One hosted Cobot: HIL steps in, actuators out, MAVLink over the radio, all on sim time.

The Cobot owns no I/O of its own: its host (`fsw.cobot.host`) hands it each step's sensor datagram
and publishes what it returns, and its radio is a node on the host's `Air`. Everything else is its
own, as a process of its own would make it: parameters, mission, state files, telemetry log,
radio node, random seeds and MAVLink sequence. Any exception while handling one radio frame is
counted and logged and never stops the Cobot; an exception in its step stops it (the host's
business). Every frame sent and received, and the simulator's ground truth at 10 Hz, go into
the Cobot's telemetry log (logs/cobot-K.tlog). An injected MAVLINK_SIGNAL failure silences the
radio both ways; only the injection command that ends it still gets through. Its DTN bundle agent
runs on the same radio (fsw/dtn/radio_cl.py), with its own endpoints (fsw/cobot/dtn_services.py)
and each flight's log sent to Earth when it disarms (fsw/cobot/flight_log.py).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from mypy_extensions import mypyc_attr

from fsw.core.keys import EARTH_NODE, HOMEBASE_SYSID, cobot_node
from fsw.core.mavlink import DatagramParser, mav
from fsw.core.node_status import encode_status
from fsw.core.params import ParamStore
from fsw.core.radio_port import Air, RadioPort
from fsw.core.tlog import TlogWriter
from fsw.cobot.commands import command_of
from fsw.cobot.flight import FlightSoftware
from fsw.cobot.mavlink_endpoint import MavlinkEndpoint
from fsw.cobot.dtn_services import CobotServices
from fsw.cobot.flight_log import FlightLogs
from fsw.dtn.bundle import endpoint
from fsw.dtn.store import QuotaFull
from fsw.dtn.radio_cl import open_node, status_message
from hil.contract import HIL_STATE, decode_step, encode_actuators, step_frames

log = logging.getLogger("cobot")

STATUS_PERIOD_US = 1_000_000
TRUTH_LOG_PERIOD_US = 100_000
RADIO_STATUS_PERIOD_S = 1.0
DTN_STATUS_PERIOD_S = 1.0  # SS_DTN_STATUS, the bundle agent's store and counters
FLIGHT_LOG_LIFETIME_MS = 30 * 24 * 3600 * 1000  # a flight log waits a month for its way to Earth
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


@mypyc_attr(allow_interpreted_subclasses=True)  # tests and the raising host inject faults by subclassing
class CobotNode:
    def __init__(self, sysid: int, params: ParamStore, air: Air, run_dir: Path | None = None):
        self.sysid = sysid
        self.node = cobot_node(sysid)
        self.fsw = FlightSoftware(params, lambda severity, text: self.endpoint.statustext(severity, text), seed=sysid,
                                  sysid=sysid)
        self._outbox: list[bytes] = []
        self._to_cobots: dict[int, list[bytes]] = {}  # frames for other Cobots (a docking partner), by system id
        mission_path = run_dir / "state" / f"{self.node}.mission.json" if run_dir is not None else None
        self.endpoint = MavlinkEndpoint(sysid, self.fsw, params, self._outbox.append, mission_path, self._to_cobot)
        self.tlog = TlogWriter(run_dir / "logs" / f"{self.node}.tlog", time.time_ns() // 1000) if run_dir else None
        self.radio = RadioPort(self.node, sysid, sysid, air)
        self.services = CobotServices(self.endpoint, lambda: self.dtn.dtn_time(self._time_usec))
        self.dtn = open_node(self.node, self.radio.mesh, run_dir, int(params["SS_DTN_QUOTA"]) * 1024,
                             int(params["SS_DTN_ROUTING"]), self.services.deliver)
        self.services.agent = self.dtn.agent
        params.on_change(self._dtn_param)
        self.flight_logs = FlightLogs(self.tlog, self._send_flight_log)
        self.params = params
        self.endpoint.telemetry.add_builder(mav.MAVLINK_MSG_ID_SS_DTN_STATUS, self._dtn_status, DTN_STATUS_PERIOD_S)
        self.endpoint.telemetry.add_builder(mav.MAVLINK_MSG_ID_RADIO_STATUS, self._radio_status, RADIO_STATUS_PERIOD_S)
        self.radio_queue_full = 0
        self.bad_steps = 0  # sensor datagrams that were not a step
        self.radio_parser = DatagramParser()
        self.errors = 0
        self.silenced = 0  # frames dropped while the MAVLink signal is failed
        self._datagram = b""
        self._time_usec = 0
        self._next_status = 0
        self._next_truth_log = 0
        self._next_flush = 0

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

    def _to_cobot(self, sysid: int, frame: bytes) -> None:
        self._to_cobots.setdefault(sysid, []).append(frame)

    def _flush(self, silent: bool) -> None:
        """Send the outbox; a Cobot whose signal was already failed sends nothing."""
        if self._to_cobots:
            self._flush_to_cobots(silent)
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

    def _flush_to_cobots(self, silent: bool) -> None:
        for sysid, frames in self._to_cobots.items():
            if silent and self.fsw.injector.mavlink_signal_off:
                self.silenced += len(frames)
                continue
            for frame in frames:
                self._log(frame)
            if not self.radio.send(b"".join(frames), sysid):
                self.radio_queue_full += 1
        self._to_cobots.clear()

    def _log(self, frame: bytes | bytearray) -> None:
        if self.tlog is not None:
            self.tlog.write(self.fsw.now, frame)

    def step(self, datagram: bytes) -> bytes | None:
        """One HIL step: the HIL_ACTUATOR_CONTROLS frame answering it, or None (counted) when the
        datagram is not a step."""
        step = decode_step(datagram)
        if step is None:
            self.bad_steps += 1
            return None
        self._datagram, self._time_usec = datagram, step.time_usec
        controls, armed = self.fsw.step(step)
        return encode_actuators(self.endpoint.codec, step.time_usec, controls, armed, self.fsw.magnets_powered(),
                                self.fsw.heater_duty(), self.fsw.sampler.powered)

    def after_step(self) -> bytes | None:
        """The work of the step that the simulator need not wait for: radio, telemetry, logs.
        Returns the SS_NODE_STATUS frames when a status is due (once per simulated second)."""
        now = self._time_usec
        for delivered in self.radio.poll(now):
            self._on_radio(delivered)
        self.dtn.step(now)
        self.flight_logs.update(self.fsw.bus.vehicle_status.latest.armed)
        self.endpoint.after_step(now)
        if now >= self._next_flush:  # one radio packet per 20 ms, not per step
            self._next_flush = now + RADIO_BATCH_US
            self._flush(self.fsw.injector.mavlink_signal_off)
        if now >= self._next_truth_log:
            self._next_truth_log = now + TRUTH_LOG_PERIOD_US
            self._log_truth()
        if now >= self._next_status:
            self._next_status = now + STATUS_PERIOD_US
            return self._status_frame(now)
        return None

    def close(self) -> None:
        """The Cobot stops: its radio leaves the air, its bundle store and its log are closed."""
        self.radio.close()
        self.dtn.close()
        if self.tlog is not None:
            self.tlog.close()

    def _send_flight_log(self, flight: bytes) -> None:
        if not self.params["SS_DTN_LOGS"]:
            return
        try:
            self.dtn.agent.submit("logs", endpoint(EARTH_NODE, "logs"), flight, self.dtn.dtn_time(self._time_usec),
                                  FLIGHT_LOG_LIFETIME_MS)
        except QuotaFull:
            self.endpoint.statustext(mav.MAV_SEVERITY_WARNING, "Flight log not sent: the DTN store is full")

    def _dtn_param(self, name: str, value: float | int) -> None:
        """SS_DTN_QUOTA takes effect at once (a smaller quota refuses what does not fit; nothing held is dropped)."""
        if name == "SS_DTN_QUOTA":
            self.dtn.agent.store.quota = int(value) * 1024

    def _dtn_status(self):
        return status_message(self.endpoint.codec.mav, self.dtn.agent, self._time_usec)

    def _log_truth(self) -> None:
        truth = step_frames(self._datagram).get(HIL_STATE.id)
        if truth is not None:
            self._log(self._datagram[truth.start:truth.stop])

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
        bus = self.fsw.bus
        state, home, bat = bus.vehicle_state.latest, bus.home.latest, bus.battery.latest
        alt = home.pos[2] - state.pos[2] if state is not None and home is not None else float("nan")
        battery = int(round(bat.remaining * 100)) if bat is not None and bat.remaining >= 0 else -1
        dropped = self.bad_steps + self.radio_parser.dropped + self.errors
        return encode_status(self.endpoint.codec, now, mav.SS_NODE_KIND_COBOT, armed=bus.vehicle_status.latest.armed,
                             custom_mode=self.endpoint.custom_mode(), altitude=alt, battery=battery,
                             dropped=dropped) + self.radio.stats_frames(self.endpoint.codec) + self.endpoint.codec.encode(
                                 status_message(self.endpoint.codec.mav, self.dtn.agent, now))
