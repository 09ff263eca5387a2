"""Fixtures every test folder may use: a PX4 SIH build, or a clear skip (a failure in CI)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gcs.autopilot.px4_sih import Px4SihError, find_px4_sih


@pytest.fixture(scope="session")
def px4_sih_dir() -> Path:
    """The PX4 SIH build ($PX4_SIH_DIR, else ../shared/px4-sih). Without one the test is
    skipped with the reason, except under CI=true, where a missing build is a failure."""
    try:
        return find_px4_sih()
    except Px4SihError as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and {exc}")
        pytest.skip(str(exc))


WALL_CLOCK_GROUP = "wall-clock"
WALL_CLOCK_NICE = -10  # where permitted (CI runs as root): the group's flights run ahead


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "wall_clock: flies on the wall clock with many processes (run one at a time, alone: "
        "python -m tools.run_tests); every test that starts PX4 SIH carries it too",
    )


@pytest.hookimpl(tryfirst=True)  # before `-m` selects: `-m wall_clock` must see PX4's tests
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every test that starts PX4 SIH is a wall-clock test. Under pytest-xdist the wall-clock
    tests run on the same worker, one after another: PX4's instances of two such tests would
    share its ports, and two such flights the cores, each starving the other's real-time loop
    (a PX4 SIH flight beside the namespaced distributed one lost all its links). The README's
    runner (tools/run_tests.py) runs them after every other test, alone.

    Every other test runs on one worker with the rest of its module: a module's fixtures (whole
    flights, most of them) are then flown once, not once per worker that ran one of its tests
    (the ideal-model reproduction's two flights were flown five times, 70 s each, 2026-12-17)."""
    for item in items:
        if "px4_sih_dir" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.wall_clock)
        if item.get_closest_marker("wall_clock"):
            item.add_marker(pytest.mark.xdist_group(WALL_CLOCK_GROUP))
        elif item.get_closest_marker("xdist_group") is None:  # a group of its own stays
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))


@pytest.fixture(autouse=True)
def _wall_clock_runs_ahead(request: pytest.FixtureRequest):  # type: ignore[no-untyped-def]
    """A wall-clock group test, and every process it starts (they inherit it), runs at a higher
    priority than the lockstep tests of the other worker: beside a lockstep flight at the same
    priority, real-time PX4 flights missed their objectives (0.328 m steady error against 0.3 m)
    and the conformance test a dead-time tolerance by 10 ms. A lockstep test only takes longer
    for it. Without the permission (not root), tests run as before."""
    group = request.node.get_closest_marker("xdist_group")
    if group is None or WALL_CLOCK_GROUP not in group.args:
        yield
        return
    before = os.getpriority(os.PRIO_PROCESS, 0)
    try:
        os.setpriority(os.PRIO_PROCESS, 0, WALL_CLOCK_NICE)
    except PermissionError:
        yield
        return
    try:
        yield
    finally:
        os.setpriority(os.PRIO_PROCESS, 0, before)
