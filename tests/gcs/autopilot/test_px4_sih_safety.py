"""The safety layer on real PX4 (issue 12's mechanisms, each tested on the mock in lockstep
elsewhere), in one real-time flight of three PX4 SIH instances (l0, l1 and its follower):

- the follower's battery drains (PX4's own battery_simulator: SIM_BAT_MIN_PCT 0, SIM_BAT_DRAIN
  40 s), the ground station lands it below the mission's threshold, l0 and l1 fly on;
- the operator holds the reference (l0 slows to a hover), resumes it, and lands everyone early;
- every operator command is answered and recorded, and the flight replays exactly."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.record.reader import read_messages
from gcs.record.recorder import FlightRecorder
from gcs.replay.engine import replay

pytestmark = pytest.mark.timeout(240)

HOLD_S, RESUME_S, LAND_S = 8.0, 13.0, 26.0  # mission time
DRAINING = {"SIM_BAT_MIN_PCT": 0.0, "SIM_BAT_DRAIN": 40.0}


@pytest.fixture(scope="module")
def flown(px4_sih_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("px4-safety")
    text = generate_mission_toml(clusters=1, followers=1)
    (folder / "m.toml").write_text(text)
    mission = load_mission(str(folder / "m.toml"))
    follower = mission.followers[0].name
    path = folder / "f.mcap"
    meta = {"mission": mission.name, "law": "finite-time", "clock": "realtime", "command_line": "tests"}
    recorder = FlightRecorder(path, meta, {"mission.toml": text})
    opts = FlyOptions(
        mission, lockstep=False, autopilot="px4-sih", px4_sih_dir=px4_sih_dir,
        autopilot_log_dir=folder / "px4", duration_s=40.0,
        api_base_port=free_port_run(3), fleet_base_port=free_port_run(3), gcs_link=False,
        autopilot_params={follower: DRAINING}, recorder=recorder,
        operator_at_s=((HOLD_S, "hold"), (RESUME_S, "resume"), (LAND_S, "land")),
    )  # fmt: skip
    try:
        result = asyncio.run(fly(opts))
    finally:
        recorder.close()
    return mission, result, flight_summary(mission, result, None, "px4-sih"), path


def test_px4s_drained_battery_lands_that_aircraft_and_the_others_fly_on(flown):
    mission, result, summary, _ = flown
    follower = mission.followers[0].name
    assert list(summary["battery_landed"] or {}) == [follower], summary["battery_landed"]
    assert summary["battery_landed"][follower][1] < mission.safety.land_below_battery
    tr = result.trace
    seen = ~np.isnan(tr.follower_pos_m[:, 0, 0])
    assert tr.t_s[seen][-1] < LAND_S - 1.0  # it left the formation before the operator's land
    assert not np.isnan(tr.leader_pos_m[-1]).any()  # l1 flew on to the end
    assert set(result.phases.values()) == {"done"}, result.phases


def test_on_px4_hold_stills_the_reference_resume_goes_on_and_land_ends_it_early(flown):
    _, result, _, _ = flown
    tr = result.trace
    speed = np.linalg.norm(tr.l0_vel_m_s, axis=1)
    moving = speed[(tr.t_s > 3.0) & (tr.t_s < HOLD_S)].mean()
    held = speed[(tr.t_s > HOLD_S + 3.0) & (tr.t_s < RESUME_S)].mean()  # braked onto the held point
    resumed = speed[(tr.t_s > RESUME_S + 3.0) & (tr.t_s < LAND_S)].mean()
    assert held < 0.4 * moving and held < 0.4 * resumed, (moving, held, resumed)
    assert LAND_S - 0.1 < tr.t_s[-1] < LAND_S + 1.0  # the mission ended at the operator's land


def test_on_px4_every_operator_command_is_recorded_and_the_flight_replays_exactly(flown):
    _, _, _, path = flown
    events = [json.loads(m.data) for m in read_messages(path) if m.topic == "/events"]
    ops = [e["detail"] for e in events if e["kind"] == "operator"]
    assert ops[:2] == ["hold: reference held", "resume: reference resumed"] and ops[2].startswith("land"), ops
    assert replay(path).largest == 0.0
