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
