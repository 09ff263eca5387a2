"""`gcs report` on a recorded flight: the figures, and a summary with the flight's numbers."""

import struct

import pytest
from recording_kit import MISSION, lockstep_recording
from typer.testing import CliRunner

from gcs.cli import app
from gcs.flight.objectives import flight_summary
from gcs.report.figures import DPI, SIZE_IN
from gcs.report.flight_data import load_flight

FIGURES = ("leaders.png", "followers.png", "trajectories.png", "formation_error.png")


def png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def flight():
    return lockstep_recording()


@pytest.fixture(scope="module")
def report(flight, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    args = ["report", str(flight[0]), "--compare", str(flight[0]), "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return out


def test_the_report_writes_every_figure_at_the_expected_size(report):
    expected = (round(SIZE_IN[0] * DPI), round(SIZE_IN[1] * DPI))
    for name in FIGURES:
        path = report / name
        assert path.stat().st_size > 20_000, name  # drawn, not blank
        assert png_size(path) == expected, name


def test_the_summary_has_the_numbers_of_the_flight_summary(flight, report):
    path, result = flight
    live = flight_summary(MISSION, result, str(path))
    recorded = load_flight(path).summary
    for key in ("settle_time_s", "steady_formation_error_m", "follower_velocity_error_m_s",
                "min_separation_m", "min_beta", "messages", "phases", "saturated_follower_ticks",
                "limited_setpoint_ticks"):  # fmt: skip
        # messages: sent and received counted from the raw frames, the link's and the
        # telemetry's judgement (lost, reordered, duplicated, stale) from the recorded summary
        assert recorded[key] == live[key], key
    text = (report / "summary.md").read_text()
    settle = live["settle_time_s"][str(MISSION.objectives.settle_threshold_m)]
    assert f"{settle:.4g} s" in text
    assert all(f"]({name})" in text for name in FIGURES)
    assert "mission_start" in text


def test_a_cut_recording_still_reports_what_was_read(flight, tmp_path):
    data = flight[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.35)])
    data = load_flight(cut)
    assert data.truncated and "truncated or corrupt after" in data.truncated
    assert 0 < len(data.trace.t_s) < len(flight[1].trace.t_s)
