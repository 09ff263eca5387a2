"""`gcs fly --link-*`: the built-in mock fleet's links impaired both ways, in lockstep; a flight
replays exactly for its seed, and the impairment is recorded; bad values are one line, exit 2."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import gcs.flight.session
from gcs.cli import app
from gcs.flight.free_ports import free_port_run
from gcs.record.reader import read_metadata

LINK = [
    "--link-loss", "0.03", "--link-burst-len", "2", "--link-latency-ms", "10",
    "--link-jitter-ms", "10", "--link-duplicate", "0.02", "--link-reorder", "0.02",
]  # fmt: skip
WALL_CLOCK_KEYS = ("wall_time_s", "real_time_factor", "log")


def _fly(tmp_path: Path, name: str, seed: int) -> tuple[dict, dict[str, str]]:
    summary, record = tmp_path / f"{name}.json", tmp_path / f"{name}.mcap"
    args = [
        "fly", "--mission", "triangle", "--duration", "3", "--seed", str(seed), "--no-qgc-link",
        "--base-port", str(free_port_run(11)), "--fleet-base-port", str(free_port_run(11)),
        "--record", str(record), "--summary-json", str(summary), *LINK,
    ]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code in (0, 1), result.output  # 1: a 3 s mission misses its objectives
    flown = json.loads(summary.read_text())
    for key in WALL_CLOCK_KEYS:
        flown.pop(key)
    return flown, read_metadata(record)["flight"]


@pytest.mark.timeout(180)
def test_an_impaired_lockstep_flight_replays_exactly_for_its_seed(tmp_path: Path) -> None:
    first, metadata = _fly(tmp_path, "first", 3)
    second, _ = _fly(tmp_path, "second", 3)
    assert set(first["phases"].values()) == {"done"}  # it flew, took off and landed
    assert first["sim_time_s"] == 3.0
    assert first == second
    other, _ = _fly(tmp_path, "other", 4)
    assert other != first  # the seed drives the impairments
    assert metadata["link_impairment"] == (
        "both: loss_prob=0.03, latency_ms=10.0, jitter_ms=10.0, duplicate_prob=0.02,"
        " burst_len=2.0, reorder_prob=0.02"
    )
    assert metadata["seed"] == "3"


def _one_error_line(args: list[str], monkeypatch: pytest.MonkeyPatch) -> str:
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the flight started despite bad input")

    monkeypatch.setattr(gcs.flight.session, "run_fly", refuse)
    result = CliRunner().invoke(app, ["fly", *args], terminal_width=60)
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    return lines[0]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--link-loss", "1"], "error: --link-loss: expected a probability in [0, 1), got 1.0"),
        (["--link-loss", "-0.1"], "error: --link-loss: expected a probability in [0, 1), got -0.1"),
        (["--link-latency-ms", "-5"], "error: --link-latency-ms: expected a finite delay ≥ 0 ms, got -5.0"),
        (["--link-burst-len", "0.5"], "error: --link-burst-len: expected a mean burst length ≥ 1, got 0.5"),
        (["--link-duplicate", "2"], "error: --link-duplicate: expected a probability in [0, 1], got 2.0"),
        (["--link-loss", "0.1", "--link-direction", "sideways"],
         "error: --link-direction: expected both, down or up, got 'sideways'"),
    ],
)  # fmt: skip
def test_bad_link_values_are_one_line_and_exit_2(
    args: list[str], expected: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert _one_error_line(args, monkeypatch) == expected


@pytest.mark.parametrize(
    "vehicles",
    [["--autopilot", "px4-sih", "--clock", "realtime"], ["--connect", "udpin://127.0.0.1:14540"]],
)
@pytest.mark.parametrize("option", [["--link-latency-ms", "20"], ["--link-direction", "up"]])
def test_link_options_are_the_mock_fleets_only(
    vehicles: list[str], option: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    line = _one_error_line([*vehicles, *option], monkeypatch)
    assert line == (
        "error: --link-* impair the built-in mock fleet's links: not with --connect or --autopilot px4-sih"
    )
