"""The Home-base as a MAVLink system: its bays, its power and its lab, the commands that drive
them, the grants it gives the bays' chargers and the status it reports.

Pure of I/O: the node (`fsw.homebase.node`) hands in commands, the chargers' SS_BAY_SENSE and the
time; it sends what comes back. Where the bays are is the lander's own declaration
(SS_HB_BAYS round it at SS_HB_BAY_R, `fsw.core.bay_layout`, from its own position SS_HB_LAT/LON/ALT),
the same declaration the simulator builds them from; a Cobot learns a bay's place from the
SS_BAY_STATUS sent when the bay is assigned.

A bay that is charging, or full with its Cobot still on it, asks the power manager for what its
charger reports it wants (a full battery's charger still carries the Cobot's loads); the grant
goes back to the charger (SS_BAY_CHARGE) at every step. Each command is answered with a
MAV_RESULT; a refusal also with a STATUSTEXT giving the reason, and changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from fsw.core.bay_layout import PLATE_HEIGHT_M, bay_sites
from fsw.core.geo import GeoOrigin
from fsw.core.keys import MAX_BAYS
from fsw.core.mavlink import RESULT_DENIED, RESULT_UNSUPPORTED, Answer, MAVLinkMessage, mav
from fsw.core.params import ParamSpec, ParamStore, fparam, iparam
from fsw.homebase import lab as lab_module
from fsw.homebase import power as power_module
from fsw.homebase.bays import Bays, BayState, Pose
from fsw.homebase.command_args import whole
from fsw.homebase.lab import Lab, LabResult, SampleRecord
from fsw.homebase.power import HomebasePower, PowerSnapshot

BUS_VOLTAGE_V = 28.0  # the lander's bus (Huygens-like), the auxiliary battery's nominal voltage for BATTERY_STATUS
CHARGING_BAYS = frozenset({BayState.CHARGING, BayState.FULL})  # a charger feeding a Cobot
PARAMS: list[ParamSpec] = [
    iparam("SS_HB_BAYS", 4, 1, MAX_BAYS, "", "Home-base: charging bays round the lander (as the simulator's SIM_HB_BAYS)"),
    fparam("SS_HB_BAY_R", 1.6, 1.0, 10.0, "m", "Home-base: the bays' distance from the lander's centre (as SIM_HB_BAY_R)"),
    fparam("SS_HB_LAT", -14.5, -90.0, 90.0, "deg", "Home-base: the lander's latitude (its landing fix)"),
    fparam("SS_HB_LON", -40.0, -180.0, 180.0, "deg", "Home-base: the lander's longitude"),
    fparam("SS_HB_ALT", 0.0, -10000.0, 10000.0, "m", "Home-base: the ground's altitude at the lander"),
]
ALL_PARAMS: list[ParamSpec] = PARAMS + power_module.PARAMS + lab_module.PARAMS


@dataclass
class ChargerReading:
    """A bay charger's last SS_BAY_SENSE."""
    cobot: int = 0
    power: float = 0.0
    wanted: float = 0.0
    current: float = 0.0
    energy: float = 0.0
    full: bool = False


