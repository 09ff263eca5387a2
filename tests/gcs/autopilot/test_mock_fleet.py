"""The built-in mock behind the autopilot door: what it tells the flight about its lockstep."""

from __future__ import annotations

from firmware_sim.config import ClockConfig, fleet_of
from firmware_sim.fleet import Fleet
from gcs.autopilot.mock import MockFleet
from gcs.flight.objectives import flight_summary
from gcs.flight.result import FlightResult
from gcs.mission import load_mission


def test_lockstep_timeouts_are_the_fleets_count_and_none_on_the_wall_clock() -> None:
    lockstep = MockFleet(Fleet(fleet_of(2, clock=ClockConfig(mode="lockstep"))), 24000)
    assert lockstep.lockstep_timeouts == 0
    lockstep.fleet.lockstep.timeouts = 3  # as three periods stepped on without every answer
    assert lockstep.lockstep_timeouts == 3
    assert MockFleet(Fleet(fleet_of(2)), 24000).lockstep_timeouts is None


def test_the_summary_carries_them() -> None:
    result = FlightResult("finite-time", {}, {}, None, None, 1.0, 1.0, {}, lockstep_timeouts=2)
    assert flight_summary(load_mission("triangle"), result, None)["lockstep_timeouts"] == 2
