"""Plots of a run's telemetry logs: one set of PNGs per Cobot (`logs/cobot-K.tlog`), and the
Home-base's power and bays (`logs/homebase.tlog`).

Time is simulation time, the record stamp minus the first stamp of the log. Messages whose
source is the Cobot's system id are its telemetry; HIL_STATE_QUATERNION from the simulator is
ground truth; COMMAND_LONG / COMMAND_INT from anyone else are the commands it received.
matplotlib is imported inside `plot_cobot` only, so the command line starts fast.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import partial
from operator import attrgetter, itemgetter
from pathlib import Path
from typing import Callable

import numpy as np

from fsw.core.geo import GeoOrigin
from fsw.core.keys import SIM_SYSID
from fsw.core.mavlink import PX4_MODE_NAMES, MAVLinkMessage, mav, px4_mode_parts
from fsw.core.rotation import q_to_euler
from fsw.core.tlog import Record

UINT16_UNKNOWN = 65535
TLOG_NAME = re.compile(r"cobot-(\d+)\.tlog")
Sample = tuple[float, MAVLinkMessage]


@dataclass
class CobotLog:
    """One Cobot's log split by source, each message with its simulation time in seconds."""
    sysid: int
    own: dict[int, list[Sample]] = field(default_factory=dict)  # message id -> samples sent by the Cobot
    truth: list[Sample] = field(default_factory=list)
    commands: list[Sample] = field(default_factory=list)

    def sent(self, msg_id: int) -> list[Sample]:
        return self.own.get(msg_id, [])


def find_tlogs(run_dir: Path) -> list[tuple[int, Path]]:
    """(system id, path) of every `logs/cobot-K.tlog` of a run, by system id."""
    found = [(int(m.group(1)), p) for p in (run_dir / "logs").glob("cobot-*.tlog") if (m := TLOG_NAME.fullmatch(p.name))]
    return sorted(found)


def split_log(sysid: int, records: list[Record]) -> CobotLog:
    """Sort a Cobot's log by source: what it sent, ground truth, and commands addressed to it."""
    cobot = CobotLog(sysid)
    if not records:
        return cobot
    t0 = records[0].stamp_usec
    for rec in records:
        sample = ((rec.stamp_usec - t0) * 1e-6, rec.msg)
        src, mid = rec.msg.get_srcSystem(), rec.msg.get_msgId()
        if src == sysid:
            cobot.own.setdefault(mid, []).append(sample)
        elif src == SIM_SYSID and mid == mav.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
            cobot.truth.append(sample)
        elif mid in (mav.MAVLINK_MSG_ID_COMMAND_LONG, mav.MAVLINK_MSG_ID_COMMAND_INT) and rec.msg.target_system in (0, sysid):
            cobot.commands.append(sample)
    return cobot


def plot_cobot(cobot: CobotLog, out_dir: Path) -> list[Path]:
    """Write every figure the log has data for; returns the files written."""
    return _plot_figures(f"cobot-{cobot.sysid}", FIGURES, cobot, out_dir)


def plot_homebase(log: CobotLog, out_dir: Path) -> list[Path]:
    """The Home-base's power and its bays, from its log (its own system's telemetry)."""
    return _plot_figures("homebase", HOMEBASE_FIGURES, log, out_dir)


def _plot_figures(name: str, figures, log: CobotLog, out_dir: Path) -> list[Path]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for figure, draw in figures:
        fig = Figure(figsize=(10, 7), layout="constrained")
        FigureCanvasAgg(fig)
        if draw(fig, log):
            fig.suptitle(f"{name}: {figure}")
            path = out_dir / f"{name}-{figure}.png"
            fig.savefig(path, dpi=80)
            written.append(path)
    return written


# --- series --------------------------------------------------------------------------------------
def _columns(samples: list[Sample], *values: Callable[[MAVLinkMessage], float]) -> list[np.ndarray]:
    """Time and one array per value function, NaN where a sample has no value."""
    rows = [(t, *(f(m) for f in values)) for t, m in samples]
    return list(np.array(rows, dtype=float).reshape(-1, 1 + len(values)).T)


def _known(value: float, unknown: float, scale: float = 1.0) -> float:
    return math.nan if value == unknown else value * scale


def _masked(value: float, type_mask: int, ignore_bit: int) -> float:
    return math.nan if type_mask & ignore_bit else value


def _truth_local(truth: list[Sample]) -> list[np.ndarray]:
    """Ground truth as (t, north, east, up) around its first position: the estimator's local origin
    is the first ground-truth position it received (fsw/cobot/estimator.py)."""
    origin = GeoOrigin(*_global(truth[0][1])) if truth else None
    local = [(t, origin.to_local(*_global(m))) for t, m in truth]
    return _columns(local, itemgetter(0), itemgetter(1), itemgetter(2))


