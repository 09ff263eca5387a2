"""A low battery in the full loop (lockstep): the ground station lands the aircraft below the
mission's threshold and the formation goes on without it; the mock's own failsafe lands a
vehicle at PX4's critical level when COM_LOW_BAT_ACT says so."""

import asyncio
import dataclasses

import numpy as np

from gcs.control.hierarchy import build_hierarchy
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.mission.model import SafetyConfig

MISSION = load_mission("triangle")
H = build_hierarchy(MISSION)
# f4 (the end of cluster 2's path graph: nobody steers by it) drains to empty in 40 s armed
DRAINING = {"f4": {"SIM_BAT_MIN_PCT": 0.0, "SIM_BAT_DRAIN": 40.0}}


def _fly(mission, duration_s, params=DRAINING):
    opts = FlyOptions(
        mission, duration_s=duration_s, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, ideal_mock=True, autopilot_params=params,
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    return result, flight_summary(mission, result, None, "ideal-mock")


def _last_seen_s(result, name):
    rows = result.trace.follower_pos_m[:, H.follower_names.index(name), 0]
    return float(result.trace.t_s[~np.isnan(rows)][-1])


def test_the_ground_station_lands_a_low_battery_and_the_formation_flies_on():
    result, summary = _fly(MISSION, 24.0)
    charge = summary["battery_landed"]["f4"][1]
    assert charge < MISSION.safety.land_below_battery
    assert list(summary["battery_landed"]) == ["f4"]
    # 25 % left 30 s after arming, ~18.5 s into the mission; the others fly on to the end
    assert _last_seen_s(result, "f4") < 20.0 < 23.5 < _last_seen_s(result, "f3")
    assert set(result.phases.values()) == {"done"}


def test_without_the_ground_stations_threshold_px4s_own_failsafe_lands_it_at_critical():
    mission = dataclasses.replace(MISSION, safety=SafetyConfig(land_below_battery=0.0))
    result, summary = _fly(mission, 30.0, {"f4": DRAINING["f4"] | {"COM_LOW_BAT_ACT": 2}})
    assert summary["battery_landed"] is None
    # critical (7 %) after 37.2 s of drain, ~26 s into the mission: PX4's LAND takes it out
    assert _last_seen_s(result, "f4") < 28.0 < 29.5 < _last_seen_s(result, "f3")


def test_a_battery_low_before_the_mission_lands_the_fleet_instead_of_waiting_for_it_for_ever():
    """25 % 6 s after arming, before the fleet is at its start points (the mission starts ~11.5 s
    after arming): the mission is flown by everyone or by none, as the pre-flight gate arms."""
    result, summary = _fly(MISSION, 24.0, {"f4": {"SIM_BAT_MIN_PCT": 0.0, "SIM_BAT_DRAIN": 8.0}})
    assert list(summary["battery_landed"]) == ["f4"]
    assert result.mission_start_s is None
    assert set(result.phases.values()) == {"done"}, result.phases
