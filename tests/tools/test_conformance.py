"""The conformance harness's quick script against the mock and PX4 SIH: the rows the mock is
tuned to stay inside their tolerance (docs/px4-conformance.md has the whole table)."""

from __future__ import annotations

import asyncio

import pytest

from tools.conformance.rows import rows
from tools.conformance.session import run

pytestmark = pytest.mark.timeout(300)
# Not held here: pre-arm after boot. PX4 SIH's own boot work takes longer on a loaded machine
# (4.32 s quiet, 6.37 s beside a test suite's lockstep workers, 2026-12-17); the mock's 4.3 s is
# the quiet figure, compared in the full table (docs/px4-conformance.md).
HELD = (
    "GPS_GLOBAL_ORIGIN on request",
    "SET_MESSAGE_INTERVAL HEARTBEAT 10 Hz",
    "modes after NAV_TAKEOFF",
    "10° roll step: to 10 %, s",
    "10° roll step: rise 10-90 %, s",
    "hover thrust that held altitude",
    "last setpoint to the failsafe STATUSTEXT, s",
    "mode after offboard loss",
    "LOCAL_POSITION_NED rate, Hz",
    "ATTITUDE rate, Hz",
    "SYS_STATUS rate, Hz",
    "HIGHRES_IMU rate, Hz",
    "velocity across: distance flown on toward the point, m",
)


async def _both(px4_sih_dir, work_dir):
    # Both fly the script in real time and mostly wait: side by side, the test takes one's time.
    return await asyncio.gather(
        run("mock", quick=True), run("px4-sih", quick=True, px4_sih_dir=px4_sih_dir, work_dir=work_dir)
    )


def test_the_mock_behaves_as_px4_sih_where_it_was_tuned_to(px4_sih_dir, tmp_path):
    mock, px4 = asyncio.run(_both(px4_sih_dir, tmp_path))
    table = {r.label: r for r in rows(mock, px4)}
    out = [f"{k}: mock {table[k].mock}, PX4 {table[k].px4}" for k in HELD if not table[k].ok]
    assert not out, "; ".join(out)
