"""The README's test runner: its phases split the suite, and no failure goes unreported."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from tools import run_tests

ROOT = Path(__file__).resolve().parents[2]


def _collected(marker: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-n", "0", "-m", marker,
         "-p", "no:cacheprovider"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    return {line for line in out.splitlines() if "::" in line}


def test_every_px4_sih_test_runs_in_the_wall_clock_phase_and_nothing_runs_twice():
    wall_clock, simulated = _collected("wall_clock"), _collected("not wall_clock")
    assert not wall_clock & simulated
    modules = {n.split("::")[0] for n in wall_clock}
    flown_on_px4 = {f"tests/gcs/autopilot/test_px4_sih_{m}.py" for m in ("distributed", "flight", "geofence",
                                                                       "preflight", "safety")}  # fmt: skip
    assert flown_on_px4 | {"tests/tools/test_conformance.py", "tests/tools/test_netns_flight.py"} <= modules
    assert not any(n.startswith(tuple(flown_on_px4)) for n in simulated)
    assert "tests/gcs/autopilot/test_px4_sih_unit.py" not in modules  # no PX4 started there


@pytest.mark.parametrize(
    ("codes", "status"),
    [((0, 0), 0), ((1, 0), 1), ((0, 2), 2), ((1, 2), 1), ((5, 0), 0), ((0, 5), 0)],
)
def test_both_phases_run_and_the_first_failure_is_the_exit_status(monkeypatch, codes, status):
    calls: list[list[str]] = []

    def fake_run(argv: list[str]) -> SimpleNamespace:
        calls.append(argv)
        return SimpleNamespace(returncode=codes[len(calls) - 1])

    monkeypatch.setattr(run_tests.subprocess, "run", fake_run)
    assert run_tests.run_phases(["-x"]) == status
    assert [c[3:5] for c in calls] == [["-m", "not wall_clock"], ["-m", "wall_clock"]]  # after `-m pytest`
    assert all(c[-1] == "-x" for c in calls)
