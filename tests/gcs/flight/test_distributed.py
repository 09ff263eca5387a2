"""`gcs fly --distributed`: one `gcs agent` process per aircraft, a router, a supervisor.

The orders (arm, go, operator commands) on their own, a second agent for one aircraft, and a
whole distributed flight of a three-aircraft mission through the CLI: every aircraft lands, every
order is acknowledged by every agent, every agent counts its mission from one agreed start, and
the merged recording replays exactly (each agent's setpoint recomputed alone, its guard against
the others' states of the tick).
"""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path

import pytest

from gcs.bus.router import ZenohRouter
from gcs.bus.supervision import OrderServer, ask_all, ask_one
from gcs.bus.zenoh_bus import BusConfig, ZenohSession
from gcs.flight.agent_runner import AgentRefused, fly_agent
from gcs.flight.fleet_orders import Supervised
from gcs.flight.free_ports import free_port_run, free_tcp_port
from gcs.flight.operator import OperatorInbox
from gcs.flight.runner import FlyOptions
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.record.reader import read_messages
from gcs.replay.engine import replay
from gcs.replay.ticks import read_ticks

# one worker flies the session's distributed flights (tests/gcs/flight/conftest.py), the tests read them
pytestmark = [pytest.mark.timeout(240), pytest.mark.xdist_group("distributed")]


def _client(prefix: str, router: str) -> BusConfig:
    return BusConfig(prefix=prefix, mode="client", listen=(), connect=(router,))


def test_an_agent_arms_and_starts_only_when_ordered():
    agent = Supervised("l1", lockstep=True, operator=OperatorInbox())
    assert not agent.cleared_to_arm(0.0)
    assert not agent.handle({"order": "arm"}).accepted  # lockstep: an instant, not "now"
    assert agent.handle({"order": "arm", "at_s": 1.0, "as_of_s": 0.5}).accepted
    assert not agent.cleared_to_arm(0.98) and agent.cleared_to_arm(1.0)
    assert agent.mission_start_s(10.0) is None
    refused = agent.handle({"order": "go", "start_s": 12.0, "clock": "utc"})  # a real-time go
    assert not refused.accepted and agent.mission_start_s(20.0) is None
    assert agent.handle({"order": "go", "start_s": 12.0, "clock": "sim"}).accepted
    assert agent.mission_start_s(11.98) is None
    assert agent.mission_start_s(12.0) == 12.0
    late = Supervised("f1", lockstep=True, operator=OperatorInbox())
    late.handle({"order": "go", "start_s": 12.0, "clock": "sim"})
    assert late.mission_start_s(12.5) == 12.0  # a late go: mission time still from the agreed start


def test_real_time_go_is_an_instant_in_utc_on_the_agents_own_clock():
    agent = Supervised("l1", lockstep=False, operator=OperatorInbox())
    start_utc = time.time() + 3.0
    assert agent.handle({"order": "go", "start_s": start_utc, "clock": "utc"}).accepted
    start = agent.mission_start_s(time.monotonic() + 10.0)
    assert start is not None and abs(start - (time.monotonic() + 3.0)) < 0.05


def test_orders_reach_every_agent_through_the_router_and_each_acknowledges():
    async def main() -> None:
        with ZenohRouter(listen=["tcp/127.0.0.1:0"]) as router:
            config = _client("test_orders", router.endpoints[0])
            with ZenohSession(config) as a, ZenohSession(config) as b, ZenohSession(config) as sup:
                agents = {n: Supervised(n, True, OperatorInbox()) for n in ("l1", "f1")}
                servers = [OrderServer(s, n, agents[n].handle) for s, n in ((a, "l1"), (b, "f1"))]
                await asyncio.sleep(0.3)  # the queryables' declarations reach the router
                arm = {"order": "arm", "at_s": 0.0}
                acks = await asyncio.to_thread(ask_all, sup.zenoh, "test_orders", arm, 2.0)
                assert sorted(acks) == ["f1", "l1"] and all(x.accepted for x in acks.values())
                assert all(x.cleared_to_arm(0.0) for x in agents.values())
                bad = await asyncio.to_thread(ask_one, sup.zenoh, "test_orders", "l1", {"order": "fly"}, 2.0)
                assert bad is not None and not bad.accepted
                for s in servers:
                    s.close()

    asyncio.run(main())


def test_a_second_agent_for_one_aircraft_refuses_naming_the_first(tmp_path: Path):
    mission_path = tmp_path / "three.toml"
    mission_path.write_text(generate_mission_toml(1, 1))
    mission = load_mission(str(mission_path))

    async def main() -> None:
        with ZenohRouter(listen=["tcp/127.0.0.1:0"]) as router:
            config = _client("test_twice", router.endpoints[0])
            with ZenohSession(config) as first:
                server = OrderServer(first, "l1", Supervised("l1", True, OperatorInbox()).handle)
                await asyncio.sleep(0.3)
                opts = FlyOptions(mission, connect=("udpin://127.0.0.1:0",), bus=config)
                named = r"l1 is already flown by another agent \(pid \d+ on "
                with pytest.raises(AgentRefused, match=named):
                    await fly_agent(opts, "l1")
                server.close()

    asyncio.run(main())


