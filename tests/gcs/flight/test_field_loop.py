"""The triangle on the mock as PX4 SIH measures it (actuation delay, estimator velocity and tilt
errors): the mission's field objectives hold, and each stage between the measurement and the
laws is needed for it; without it the same flight misses them."""

import asyncio
import dataclasses

import pytest

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.mission.model import TelemetryConfig

MISSION = load_mission("triangle")


def _fly(mission=MISSION, **kw):
    opts = FlyOptions(
        mission, duration_s=25.0, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, **kw,
    )  # fmt: skip
    return flight_summary(MISSION, asyncio.run(fly(opts)), None, "mock")


def test_the_px4_like_mock_holds_the_field_objectives():
    s = _fly()
    assert failed_objectives(MISSION, s) == []
    assert s["steady_formation_error_m"] < 0.15


@pytest.mark.parametrize("stage", ["prediction", "disturbance_observer"])
def test_without_a_stage_the_same_flight_misses_them(stage):
    s = _fly(**{stage: False})
    steady = s["steady_formation_error_m"]
    assert steady > MISSION.objectives.steady_error_max_m, steady


def test_without_the_velocity_observer_the_same_flight_misses_them():
    raw_velocity = dataclasses.replace(MISSION, telemetry=TelemetryConfig(velocity_bias_tau_s=0.0))
    steady = _fly(raw_velocity)["steady_formation_error_m"]
    assert steady > MISSION.objectives.steady_error_max_m, steady
