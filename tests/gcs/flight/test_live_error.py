"""Each aircraft's error for the supervisor's live table (gcs.flight.live_error), reported by
its agent (fleet_orders.Supervised) and shown by `gcs fly --distributed` (fleet_table)."""

from __future__ import annotations

import numpy as np
import pytest
from rich.console import Console

from gcs.agents.kinematics import Kinematics, NeighbourState
from gcs.bus.supervision import AgentStatus
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.distributed_session import fleet_table
from gcs.flight.fleet_orders import Supervised
from gcs.flight.formation_step import TickResult
from gcs.flight.live_error import LiveError, live_error
from gcs.flight.operator import OperatorInbox
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.vehicle.config import Phase


@pytest.fixture(scope="module")
def hierarchy(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "three.toml"
    path.write_text(generate_mission_toml(1, 1))  # l0, l1, f1_1
    return build_hierarchy(load_mission(str(path)))


def _tick(own: dict[str, Kinematics], seen: dict[str, dict[str, NeighbourState]], peers=None) -> TickResult:
    return TickResult(own, seen, {}, {}, {}, {}, guard_peers=peers)


def _k(pos, vel=(0.0, 0.0, 0.0)) -> Kinematics:
    return Kinematics(np.asarray(pos, float), np.asarray(vel, float))


def test_a_leader_is_judged_against_l0_where_its_slot_is(hierarchy):
    slot = hierarchy.offsets_m[0] - hierarchy.formation_center_m  # l1's place relative to l0
    l0_pos = np.array([1.0, -2.0, 3.0])
    off = np.array([0.03, -0.12, 0.05])
    state = NeighbourState(l0_pos, np.zeros(3), np.zeros(3))
    tick = _tick({"l1": _k(l0_pos + slot + off)}, {"l1": {"l0": state}})
    assert live_error("l1", tick, hierarchy, "l0") == LiveError(formation_m=pytest.approx(0.12))


def test_a_follower_is_judged_by_its_velocity_against_its_leader(hierarchy):
    leader = NeighbourState(np.zeros(3), np.array([0.5, 0.0, 0.2]), np.zeros(3))
    tick = _tick({"f1_1": _k((9.0, 9.0, 9.0), (0.5, 0.3, 0.6))}, {"f1_1": {"l1": leader}})
    assert live_error("f1_1", tick, hierarchy, "l0") == LiveError(velocity_m_s=pytest.approx(0.5))


def test_the_guards_peers_stand_in_for_a_missing_neighbour_and_nothing_is_guessed(hierarchy):
    own = {"f1_1": _k((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))}
    peers = {"l1": _k((5.0, 5.0, 5.0), (0.0, 0.0, 0.0))}
    assert live_error("f1_1", _tick(own, {}, peers), hierarchy, "l0").velocity_m_s == pytest.approx(1.0)
    assert live_error("f1_1", _tick(own, {}), hierarchy, "l0") == LiveError()  # its leader unheard
    assert live_error("l0", _tick({"l0": _k((0, 0, 0))}, {}), hierarchy, "l0") == LiveError()
    assert live_error("l1", None, hierarchy, "l0") == LiveError()  # no tick yet


class _Vehicle:
    phase, error = Phase.MISSION, None


def test_the_agent_reports_it_and_the_supervisors_table_shows_it():
    sent: list[AgentStatus] = []
    agent = Supervised("f1_1", lockstep=True, operator=OperatorInbox(), publish=sent.append)
    agent.report(1.0, {"f1_1": _Vehicle()}, "open", [], 0.0, error_of=lambda n: LiveError(velocity_m_s=0.042))
    status = AgentStatus.decode(sent[-1].encode())  # as it crosses the bus
    assert status.velocity_error_m_s == 0.042 and status.formation_error_m is None
    leader = AgentStatus("l1", 1.0, "mission", "open", formation_error_m=0.5)
    console = Console(width=160, record=True)
    console.print(fleet_table("mission", {"f1_1": status, "l1": leader}, ("l0", "l1", "f1_1")))
    text = console.export_text()
    assert "0.04 m/s" in text and "0.50 m" in text and "error" in text
    done = AgentStatus("l1", 30.0, "done", "open", mission_start_s=7.5)
    console = Console(width=160, record=True)
    console.print(fleet_table("landed", {"l1": done}, ("l1",)))
    assert "22.5 s" not in console.export_text()  # mission time is shown while it runs, not after
