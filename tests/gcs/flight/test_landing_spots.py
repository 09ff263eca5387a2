"""Landing (and spawn) spots: nobody lands on top of another, nobody moves who need not."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.flight.landing_spots import landing_spots
from gcs.flight.plan import flight_plan
from gcs.mission import load_mission


def test_a_stacked_pair_the_upper_one_moves_aside_the_lower_one_stays():
    pos = np.array([[0.0, 0.0, -10.0], [0.0, 0.0, -11.0], [3.0, 0.0, -10.0]])  # 1 above 0
    spots = landing_spots(pos, 0.55)
    assert np.array_equal(spots[[0, 2]], pos[[0, 2], :2])
    assert 0.55 <= np.linalg.norm(spots[1] - spots[0]) < 0.7


def test_fixed_aircraft_keep_their_spot_even_above_another():
    pos = np.array([[0.0, 0.0, -10.0], [0.0, 0.0, -11.0]])
    spots = landing_spots(pos, 0.55, fixed=np.array([False, True]))
    assert np.array_equal(spots[1], pos[1, :2]) and np.linalg.norm(spots[0] - spots[1]) >= 0.55


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-12, -8)), min_size=2, max_size=8))
def test_up_to_eight_aircraft_anywhere_land_a_clearance_apart_within_three_clearances(points):
    pos = np.array(points)
    spots = landing_spots(pos, 0.55)
    assert (np.linalg.norm(spots - pos[:, :2], axis=1) <= 3 * 0.55 + 1e-9).all()
    i, j = np.triu_indices(len(pos), k=1)
    assert (np.linalg.norm(spots[i] - spots[j], axis=1) >= 0.55 - 1e-9).all()


def test_the_triangle_spawns_apart_on_the_ground():
    mission = load_mission("triangle")
    spawn = np.array([p.spawn_ned_m[:2] for p in flight_plan(mission)])
    i, j = np.triu_indices(len(spawn), k=1)
    assert np.linalg.norm(spawn[i] - spawn[j], axis=1).min() >= mission.safety.barrier_m


def test_on_px4_sih_the_triangle_spawns_apart_by_its_take_offs_wander_too():
    from gcs.autopilot import MOCK_TAKEOFF_WANDER_M, PX4_SIH_TAKEOFF_WANDER_M, takeoff_wander_m

    mission = load_mission("triangle")
    wander = takeoff_wander_m("px4-sih", connect=False)
    assert wander == PX4_SIH_TAKEOFF_WANDER_M
    assert takeoff_wander_m("mock", connect=False) == MOCK_TAKEOFF_WANDER_M
    assert takeoff_wander_m("mock", connect=False, ideal=True) == 0.0  # the paper's model climbs straight
    assert takeoff_wander_m("px4-sih", connect=True) == 0.0
    spawn = np.array([p.spawn_ned_m[:2] for p in flight_plan(mission, wander)])
    i, j = np.triu_indices(len(spawn), k=1)
    gap = np.linalg.norm(spawn[i] - spawn[j], axis=1).min()
    assert gap >= mission.safety.barrier_m + 2 * wander - 1e-9
    # the start points stay the mission's
    starts = [p.start_ned_m for p in flight_plan(mission, wander)]
    assert starts == [p.start_ned_m for p in flight_plan(mission)]