def _global(msg: MAVLinkMessage) -> tuple[float, float, float]:
    """(lat deg, lon deg, alt m) of a HIL_STATE_QUATERNION."""
    return msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3


def _battery_volts(msg: MAVLinkMessage) -> float:
    """BATTERY_STATUS voltage: the sum of its cells."""
    cells = [v for v in msg.voltages if v != UINT16_UNKNOWN]
    return sum(cells) * 1e-3 if cells else math.nan


def _system_volts(msg: MAVLinkMessage) -> float:
    return _known(msg.voltage_battery, UINT16_UNKNOWN, 1e-3)


def _remaining(msg: MAVLinkMessage) -> float:
    """Percent; the same field in BATTERY_STATUS and SYS_STATUS."""
    return _known(msg.battery_remaining, -1)


def _amps(msg: MAVLinkMessage) -> float:
    """Amperes from centiamperes; the same field in BATTERY_STATUS and SYS_STATUS."""
    return _known(msg.current_battery, -1, 0.01)


def _attitude_degrees(msg: MAVLinkMessage, axis: str) -> float:
    return math.degrees(getattr(msg, axis))


def _attitude_target(msg: MAVLinkMessage, axis: int) -> float:
    """Euler angle `axis` (0 roll, 1 pitch, 2 yaw) of ATTITUDE_TARGET's quaternion, in degrees."""
    if msg.type_mask & mav.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
        return math.nan
    return math.degrees(q_to_euler(tuple(msg.q))[axis])


def mode_name(custom_mode: int) -> str:
    """PX4's name of a custom_mode word; main.sub for a mode this flight software does not know."""
    parts = px4_mode_parts(custom_mode)
    return PX4_MODE_NAMES.get(parts, f"{parts[0]}.{parts[1]}")


def command_name(command: int) -> str:
    entry = mav.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry else str(command)


# --- figures -------------------------------------------------------------------------------------
def _line(ax, t: np.ndarray, y: np.ndarray, label: str, **style) -> None:
    if len(t):
        ax.plot(t, y, label=label, **style)


def _finish(ax, ylabel: str, xlabel: str = "simulation time (s)") -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))  # one entry per label, however many marks carry it
    if unique:
        ax.legend(unique.values(), unique.keys(), loc="best", fontsize="small")


