"""The triangle mission over real UDP MAVLink on loopback, lockstep, against the mock fleet flown
as the paper's model (`ideal_mock`): the paper's centimetre formation through the whole loop.
The finite-time flight is flown with MAVLink 2 signing on every link, both ways (mavframe.signing):
signed, the triangle must hold every objective and neither side may drop a frame."""

import asyncio

import pytest

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

MISSION = load_mission("triangle")
DURATION_S = 25.0
SIGNING_KEY = bytes(range(7, 39))


def _fly(law="finite-time", **kw):
    opts = FlyOptions(
        MISSION, law=law, duration_s=DURATION_S, api_base_port=free_port_run(11),
        fleet_base_port=free_port_run(11), gcs_link=False, ideal_mock=True, **kw,
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    return result, flight_summary(MISSION, result, None, "ideal-mock")


@pytest.fixture(scope="module")
def flights():
    return {"finite-time": _fly("finite-time", signing_key=SIGNING_KEY)[1], "pd": _fly("pd")[1]}


def test_finite_time_formation_settles_and_holds(flights):
    s = flights["finite-time"]
    assert failed_objectives(MISSION, s) == []
    assert s["settle_time_s"]["0.01"] is not None and s["settle_time_s"]["0.01"] < 15
    assert s["steady_formation_error_m"] < 0.005


def test_the_signed_flight_signed_everything_and_dropped_nothing(flights):
    signed, unsigned = flights["finite-time"]["signing"], flights["pd"]["signing"]
    assert unsigned == {"on": False}
    assert signed["on"] and set(signed["received"]) == set(MISSION.agent_names)
    for name, counts in signed["received"].items():
        assert counts["accepted"] == flights["finite-time"]["messages"][name]["received"] > 0
        assert sum(counts.values()) == counts["accepted"]  # nothing unsigned, forged or replayed


def test_pd_settles_later_through_the_full_loop(flights):
    ft, pd = flights["finite-time"]["settle_time_s"], flights["pd"]["settle_time_s"]
    for h in ("0.01", "0.001"):
        assert ft[h] is not None
        assert pd[h] is None or ft[h] < pd[h]


def test_followers_hold_consensus_and_aircraft_keep_apart(flights):
    for s in flights.values():
        ideal = MISSION.objectives_for("ideal-mock")
        assert s["follower_velocity_error_m_s"] < ideal.follower_velocity_error_max_m_s
        assert s["min_separation_m"] > MISSION.objectives.min_separation_m
        assert s["min_beta"] >= 1.0


def test_everyone_ends_landed_and_disarmed(flights):
    for s in flights.values():
        assert set(s["phases"].values()) == {"done"}
        assert all(m["received"] > 0 and m["sent"] > 0 for m in s["messages"].values())


def test_a_vehicle_killed_mid_flight_is_lost_and_the_rest_finish():
    result, s = _fly(kill_at_s={"f7": 3.0})
    assert result.phases["f7"] == "lost"
    assert all(p == "done" for n, p in result.phases.items() if n != "f7")
    assert any("lost: f7" in line for line in failed_objectives(MISSION, s))
    # The others are measured for the whole flight, f7 only until it went silent.
    assert s["settle_time_s"]["0.01"] is not None and s["follower_velocity_error_m_s"] < 0.2


def test_a_refused_arm_is_a_clear_error():
    # with the pre-flight gate (the default) nobody arms, and the line names the check
    result, s = _fly(refuse_arm=("l2",))
    assert set(result.phases.values()) == {"done"} and result.mission_start_s is None
    assert failed_objectives(MISSION, s)[0].startswith("l2: pre-flight check 'pre-arm' failed")
    # without it, the others arm and l2's own refusal is its error
    result, s = _fly(refuse_arm=("l2",), preflight_gate=False)
    assert result.phases["l2"] == "failed"
    assert "l2" in result.errors["l2"] and "ARM" in result.errors["l2"].upper()
    assert all(p == "done" for n, p in result.phases.items() if n != "l2")
    lines = failed_objectives(MISSION, s)
    assert lines and lines[0].startswith("l2:")
