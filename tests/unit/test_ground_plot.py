"""`shapeshifter plot RUN_DIR`: PNGs from a synthetic flight log built of real encoded frames."""

import math

import pytest

from fsw.cli import main
from fsw.core.mavlink import Codec, mav, px4_custom_mode
from fsw.core.rotation import q_from_euler
from fsw.core.tlog import TlogWriter, read_tlog
from ground.plot import command_name, mode_name, split_log

SYSID = 3
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EPOCH_USEC = 1_760_000_000_000_000
ORIGIN = (-14.5, -40.0, 10.0)  # lat, lon (deg), alt (m)
LOITER, TAKEOFF, LAND = px4_custom_mode(4, 3), px4_custom_mode(4, 2), px4_custom_mode(4, 6)


def _mode_at(t: float) -> tuple[int, bool]:
    """The flight of the synthetic log: armed at 3 s, takeoff, hold, land, disarmed at 19 s."""
    mode = LOITER if t < 4 or 10 <= t < 15 else TAKEOFF if t < 10 else LAND
    return mode, 3 <= t < 19


def _altitude(t: float) -> float:
    return max(0.0, min(2.5, (t - 4) * 0.5)) if t < 15 else max(0.0, 2.5 - (t - 15) * 0.7)


def _cobot_frames(c: Codec, t: float, k: int) -> list[bytes]:
    """The Cobot's telemetry at step k (10 Hz) of sim time t."""
    m = c.mav
    ms = int(t * 1000)
    alt = _altitude(t)
    frames = [c.encode(m.attitude_encode(ms, 0.05 * math.sin(t), 0.03 * math.cos(t), 0.1 * t, 0, 0, 0)),
              c.encode(m.local_position_ned_encode(ms, 0.1 * t, 0.05 * t, -alt, 0, 0, 0))]
    if k % 10 == 0:
        mode, armed = _mode_at(t)
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        q = q_from_euler(0.0, 0.0, 0.1 * t)
        frames += [
            c.encode(m.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base, mode, mav.MAV_STATE_ACTIVE)),
            c.encode(m.sys_status_encode(0, 0, 0, 0, int(12400 - 20 * t), 150, int(100 - t), 0, 0, 0, 0, 0, 0)),
            c.encode(m.battery_status_encode(0, 0, 0, 0, [int(4130 - 7 * t)] * 3 + [65535] * 7, 150, int(t * 4), -1, int(100 - t))),
            c.encode(m.position_target_local_ned_encode(ms, mav.MAV_FRAME_LOCAL_NED, 0, 0.1 * t, 0.05 * t, -2.5, 0, 0, 0, 0, 0, 0, 0, 0)),
            c.encode(m.attitude_target_encode(ms, 0, q, 0, 0, 0, 0.5)),
        ]
    return frames


def _truth_frame(sim: Codec, t: float) -> bytes:
    lat = ORIGIN[0] + math.degrees(0.1 * t / 2_574_700.0)
    return sim.encode(sim.mav.hil_state_quaternion_encode(
        int(t * 1e6), (1.0, 0.0, 0.0, 0.0), 0, 0, 0, int(lat * 1e7), int(ORIGIN[1] * 1e7),
        int((ORIGIN[2] + _altitude(t)) * 1000), 0, 0, 0, 0, 0, 0, 0, 0))


def _command_frame(gcs: Codec, target: int, command: int) -> bytes:
    return gcs.encode(gcs.mav.command_long_encode(target, 1, command, 0, 1, 0, 0, 0, 0, 0, 0))


COMMANDS = {30: mav.MAV_CMD_COMPONENT_ARM_DISARM, 40: mav.MAV_CMD_NAV_TAKEOFF, 150: mav.MAV_CMD_NAV_LAND}


def _write_flight(path, seconds: float = 20.0) -> None:
    cobot, sim, gcs = Codec(SYSID, 1), Codec(251, 0), Codec(255, 190)
    writer = TlogWriter(path, EPOCH_USEC)
    for k in range(int(seconds * 10)):
        t = k / 10
        usec = k * 100_000
        writer.write(usec, _truth_frame(sim, t))
        if k in COMMANDS:
            writer.write(usec, _command_frame(gcs, SYSID, COMMANDS[k]))
            writer.write(usec, _command_frame(gcs, 7, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH))  # for another system
        for frame in _cobot_frames(cobot, t, k):
            writer.write(usec, frame)
    writer.close()


