"""The safety layer on real PX4 (issue 12's mechanisms, each tested on the mock in lockstep
elsewhere), in one real-time flight of three PX4 SIH instances (l0, l1 and its follower):

- the follower's battery drains (PX4's own battery_simulator: SIM_BAT_MIN_PCT 0, SIM_BAT_DRAIN
  60 s), the ground station lands it below the mission's threshold, l0 and l1 fly on;
- the operator holds the reference (l0 slows to a hover), resumes it, and aborts: everyone lands
  where it is and the ground station disarms each aircraft as PX4 reports it on the ground, not
  after PX4's own grace (an operator land is the path every flight's end takes: the other PX4
  tests fly it);
- every operator command is answered and recorded, and the flight replays exactly."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from px4_flight_kit import fly_recorded_on_px4, generated_mission
from pymavlink.dialects.v20 import common

from gcs.record.reader import read_messages
from gcs.replay.engine import replay

pytestmark = pytest.mark.timeout(240)

HOLD_S, RESUME_S, ABORT_S = 8.0, 13.0, 36.0  # mission time
# 25 % 45 s after arming on PX4's clock (47-52 s of wall: SIH runs at 0.86-0.95 here), inside
# the mission while the start takes 17-47 s after arming (measured 20.4 and 27.9 s on
# 2026-12-18; a CI run's took longer than the 30 s SIM_BAT_DRAIN 40 gave)
DRAINING = {"SIM_BAT_MIN_PCT": 0.0, "SIM_BAT_DRAIN": 60.0}


@pytest.fixture(scope="module")
def flown(px4_sih_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("px4-safety")
    mission, text = generated_mission(folder, clusters=1, followers=1)
    follower = mission.followers[0].name
    result, summary, path = fly_recorded_on_px4(
        mission, text, folder, px4_sih_dir, duration_s=40.0, autopilot_params={follower: DRAINING},
        operator_at_s=((HOLD_S, "hold"), (RESUME_S, "resume"), (ABORT_S, "abort")),
    )  # fmt: skip
    return mission, result, summary, path


def test_px4s_drained_battery_lands_that_aircraft_and_the_others_fly_on(flown):
    mission, result, summary, _ = flown
    follower = mission.followers[0].name
    assert list(summary["battery_landed"] or {}) == [follower], summary["battery_landed"]
    assert summary["battery_landed"][follower][1] < mission.safety.land_below_battery
    tr = result.trace
    seen = ~np.isnan(tr.follower_pos_m[:, 0, 0])
    assert tr.t_s[seen][-1] < ABORT_S - 1.0  # it left the formation before the operator's abort
    assert not np.isnan(tr.leader_pos_m[-1]).any()  # l1 flew on to the end
    assert set(result.phases.values()) == {"done"}, result.phases


def test_on_px4_hold_stills_the_reference_resume_goes_on_and_abort_ends_it_early(flown):
    _, result, _, _ = flown
    tr = result.trace
    moving = _ground_speed_m_s(tr, 3.0, HOLD_S)
    held = _ground_speed_m_s(tr, HOLD_S + 3.0, RESUME_S)  # braked onto the held point
    resumed = _ground_speed_m_s(tr, RESUME_S + 3.0, ABORT_S)
    assert held < 0.4 * moving and held < 0.4 * resumed, (moving, held, resumed)
    assert ABORT_S - 0.1 < tr.t_s[-1] < ABORT_S + 1.0  # the mission ended at the operator's abort


def test_on_px4_abort_lands_at_once_and_disarms_each_aircraft_as_it_touches_down(flown):
    mission, result, _, path = flown
    events = [(m.log_time_ns, json.loads(m.data)) for m in read_messages(path) if m.topic == "/events"]
    aborted_ns = next(t for t, e in events if e["kind"] == "operator" and e["detail"].startswith("abort"))
    for name in (mission.exogenous.name, mission.leaders[0].name):  # in the air at the abort
        rx, tx = _decoded(path, name, "rx", aborted_ns), _decoded(path, name, "tx", aborted_ns)
        down_ns = next(t for t, m in rx if m.get_type() == "EXTENDED_SYS_STATE" and m.landed_state == 1)
        disarm_ns = next(t for t, m in tx if _is_arm_command(m) and m.param1 == 0)
        assert 0 <= (disarm_ns - down_ns) / 1e9 < 1.0, (name, (disarm_ns - down_ns) / 1e9)  # grace: 3 s
        answers = [m for t, m in rx if t > disarm_ns and m.get_type() == "COMMAND_ACK"]
        acks = [m.result for m in answers if m.command == 400]
        assert acks and acks[0] == 0, (name, acks)  # PX4 took it
        # Straight down: no moving aside first (CLEARING), as an operator land may. Where it comes
        # down is PX4's: AUTO_LAND brakes jerk-limited (l0 at 0.7 m/s stopped 0.9 m on), then its
        # estimate wandered 0.6 m in the descent (2026-12-17).
        own = [(e["kind"], e["detail"]) for t, e in events if t > aborted_ns and e.get("vehicle") == name]
        assert [d for k, d in own if k == "phase"] == ["mission -> landing", "landing -> done"], (name, own)
    assert set(result.phases.values()) == {"done"}, result.phases


def _ground_speed_m_s(tr: Any, start_s: float, end_s: float) -> float:
    """l0's mean speed over [start_s, end_s] from its positions one second apart. Not the mean
    of its reported speed: PX4 SIH's velocity estimate carries 0.2-0.3 m/s of noise, whose norm
    alone reads as motion (a held l0 measured 0.25 m/s that way and failed a run)."""
    t_s = np.arange(start_s, end_s + 1e-9, 1.0)
    pos_m = np.stack([np.interp(t_s, tr.t_s, tr.l0_pos_m[:, k]) for k in range(3)], axis=1)
    return float(np.linalg.norm(np.diff(pos_m, axis=0), axis=1).sum() / (t_s[-1] - t_s[0]))


def _is_arm_command(m: Any) -> bool:
    return m.get_type() == "COMMAND_LONG" and m.command == 400  # MAV_CMD_COMPONENT_ARM_DISARM


def _decoded(path, name: str, direction: str, since_ns: int) -> list[tuple[int, Any]]:  # type: ignore[no-untyped-def]
    """The raw MAVLink frames of one aircraft's link from `since_ns` on, decoded by pymavlink."""
    parser = common.MAVLink(None)
    return [(m.log_time_ns, parser.parse_char(m.data)) for m in read_messages(path)
            if m.topic == f"/mavlink/{name}/{direction}" and m.log_time_ns >= since_ns]  # fmt: skip


def test_on_px4_every_operator_command_is_recorded_and_the_flight_replays_exactly(flown):
    _, _, _, path = flown
    events = [json.loads(m.data) for m in read_messages(path) if m.topic == "/events"]
    ops = [e["detail"] for e in events if e["kind"] == "operator"]
    assert ops[:2] == ["hold: reference held", "resume: reference resumed"], ops
    assert ops[2].startswith("abort"), ops
    assert replay(path).largest == 0.0
