"""Telemetry too old to fly on (gcs.flight.stale_watch), in lockstep on the ideal mock: every
vehicle's downlink cut for 1.5 s in mid-mission (the uplink working, as when PX4's telemetry
stalled on a loaded machine). With the stage each aircraft brakes on its autopilot's estimate
and the reference holds; without it the ground station flies on frozen samples while the
reference runs ahead, and the aircraft speed up blind."""

import asyncio
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from firmware_sim.impairment_config import ImpairmentConfig, LinkImpairment
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.record.reader import read_messages
from gcs.record.recorder import FlightRecorder
from gcs.replay.engine import replay

MISSION = load_mission("triangle")
# The fleet's simulated seconds: the mission starts at about 17 s, so this is τ ≈ 8-9.5 s,
# where the formation climbs at about 0.9 m/s.
OUTAGE_S = (25.0, 26.5)


def _fly(stale_telemetry_s, recorder=None, operator_at_s=()):
    mission = dataclasses.replace(
        MISSION, safety=dataclasses.replace(MISSION.safety, stale_telemetry_s=stale_telemetry_s)
    )
    link = LinkImpairment(ImpairmentConfig(outages_s=(OUTAGE_S,)), "down")
    opts = FlyOptions(
        mission, duration_s=25.0, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, ideal_mock=True, link_impairment=link, recorder=recorder, operator_at_s=operator_at_s,
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    return result, flight_summary(mission, result, None, "ideal-mock")


@pytest.fixture(scope="module")
def braked(tmp_path_factory):
    path = tmp_path_factory.mktemp("stale") / "braked.mcap"
    meta = {"mission": MISSION.name, "law": "finite-time", "clock": "lockstep", "command_line": "tests"}
    recorder = FlightRecorder(path, meta, {"mission.toml": Path(MISSION.source).read_text()})
    try:
        # an operator's resume in the spell (τ 8.6-9.6 s) must not end the stale hold
        result, summary = _fly(MISSION.safety.stale_telemetry_s, recorder, ((9.0, "resume"),))
    finally:
        recorder.close()
    return result, summary, path


@pytest.fixture(scope="module")
def blind():
    return _fly(0.0)


def _speeds_at_the_outages_end(result):
    tr = result.trace
    i = np.searchsorted(tr.t_s, OUTAGE_S[1] - result.mission_start_s + 0.02)  # the first fresh sample
    return np.linalg.norm(tr.l0_vel_m_s[i]), np.linalg.norm(tr.follower_vel_m_s[i], axis=-1).max()


def test_every_aircraft_brakes_once_for_the_outage_and_the_flight_holds_its_objectives(braked):
    result, summary, _ = braked
    stale = summary["stale_telemetry"]
    assert set(stale) == set(MISSION.agent_names)
    for figures in stale.values():  # stale from 0.5 s into the outage to its end: 50 periods of 20 ms
        assert figures["spells"] == 1 and figures["periods"] == 50 and figures["oldest_age_s"] >= 1.5
    assert failed_objectives(MISSION, summary) == []
    l0, followers = _speeds_at_the_outages_end(result)
    assert l0 < 0.2 and followers < 0.2  # measured 0.125 and 0.085 (from 0.9 m/s)
    assert summary["steady_formation_error_m"] <= 0.005  # measured 0.00105


def test_without_the_stage_the_aircraft_speed_up_blind_and_the_formation_pays_for_it(blind):
    result, summary = blind
    assert summary["stale_telemetry"] is None
    l0, followers = _speeds_at_the_outages_end(result)
    assert l0 > 2.0 and followers > 1.0  # measured 3.10 and 1.49 m/s
    assert summary["steady_formation_error_m"] > 0.02  # measured 0.045


def test_the_spells_and_the_reference_hold_are_recorded_and_the_flight_replays_exactly(braked):
    result, _, path = braked
    events = [json.loads(m.data) for m in read_messages(path) if m.topic == "/events"]
    kinds = [e["kind"] for e in events]
    assert kinds.count("stale_telemetry") == kinds.count("fresh_telemetry") == len(MISSION.agent_names)
    holds = [(e["data"]["command"], e["data"]["reason"]) for e in events if e["kind"] == "reference"]
    assert holds == [("hold", "stale telemetry"), ("resume", "stale telemetry")]
    ops = [e["detail"] for e in events if e["kind"] == "operator"]
    assert ops == ["resume: not held by the operator; still held: stale telemetry"]
    taus = [e["data"]["tau_s"] for e in events if e["kind"] == "reference"]
    start = result.mission_start_s
    assert OUTAGE_S[0] - start + 0.45 < taus[0] < taus[1] <= OUTAGE_S[1] - start + 0.05
    assert replay(path).largest == 0.0
