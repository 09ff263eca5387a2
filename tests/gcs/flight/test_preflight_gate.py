"""The pre-flight gate (gcs.flight.preflight_gate) in the full loop, lockstep: one line per
failed check naming the aircraft, nobody arms; all passing, everyone arms together."""

import asyncio
import dataclasses

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.mission.model import GeofenceConfig, SafetyConfig

MISSION = load_mission("triangle")


def _fly(mission=MISSION, **kw):
    opts = FlyOptions(
        mission, duration_s=5.0, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, ideal_mock=True, **kw,
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    return result, flight_summary(mission, result, None, "ideal-mock")


def test_one_line_per_failed_check_and_nobody_arms():
    result, summary = _fly(
        refuse_arm=("f2",),
        autopilot_params={"f5": {"SIM_GPS_GLITCH": 1}, "l3": {"SIM_BAT_START_PCT": 30.0}},
    )
    failed = result.preflight_failures
    assert len(failed) == 3, failed
    assert failed[0].startswith("l3: pre-flight check 'battery' failed: 30%, below 50%")
    assert failed[1].startswith("f2: pre-flight check 'pre-arm' failed")
    assert failed[2].startswith("f5: pre-flight check 'position estimate' failed: ESTIMATOR_STATUS flags")
    assert summary["sim_time_s"] == 0.0 and "steady_formation_error_m" not in summary  # never flew
    assert set(result.phases.values()) == {"done"}
    assert failed_objectives(MISSION, summary)[:3] == failed


def test_the_plan_is_checked_too_start_points_apart_and_inside_the_fence():
    crowded = dataclasses.replace(
        MISSION, safety=SafetyConfig(min_separation_m=1.2),
        geofence=GeofenceConfig(enabled=True, radius_m=2.2),
    )  # fmt: skip
    result, _ = _fly(crowded)
    failed = result.preflight_failures
    assert "l2: pre-flight check 'start separation' failed: its start point is 1.12 m from l3's" in failed[0]
    beyond = [f.split(":")[0] for f in failed if "'start inside the geofence'" in f]
    assert beyond == ["f2", "f5", "f6", "f7"]  # more than 2.2 m out (f4 is at 2.2 m: inside)
    assert set(result.phases.values()) == {"done"}


def test_with_every_check_passing_all_arm_and_fly():
    result, _ = _fly()
    assert result.preflight_failures == [] and result.mission_start_s is not None