class Station:
    def __init__(self, params: ParamStore, statustext: Callable[[int, str], None]):
        self.p = params
        self.statustext = statustext
        origin = GeoOrigin(params["SS_HB_LAT"], params["SS_HB_LON"], params["SS_HB_ALT"])
        poses = []
        for site in bay_sites(int(params["SS_HB_BAYS"]), params["SS_HB_BAY_R"]):
            lat, lon, alt = origin.to_global(site.north, site.east, PLATE_HEIGHT_M)
            poses.append(Pose(lat, lon, alt, math.degrees(site.bearing) % 360.0))
        self.bays = Bays(poses)
        self.power = HomebasePower(params, self.bays.count)
        self.lab = Lab(params, self.power)
        self.chargers = [ChargerReading() for _ in range(self.bays.count)]
        self.snapshot: PowerSnapshot = self.power.snapshot()
        self._last_usec: int | None = None

    # --- commands ------------------------------------------------------------------------------
    def command(self, command: int, params: tuple[float, ...], source: int, now_usec: int) -> tuple[Answer, int]:
        """A command addressed to the Home-base (`params` are COMMAND_INT's or COMMAND_LONG's
        seven, the site of a handover in degrees and metres); its answer, and the bay a request
        assigned (0 otherwise)."""
        p1, p2, p3, p4, p5, p6, p7 = params
        bay = 0
        if command == mav.MAV_CMD_SS_BAY_REQUEST:
            answer, bay = self.bays.request(p1 if p1 != 0 else source, p2)
        elif command == mav.MAV_CMD_SS_BAY_RELEASE:
            answer = self.bays.release(p1)
        elif command == mav.MAV_CMD_SS_CHARGE:
            answer = self.bays.charge(p1, p2)
            self._ask_charge()
        elif command == mav.MAV_CMD_SS_LAB_RUN:
            answer = self.lab.queue(p1, p2, p3, now_usec * 1e-6)
        elif command == mav.MAV_CMD_SS_SAMPLE_HANDOVER:
            answer = self._handover(source, params, now_usec)
        else:
            answer = Answer(RESULT_UNSUPPORTED, f"Command {command} is not the Home-base's")
        if not answer.ok and answer.result != RESULT_UNSUPPORTED:
            self.statustext(mav.MAV_SEVERITY_WARNING, answer.reason)
        return answer, bay

    def _handover(self, source: int, params: tuple[float, ...], now_usec: int) -> Answer:
        p1, p2, p3, p4, lat, lon, alt = params
        bay = whole(p1) or 0
        if not 1 <= bay <= self.bays.count:
            return Answer(RESULT_DENIED, f"Handover denied: no bay {p1:g}")
        status = self.bays.status(bay)
        if status.cobot != source or status.state not in (BayState.OCCUPIED, *CHARGING_BAYS):
            return Answer(RESULT_DENIED, f"Handover denied: Cobot {source} is not latched in bay {bay}")
        number, ground = whole(p2), whole(p3)  # the lab refuses what stands for no integer
        number = -1 if number is None else number
        ground = -1 if ground is None else ground
        record = SampleRecord(source, number, lat, lon, alt, ground, p4, bay)
        answer = self.lab.receive(record, now_usec * 1e-6)
        if answer.ok:
            self.statustext(mav.MAV_SEVERITY_INFO, f"Lab: sample {record.id} received from bay {bay}")
        return answer

    # --- the chargers --------------------------------------------------------------------------
    def on_bay_sense(self, msg: MAVLinkMessage) -> None:
        """A charger's SS_BAY_SENSE: who is latched, whether the charge ended, what it wants."""
        if not 1 <= msg.bay <= self.bays.count:
            return
        reading = self.chargers[msg.bay - 1]
        reading.cobot, reading.power, reading.wanted = msg.cobot, msg.power, msg.wanted
        reading.current, reading.energy, reading.full = msg.current, msg.energy, bool(msg.full)
        for change in self.bays.sensed(msg.bay, msg.cobot, bool(msg.full)):
            self.statustext(mav.MAV_SEVERITY_INFO, change)
        self._ask_charge()

    def _ask_charge(self) -> None:
        """Each bay feeding a Cobot asks for what its charger wants; the others ask for nothing."""
        for b in self.bays.bays:
            index, reading = b.number - 1, self.chargers[b.number - 1]
            if b.state in CHARGING_BAYS and reading.cobot:
                self.power.request_charge(index, max(reading.wanted, 0.0) if math.isfinite(reading.wanted) else 0.0)
            elif index in self.power.asks:
                self.power.release_charge(index)

    # --- the step ------------------------------------------------------------------------------
    def step(self, now_usec: int) -> list[LabResult]:
        """The power manager over the time since the last step; the lab's results that came of it."""
        last, self._last_usec = self._last_usec, now_usec
        if last is None or now_usec <= last:
            return []
        self.snapshot = self.power.step(last * 1e-6, (now_usec - last) * 1e-6)
        return self.lab.step(self.snapshot.lab_done, now_usec * 1e-6)

    def grants(self) -> list[tuple[int, float]]:
        """(bay, W) the chargers may take now."""
        return [(i + 1, w) for i, w in enumerate(self.snapshot.charging_w)]

    # --- what it reports -----------------------------------------------------------------------
    def battery_status(self, m) -> MAVLinkMessage:
        """The auxiliary battery, as PX4 reports a pack: cells unknown (the total in the first), its
        current at the bus voltage, positive discharging."""
        s = self.snapshot
        current = -s.battery_w / BUS_VOLTAGE_V
        cA = min(max(round(current * 100), -32768), 32767)
        voltages = [round(BUS_VOLTAGE_V * 1000)] + [65535] * 9
        return m.battery_status_encode(
            0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LION, 32767, voltages, -2 if cA == -1 else cA, -1,
            -1, round(s.battery_soc * 100), 0,
            mav.MAV_BATTERY_CHARGE_STATE_CHARGING if s.battery_w > 0.0 else mav.MAV_BATTERY_CHARGE_STATE_OK)

    def homebase_status(self, m, now_usec: int) -> MAVLinkMessage:
        s, lab = self.snapshot, self.lab.status()
        total = self.power.total
        return m.ss_homebase_status_encode(
            now_usec, s.supply_w, s.fixed_w, s.lab_w, sum(s.charging_w), s.battery_w, s.shunted_w, s.battery_wh,
            s.battery_soc, total.imbalance_j(), self.bays.count, self.bays.free_count(), lab.runs_queued,
            lab.runs_running, lab.samples_held)

    def bay_status(self, m, bay: int, now_usec: int) -> MAVLinkMessage:
        status, reading = self.bays.status(bay), self.chargers[bay - 1]
        pose = status.pose
        return m.ss_bay_status_encode(
            now_usec, round(pose.lat * 1e7), round(pose.lon * 1e7), round(pose.alt * 1000),
            self.snapshot.charging_w[bay - 1] if bay - 1 < len(self.snapshot.charging_w) else 0.0,
            reading.power if status.cobot else 0.0, reading.current if status.cobot else 0.0,
            reading.energy if status.cobot else 0.0, round(pose.heading * 100) % 36000, bay, status.state.value,
            status.cobot)

