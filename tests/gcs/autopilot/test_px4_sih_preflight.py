"""The pre-flight gate on real PX4 (every check is failed on the mock in lockstep,
tests/gcs/flight/test_preflight_gate.py): two PX4 SIH instances (l0, l1), l1 set at boot to fail
one check: its battery simulator off (SIM_BAT_ENABLE 0), so it reports no charge at all; or its
arming CPU limit at 1 % (COM_CPU_MAX), so PX4's own pre-arm checks fail. The gate names l1 and
the check, once, and nobody arms; l0's checks pass on PX4 as in every PX4 flight.

Not here: a failing position estimate. Without its GPS simulator (SENS_EN_GPSSIM 0) PX4 sets no
EKF origin, so l1 never leaves CONFIGURE (it fails there after 20 s and nobody arms, but the
gate is not reached; 2026-12-17)."""

from __future__ import annotations

import asyncio
import dataclasses

import pytest
from px4_flight_kit import generated_mission

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly

pytestmark = pytest.mark.timeout(180)

GATE_S = 15.0  # [safety] preflight_timeout_s: PX4's own checks pass 4-6 s after boot


@pytest.mark.parametrize(
    ("params", "failure"),
    [
        ({"SIM_BAT_ENABLE": 0}, "l1: pre-flight check 'battery' failed: not reported, below 50%"),
        # PX4's text carries its load (8.0 % measured): the line up to it
        ({"COM_CPU_MAX": 1}, "l1: pre-flight check 'pre-arm' failed: PX4's pre-arm checks have not passed "
                             "(last: 'Preflight Fail: CPU load too high: "),
    ],
    ids=["battery", "pre-arm"],
)  # fmt: skip
def test_on_px4_a_failing_check_names_its_aircraft_and_nobody_arms(px4_sih_dir, tmp_path, params, failure):
    generated, _ = generated_mission(tmp_path, clusters=1, followers=0)
    mission = dataclasses.replace(
        generated, safety=dataclasses.replace(generated.safety, preflight_timeout_s=GATE_S)
    )
    opts = FlyOptions(
        mission, lockstep=False, autopilot="px4-sih", px4_sih_dir=px4_sih_dir,
        autopilot_log_dir=tmp_path / "px4", duration_s=10.0,
        api_base_port=free_port_run(2), fleet_base_port=free_port_run(2), gcs_link=False,
        autopilot_params={"l1": params},
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    summary = flight_summary(mission, result, None, "px4-sih")
    failed = result.preflight_failures
    assert len(failed) == 1 and failed[0].startswith(failure), failed
    assert failed_objectives(mission, summary)[:1] == failed
    assert summary["sim_time_s"] == 0.0 and "steady_formation_error_m" not in summary  # never flew
    assert set(result.phases.values()) == {"done"}, result.phases
