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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Under pytest-xdist, every test that starts PX4 SIH runs on the same worker, one after
    another: the instances of two such tests would otherwise share PX4's ports and the cores."""
    for item in items:
        if "px4_sih_dir" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("px4-sih"))