def _draw_trajectory(fig, cobot: CobotLog) -> bool:
    t, x, y, z = _columns(cobot.sent(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
                          lambda m: m.x, lambda m: m.y, lambda m: m.z)
    tt, tn, te, tu = _truth_local(cobot.truth)
    ts, sx, sy, sz = _columns(cobot.sent(mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED),
                              lambda m: _masked(m.x, m.type_mask, mav.POSITION_TARGET_TYPEMASK_X_IGNORE),
                              lambda m: _masked(m.y, m.type_mask, mav.POSITION_TARGET_TYPEMASK_Y_IGNORE),
                              lambda m: _masked(m.z, m.type_mask, mav.POSITION_TARGET_TYPEMASK_Z_IGNORE))
    if not (len(t) or len(tt) or len(ts)):
        return False
    top, alt = fig.subplots(1, 2, width_ratios=(1, 1.4))
    _line(top, te, tn, "ground truth", color="0.6", lw=3)
    _line(top, y, x, "LOCAL_POSITION_NED", marker=".")
    _line(top, sy, sx, "setpoint", ls="--")
    top.set_aspect("equal", adjustable="datalim")
    _finish(top, "north (m)", "east (m)")
    _line(alt, tt, tu, "ground truth", color="0.6", lw=3)
    _line(alt, t, -z, "LOCAL_POSITION_NED", marker=".")
    _line(alt, ts, -sz, "setpoint", ls="--")
    _finish(alt, "altitude above origin (m)")
    return True


def _draw_attitude(fig, cobot: CobotLog) -> bool:
    estimate = tuple(partial(_attitude_degrees, axis=name) for name in ("roll", "pitch", "yaw"))
    target = tuple(partial(_attitude_target, axis=i) for i in range(3))
    return _draw_stack(fig, ("roll (deg)", "pitch (deg)", "yaw (deg)"), (
        ("ATTITUDE", cobot.sent(mav.MAVLINK_MSG_ID_ATTITUDE), estimate, {}),
        ("ATTITUDE_TARGET", cobot.sent(mav.MAVLINK_MSG_ID_ATTITUDE_TARGET), target, {"ls": "--"}),
    ))


def _draw_battery(fig, cobot: CobotLog) -> bool:
    return _draw_stack(fig, ("voltage (V)", "remaining (%)", "current (A)"), (
        ("BATTERY_STATUS", cobot.sent(mav.MAVLINK_MSG_ID_BATTERY_STATUS), (_battery_volts, _remaining, _amps), {"marker": "."}),
        ("SYS_STATUS", cobot.sent(mav.MAVLINK_MSG_ID_SYS_STATUS), (_system_volts, _remaining, _amps), {"ls": "--"}),
    ))


def _draw_thermal(fig, cobot: CobotLog) -> bool:
    status = cobot.sent(mav.MAVLINK_MSG_ID_SS_THERMAL_STATUS)
    return _draw_stack(fig, ("temperature (C)", "heater duty (%)"), (
        ("electronics", status, (attrgetter("electronics_temp"), lambda m: m.heater_duty * 100), {}),
        ("battery", status, (attrgetter("battery_temp"), lambda m: math.nan), {"ls": "--"}),
    ))


def _draw_homebase_power(fig, log: CobotLog) -> bool:
    """Where the MSRG's power went (the battery's flow positive into it), and the battery's energy."""
    status = log.sent(mav.MAVLINK_MSG_ID_SS_HOMEBASE_STATUS)
    if not status:
        return False
    flows = ("supply", "loads", "lab", "charging", "battery", "shunt")
    t, energy, *columns = _columns(status, attrgetter("battery_energy"), *(attrgetter(name) for name in flows))
    power, battery = fig.subplots(2, 1, sharex=True)
    for name, y in zip(flows, columns):
        _line(power, t, y, name)
    _line(battery, t, energy, "auxiliary battery")
    _finish(power, "power (W)")
    _finish(battery, "energy (Wh)")
    power.label_outer()
    return True


def _draw_bays(fig, log: CobotLog) -> bool:
    status = log.sent(mav.MAVLINK_MSG_ID_SS_BAY_STATUS)
    bays = sorted({m.bay for _, m in status})
    return _draw_stack(fig, ("charger power (W)", "current (A)", "state"), tuple(
        (f"bay {bay}", [(t, m) for t, m in status if m.bay == bay], (attrgetter("power"), attrgetter("current"),
                                                                     attrgetter("state")), {})
        for bay in bays))


def _draw_stack(fig, ylabels: tuple[str, ...], sources: tuple[tuple[str, list[Sample], tuple, dict], ...]) -> bool:
    """Panels stacked on one time axis, one per ylabel; a source (label, samples, one value function
    per panel, line style) draws one line in each. False when no source has samples."""
    if not any(samples for _, samples, _, _ in sources):
        return False
    axes = fig.subplots(len(ylabels), 1, sharex=True)
    for label, samples, values, style in sources:
        t, *columns = _columns(samples, *values)
        for ax, y in zip(axes, columns):
            _line(ax, t, y, label, **style)
    for ax, ylabel in zip(axes, ylabels):
        _finish(ax, ylabel)
        ax.label_outer()  # one time axis, at the bottom
    return True


def _draw_modes(fig, cobot: CobotLog) -> bool:
    beats = cobot.sent(mav.MAVLINK_MSG_ID_HEARTBEAT)
    if not beats:
        return False
    ax = fig.subplots()
    names = [mode_name(m.custom_mode) for _, m in beats]
    levels = sorted(set(names), key=_mode_rank)
    ax.step([t for t, _ in beats], [levels.index(n) for n in names], where="post", label="mode (HEARTBEAT)")
    ax.set_yticks(range(len(levels)), levels)
    _mark_arming(ax, beats)
    _mark_commands(ax, cobot.commands)
    _finish(ax, "PX4 mode")
    return True


def _mode_rank(name: str) -> tuple[int, str]:
    """Known modes in PX4's order, unknown ones after them."""
    known = list(PX4_MODE_NAMES.values())
    return (known.index(name), "") if name in known else (len(known), name)


def _mark_arming(ax, beats: list[Sample]) -> None:
    """A green line where the Cobot armed, a red one where it disarmed (HEARTBEAT base_mode)."""
    was_armed = None
    for t, m in beats:
        armed = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        if was_armed is not None and armed != was_armed:
            ax.axvline(t, color="tab:green" if armed else "tab:red", lw=2,
                       label="armed" if armed else "disarmed")
        was_armed = armed


def _mark_commands(ax, commands: list[Sample]) -> None:
    """A dotted line with the command's name at every command the Cobot received."""
    for t, m in commands:
        ax.axvline(t, color="0.5", ls=":", lw=1)
        ax.text(t, 1.0, command_name(m.command), transform=ax.get_xaxis_transform(), rotation=90,
                va="top", ha="right", fontsize="x-small", color="0.3")


FIGURES: tuple[tuple[str, Callable[[object, CobotLog], bool]], ...] = (
    ("trajectory", _draw_trajectory),
    ("attitude", _draw_attitude),
    ("battery", _draw_battery),
    ("modes", _draw_modes),
    ("thermal", _draw_thermal),
)
HOMEBASE_FIGURES: tuple[tuple[str, Callable[[object, CobotLog], bool]], ...] = (
    ("power", _draw_homebase_power),
    ("bays", _draw_bays),
)