@pytest.fixture(scope="module")
def flight_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("flight") / f"cobot-{SYSID}.tlog"
    _write_flight(path)
    return path


def _run_dir(tmp_path, tlog_bytes: bytes, sysid: int = SYSID):
    (tmp_path / "logs").mkdir(parents=True)
    (tmp_path / "logs" / f"cobot-{sysid}.tlog").write_bytes(tlog_bytes)
    (tmp_path / "logs" / f"cobot-{sysid}.out").write_text("not a telemetry log")
    return tmp_path


def _assert_png(path) -> None:
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    assert len(data) > 10_000  # axes, lines and labels, not an empty canvas


def test_split_log_separates_telemetry_truth_and_commands_on_sim_time(flight_log):
    cobot = split_log(SYSID, read_tlog(flight_log).records)
    beats = cobot.own[mav.MAVLINK_MSG_ID_HEARTBEAT]
    assert beats[0][0] == 0.0 and beats[-1][0] == pytest.approx(19.0)
    assert len(cobot.truth) == 200 and all(m.get_srcSystem() == 251 for _, m in cobot.truth)
    assert [(t, m.command) for t, m in cobot.commands] == [
        (pytest.approx(k / 10), command) for k, command in COMMANDS.items()]


def test_mode_and_command_names():
    assert mode_name(LOITER) == "AUTO.LOITER"
    assert mode_name(px4_custom_mode(2)) == "ALTCTL"
    assert mode_name(px4_custom_mode(9, 1)) == "9.1"
    assert command_name(mav.MAV_CMD_NAV_TAKEOFF) == "NAV_TAKEOFF"
    assert command_name(65000) == "65000"


def test_plot_writes_every_figure_of_a_flight(tmp_path, flight_log, capsys):
    run_dir = _run_dir(tmp_path, flight_log.read_bytes())
    assert main(["plot", str(run_dir)]) == 0
    names = [f"cobot-{SYSID}-{kind}.png" for kind in ("trajectory", "attitude", "battery", "modes")]
    for name in names:
        _assert_png(run_dir / "plots" / name)
    assert capsys.readouterr().out.split() == [str(run_dir / "plots" / n) for n in names]


def test_plot_tolerates_a_truncated_log_and_writes_where_told(tmp_path, capsys):
    log = tmp_path / "flight.tlog"
    cobot = Codec(SYSID, 1)
    writer = TlogWriter(log, EPOCH_USEC)
    for k in range(5):
        writer.write(k * 1_000_000, cobot.encode(cobot.mav.heartbeat_encode(2, 12, 0, LOITER if k < 3 else LAND, 3)))
    writer.close()
    run_dir = _run_dir(tmp_path / "run", log.read_bytes()[:-5])
    assert main(["plot", str(run_dir), "--out", str(tmp_path / "out")]) == 0
    _assert_png(tmp_path / "out" / f"cobot-{SYSID}-modes.png")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [f"cobot-{SYSID}-modes.png"]
    assert "cut short" in capsys.readouterr().err


def test_a_missing_run_folder_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["plot", str(tmp_path / "nowhere")])
    assert exit_info.value.code == 2
    assert "no such folder" in capsys.readouterr().err


@pytest.mark.parametrize("logs, message", [
    ({}, "no telemetry logs"),
    ({"cobot-2.tlog": b"\x00" * 8 + b"garbage!"}, "not a MAVLink telemetry log"),
    ({"cobot-2.tlog": b""}, "no telemetry from system 2"),
])
def test_a_run_without_usable_logs_fails_with_a_message(tmp_path, capsys, logs, message):
    (tmp_path / "logs").mkdir()
    for name, data in logs.items():
        (tmp_path / "logs" / name).write_bytes(data)
    assert main(["plot", str(tmp_path)]) == 1
    captured = capsys.readouterr()
    assert message in captured.err and "Traceback" not in captured.err
    assert captured.out == ""
