"""A Cobot's flight logs to Earth: the telemetry log of each flight, from arming to disarming,
goes as one bundle to dtn://earth/logs once the Cobot disarms (SS_DTN_LOGS), in the .tlog
format QGroundControl, MAVProxy and pymavlink read. The store keeps it until a contact takes it;
a large one crosses the radio in fragments.
"""

from __future__ import annotations

from typing import Callable

from fsw.core.tlog import TlogWriter


class FlightLogs:
    def __init__(self, tlog: TlogWriter | None, send: Callable[[bytes], None]):
        self.tlog = tlog
        self.send = send
        self._armed = False
        self._start = 0

    def update(self, armed: bool) -> None:
        """At each arming mark where the flight's records begin; at each disarming send them."""
        if self.tlog is None or armed == self._armed:
            return
        self._armed = armed
        if armed:
            self._start = self.tlog.size
        else:
            flight = self.tlog.since(self._start)
            if flight:
                self.send(flight)
