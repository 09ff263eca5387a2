"""Two zenoh sessions on loopback (ephemeral ports, no scouting), as two processes would be."""

import asyncio

import pytest

from gcs.bus.payload import AgentState
from gcs.bus.zenoh_bus import BusConfig, ZenohSession, state_key
from gcs.flight.free_ports import free_tcp_port

pytestmark = pytest.mark.timeout(30)
Z = (0.0, 0.0, 0.0)


def configs(prefix: str) -> tuple[BusConfig, BusConfig]:
    port_a, port_b = free_tcp_port(), free_tcp_port()
    a = BusConfig(prefix=prefix, listen=(f"tcp/127.0.0.1:{port_a}",))
    b = BusConfig(prefix=prefix, listen=(f"tcp/127.0.0.1:{port_b}",), connect=(f"tcp/127.0.0.1:{port_a}",))
    return a, b


async def publish_until_seen(bus_pub, bus_sub, name, stamp_s, timeout_s=5.0):
    """Subscriptions propagate asynchronously between sessions: republish until it lands."""
    async with asyncio.timeout(timeout_s):
        while (s := bus_sub.latest(name)) is None or s.stamp_s < stamp_s:
            bus_pub.publish(AgentState(name, stamp_s, (1.0, 2.0, 3.0), Z, Z))
            await asyncio.sleep(0.01)


def test_default_config_is_loopback_without_scouting():
    cfg = BusConfig()
    assert all(e.startswith("tcp/127.0.0.1:") for e in cfg.listen) and cfg.connect == ()
    z = cfg.zenoh_config()
    assert z.get_json("scouting/multicast/enabled") == "false"
    assert z.get_json("scouting/gossip/enabled") == "false"
    assert z.get_json("mode") == '"peer"'
    assert state_key("formation", "l1") == "formation/agent/l1/state"


def test_two_sessions_exchange_states_and_an_agent_sees_only_neighbours():
    async def main():
        cfg_a, cfg_b = configs("test_bus_a")
        with ZenohSession(cfg_a) as proc_a, ZenohSession(cfg_b) as proc_b:
            l1, l0 = proc_a.bus("l1"), proc_a.bus("l0")  # two agents in process A
            f1 = proc_b.bus("f1")  # a follower in process B, neighbour of l1 only
            f1.subscribe(["l1"])
            l1.subscribe(["f1"])
            await publish_until_seen(l1, f1, "l1", 0.0)
            await publish_until_seen(f1, l1, "f1", 0.0)
            assert proc_b.peers() == 1
            assert f1.latest("l1").pos_m == (1.0, 2.0, 3.0)
            for k in range(5):
                l0.publish(AgentState("l0", k * 0.02, Z, Z, Z))
            await asyncio.sleep(0.1)
            assert f1.latest("l0") is None  # not subscribed: never delivered
            # lockstep style: gather waits for the tick's state from the other process
            asyncio.get_running_loop().call_later(0.05, l1.publish, AgentState("l1", 0.04, (9.0, 0, 0), Z, Z))
            got = await f1.gather(["l1"], 0.04, timeout_s=2.0)
            assert got["l1"].fresh and got["l1"].state.pos_m[0] == 9.0
            timed_out = await f1.gather(["l1"], 1.0, timeout_s=0.05)
            assert not timed_out["l1"].fresh and timed_out["l1"].stale

    asyncio.run(main())


def test_a_bad_payload_is_counted_not_delivered():
    async def main():
        cfg_a, _ = configs("test_bus_bad")
        with ZenohSession(cfg_a) as proc:
            f1 = proc.bus("f1")
            f1.subscribe(["l1"])
            proc._session.put(state_key("test_bus_bad", "l1"), b"garbage")
            async with asyncio.timeout(5.0):
                while f1.bad_payloads == 0:
                    await asyncio.sleep(0.01)
            assert f1.latest("l1") is None

    asyncio.run(main())