def test_every_aircraft_flies_and_lands_under_its_own_agent(distributed_flight):
    s = distributed_flight["summary"]
    assert s["phases"] == {"l0": "done", "l1": "done", "f1_1": "done"}, distributed_flight["out"]
    agents = s["distributed"]["agents"]
    assert sorted(agents) == ["f1_1", "l0", "l1"] and all(a["exit_code"] == 0 for a in agents.values())
    assert len({a["pid"] for a in agents.values()}) == 3  # three processes
    orders = {o["order"]: o["acknowledged"] for o in s["distributed"]["orders"]}
    assert orders["arm"] == orders["go"] == ["f1_1", "l0", "l1"]
    assert s["sim_time_s"] >= 3.9  # the mission, from the merged ticks


def test_every_agent_counts_its_mission_from_one_agreed_start(distributed_flight):
    starts = set()
    for part in Path(distributed_flight["agents"]).glob("*.mcap"):
        for m in read_messages(part):
            if m.topic == "/events" and json.loads(m.data)["kind"] == "mission_start":
                starts.add(json.loads(m.data)["data"]["start_s"])
    assert len(starts) == 1, starts


def test_the_merged_recording_replays_exactly_each_agent_alone(distributed_flight):
    record = Path(distributed_flight["record"])
    ticks = list(read_ticks(record))
    assert len(ticks) > 150 and all(t.separate and len(t.agents) == 3 for t in ticks[5:-5])
    result = replay(record)
    assert sorted(result.vehicles) == ["f1_1", "l0", "l1"]
    assert all(d.ticks == len(ticks) for d in result.vehicles.values())
    assert result.largest == 0.0


def test_the_merged_record_holds_the_fleets_events_once_and_its_verdict(distributed_flight):
    kinds = [json.loads(m.data)["kind"] for m in read_messages(Path(distributed_flight["record"]))
             if m.topic == "/events"]  # fmt: skip
    assert kinds.count("mission_start") == 1  # every agent recorded it: kept once
    verdicts = [k for k in kinds if k in ("objective_failed", "objectives_met")]
    assert verdicts and (distributed_flight["rc"] == 0) == (verdicts == ["objectives_met"])


def test_an_agent_killed_in_flight_its_follower_lands_the_rest_fly_on(tmp_path: Path):
    """SIGKILL l1's agent at mission time 1 s: l1's vehicle is left to its failsafe, f1_1 (which
    steers by l1) lands once l1 has been silent for [link] lost_after_s, l0 flies its mission to
    the end; the supervisor names the dead agent; the merged record replays exactly."""
    from rich.console import Console

    from gcs.flight.distributed_session import run_distributed
    from gcs.flight.session import FlySettings

    mission_path = tmp_path / "three.toml"
    mission_path.write_text(generate_mission_toml(1, 1))
    mission = load_mission(str(mission_path))
    record, summary = tmp_path / "kill.mcap", tmp_path / "kill.json"
    settings = FlySettings(
        duration_s=8.0, record=record, summary_json=summary, api_base_port=free_port_run(3),
        fleet_base_port=free_port_run(3), qgc_link=False,
    )  # fmt: skip
    router = f"tcp/127.0.0.1:{free_tcp_port()}"
    rc = run_distributed(Console(), mission, str(mission_path), settings, router, kill_agent_at_s={"l1": 1.0})
    s = json.loads(summary.read_text())
    assert rc == 1  # l1 never landed under its agent: an objective failed, said so
    assert s["phases"]["l0"] == "done" and s["phases"]["f1_1"] == "done"
    assert s["distributed"]["agents"]["l1"]["exit_code"] == -9
    assert "exit code -9" in s["errors"]["l1"]
    # the fleet waited for the dead agent's answers until l1's vehicle left its lockstep (3 misses)
    assert s["lockstep_timeouts"] >= 3
    assert any("agent l1" in e and "exit code -9" in e for e in s["distributed"]["events"])
    lands = {}
    for m in read_messages(record):
        e = json.loads(m.data) if m.topic == "/events" else None
        if e and e["kind"] in ("land", "mission_start"):
            lands[e["vehicle"] or e["kind"]] = (e["t_s"], e["detail"])
    start = lands["mission_start"][0]
    t_f, why = lands["f1_1"]
    l1_last = max(t.t_s for t in read_ticks(record) if any(a.name == "l1" for a in t.agents))
    # killed once its status said 1 s; its recorder's last batch (50 ms of wall) may be lost with it
    assert l1_last - start >= 0.5
    assert why.startswith("l1 silent on the bus") and 2.7 < t_f - l1_last < 3.2, (t_f, l1_last)  # 3 s
    t_end, why_end = lands["land"]  # the fleet-wide one: l0 flew on to the mission's end
    assert why_end == "mission time reached" and abs(t_end - start - 8.0) < 0.05
    assert replay(record).largest == 0.0
