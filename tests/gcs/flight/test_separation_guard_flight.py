"""Issue 12's separation goal in the full loop (lockstep, the mock as the paper's model): the
guard keeps every pair 0.5 m apart through the mission, at a bounded cost in settle time; off,
the paper's initial positions bring l1 and l3 within 0.15 m."""

import asyncio

import pytest

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

MISSION = load_mission("triangle")


def _fly(guard: bool, duration_s: float):
    opts = FlyOptions(
        MISSION, duration_s=duration_s, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, ideal_mock=True, separation_guard=guard,
    )  # fmt: skip
    return flight_summary(MISSION, asyncio.run(fly(opts)), None, "ideal-mock")


@pytest.fixture(scope="module")
def unguarded():
    return _fly(False, 20.0)


@pytest.fixture(scope="module")
def guarded():
    return _fly(True, MISSION.duration_s)  # the whole mission: its landing stacks l1 above l0


def test_unguarded_the_paper_law_brings_two_aircraft_closer_than_the_guard_allows(unguarded):
    assert unguarded["separation_guard"]["on"] is False  # the fence's rows only
    assert unguarded["min_separation_m"] < MISSION.safety.min_separation_m
    assert failed_objectives(MISSION, unguarded) == []  # held to [objectives] min_separation_m


def test_the_guard_keeps_the_separation_and_costs_at_most_30_percent_of_settle_time(guarded, unguarded):
    g = guarded["separation_guard"]
    assert g["on"] and g["intervention_ticks"] > 0 and g["infeasible_ticks"] == 0
    assert guarded["min_separation_m"] >= MISSION.safety.min_separation_m
    # take-off and landing included: l1 ends the mission 1 m above l0, and moves aside to land
    assert guarded["closest_pair"]["distance_m"] >= MISSION.safety.min_separation_m, guarded["closest_pair"]
    assert set(guarded["phases"].values()) == {"done"}
    assert guarded["settle_time_s"]["0.05"] <= 1.3 * unguarded["settle_time_s"]["0.05"]
    assert failed_objectives(MISSION, guarded) == []


def test_the_separation_objective_with_the_guard_on_is_the_guards_distance(guarded):
    closer = dict(guarded, min_separation_m=MISSION.safety.min_separation_m - 0.01)
    assert any("minimum separation" in line for line in failed_objectives(MISSION, closer))
    landing = dict(guarded, closest_pair={"distance_m": 0.3, "pair": ["l0", "l1"], "t_s": 70.0,
                                          "phases": ["landing", "landing"]})  # fmt: skip
    assert failed_objectives(MISSION, landing) == ["l0 and l1 came 0.3 m apart (landing, t = 70.0 s) < 0.5 m"]
