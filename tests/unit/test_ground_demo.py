"""`shapeshifter demo`'s pure parts: the survey plan, the timeline's wording, the summary and the
verdict, fed with MAVSDK's own telemetry objects; no swarm, no MAVSDK connection."""

import math
import socket
import sys
from pathlib import Path

import pytest
from mavsdk.asyncio.plugins.mission import MissionItem, MissionProgress
from mavsdk.asyncio.plugins.telemetry import (Battery, FlightMode, LandedState, Position, StatusText,
                                              StatusTextType)

from fsw.cli import build_parser
from fsw.core.geo import GeoOrigin
from ground.demo import (MILESTONES, Narrator, Summary, busy_udp_ports, launch_argv, path_length, report,
                      summary_lines, survey_plan, swarm_ports, timeline_line)

HOME = GeoOrigin(-14.5, -40.0, 0.0)
RUN_DIR = Path("runs/x")


def _local(item: MissionItem) -> tuple[float, float, float]:
    return HOME.to_local(item.latitude_deg, item.longitude_deg, item.relative_altitude_m)


def test_survey_plan_is_a_circle_at_altitude_that_slows_once_and_lands():
    items = survey_plan(HOME.lat_deg, HOME.lon_deg).mission_items
    assert len(items) == 5
    for item in items:
        north, east, up = _local(item)
        assert math.hypot(north, east) == pytest.approx(5.0, abs=1e-3)
        assert up == 3.0 and not item.is_fly_through
    assert _local(items[0])[0] == pytest.approx(5.0, abs=1e-3)  # the first stop is due north
    assert [not math.isnan(i.speed_m_s) for i in items] == [False, False, True, False, False]
    assert items[2].speed_m_s == 1.2
    actions = [i.vehicle_action for i in items]
    assert actions == [MissionItem.VehicleAction.NONE] * 4 + [MissionItem.VehicleAction.LAND]


def test_survey_plan_with_six_points_is_the_hexagon_of_the_mission_test():
    items = survey_plan(HOME.lat_deg, HOME.lon_deg, points=6).mission_items
    north, east, _ = _local(items[1])
    assert (north, east) == (pytest.approx(5 * math.cos(math.pi / 3), abs=1e-3), pytest.approx(5 * math.sin(math.pi / 3), abs=1e-3))
    assert items[5].vehicle_action == MissionItem.VehicleAction.LAND


def test_timeline_line_stamps_sim_and_wall_time():
    assert timeline_line(12.34, 5.0, "armed") == "[sim    12.3 s | wall    5.0 s] armed"
    assert timeline_line(None, 0.0, "launching") == "[sim       - s | wall    0.0 s] launching"


def test_path_length_sums_segments():
    assert path_length([(0, 0, 0), (3, 4, 0), (3, 4, 2)]) == pytest.approx(7.0)
    assert path_length([(1, 1, 1)]) == 0.0


def _position(north: float, east: float, up: float) -> Position:
    lat, lon, _ = HOME.to_global(north, east, 0.0)
    return Position(latitude_deg=lat, longitude_deg=lon, absolute_altitude_m=up, relative_altitude_m=up)


def _fly(n: Narrator) -> list[str | None]:
    """The lines of a short flight: up 3 m, 4 m east, down, disarm; altitude lines 5 s apart."""
    return [n.mode(0.0, FlightMode.HOLD), n.battery(0.0, Battery(remaining_percent=100.0)),
            n.landed(0.0, LandedState.ON_GROUND), n.armed(0.0, False), n.position(0.5, _position(0, 0, 0)),
            n.armed(1.0, True), n.mode(1.0, FlightMode.MISSION), n.position(1.5, _position(0, 0, 0)),
            n.landed(2.0, LandedState.IN_AIR),
            n.position(2.0, _position(0, 0, 3)), n.progress(5.0, MissionProgress(1, 2)),
            n.position(5.5, _position(0, 4, 3)), n.progress(6.0, MissionProgress(1, 2)),
            n.position(8.0, _position(0, 4, 0)), n.progress(8.0, MissionProgress(2, 2)),
            n.landed(9.0, LandedState.ON_GROUND), n.battery(9.0, Battery(remaining_percent=98.5)),
            n.status(10.0, StatusText(StatusTextType.INFO, "Disarmed (auto, landed)")), n.armed(11.0, False)]


def test_narrator_tells_the_flight_once_per_change():
    n = Narrator(items_total=2)
    lines = [line for line in _fly(n) if line]
    assert lines == ["flight mode HOLD", "armed", "flight mode HOLD -> MISSION", "in the air", "altitude 3.0 m",
                     "mission item 1/2 reached", "altitude 0.0 m", "mission item 2/2 reached", "on the ground",
                     "Cobot 1 says (info): Disarmed (auto, landed)", "disarmed"]
    assert n.flight_over


def test_narrator_summary_and_milestones():
    n = Narrator(items_total=2)
    _fly(n)
    for milestone in MILESTONES[:3] + ("mission started",):
        n.mark(milestone)
    assert n.missing() == []
    s = n.summary()
    assert (s.items_reached, s.items_total) == (2, 2)
    assert s.flight_time_s == pytest.approx(7.0)  # in the air at 2 s, on the ground at 9 s
    assert s.distance_m == pytest.approx(3 + 4 + 3, abs=1e-3)  # the track while armed
    assert s.battery_used_pct == pytest.approx(1.5)


def test_narrator_before_takeoff_has_no_flight_time():
    n = Narrator(items_total=5)
    n.armed(1.0, True)
    assert n.summary() == Summary(0, 5, None, 0.0, None)
    assert n.missing()[0] == "swarm in lockstep" and not n.flight_over


def test_narrator_still_flying_counts_flight_time_to_the_last_position():
    n = Narrator(items_total=5)
    n.landed(2.0, LandedState.TAKING_OFF)
    n.position(20.0, _position(0, 0, 3))
    assert n.summary().flight_time_s == pytest.approx(18.0)
    assert "landed" in n.missing()


def test_summary_lines_say_where_the_log_is_and_how_to_plot():
    lines = summary_lines(Summary(5, 5, 42.04, 43.51, 1.0), RUN_DIR)
    text = "\n".join(lines)
    assert "5/5" in text and "42.0 s of simulation time" in text and "43.5 m" in text and "1.0 %" in text
    assert str(RUN_DIR / "logs" / "cobot-1.tlog") in text
    assert lines[-1].endswith(f"shapeshifter plot {RUN_DIR}")
    assert "no takeoff" in "\n".join(summary_lines(Summary(0, 5, None, 0.0, None), RUN_DIR))


def _complete() -> Narrator:
    n = Narrator(items_total=5)
    for milestone in MILESTONES:
        n.mark(milestone)
    return n


def test_report_exit_status(capsys):
    assert report(_complete(), RUN_DIR, None) == 0
    assert "Demo complete" in capsys.readouterr().out
    partial = Narrator(items_total=5)
    partial.mark("swarm in lockstep")
    assert report(partial, RUN_DIR, "timed out after 300 s") == 1
    err = capsys.readouterr().err
    assert "timed out after 300 s; did not happen: Cobot 1 ready to arm" in err and "disarmed" in err
    assert report(partial, RUN_DIR, "interrupted") == 130


def test_report_of_a_swarm_that_never_started_points_at_its_output(capsys):
    assert report(Narrator(items_total=5), RUN_DIR, "the swarm failed: the launcher exited with status 1") == 1
    captured = capsys.readouterr()
    assert captured.out == ""  # no summary of a flight that did not happen
    assert str(RUN_DIR / "logs" / "launcher.out") in captured.err


def test_launch_argv_is_shapeshifter_launch_without_the_table():
    args = build_parser().parse_args(["demo", "--cobots", "2", "--speed", "0"])
    argv = launch_argv(args, RUN_DIR)
    assert argv[:4] == [sys.executable, "-m", "fsw.cli", "launch"]
    assert build_parser().parse_args(argv[3:]).command == "launch"  # every option is one launch takes
    assert argv[argv.index("--cobots") + 1] == "2" and argv[argv.index("--speed") + 1] == "0.0"
    assert "--no-table" in argv and argv[argv.index("--run-dir") + 1] == str(RUN_DIR)


def test_demo_arguments():
    args = build_parser().parse_args(["demo"])
    assert (args.cobots, args.speed, args.timeout, args.run_dir) == (3, 3.0, 300.0, None)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["demo", "--cobots", "7"])


def test_swarm_ports_are_the_demo_s_and_the_gateway_s():
    assert swarm_ports(3) == [14540, 18570, 14580, 14581, 14582]


def test_busy_udp_ports_finds_a_held_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as held:
        held.bind(("0.0.0.0", 0))
        port = held.getsockname()[1]
        assert busy_udp_ports([port]) == [port]
    assert busy_udp_ports([port]) == []
