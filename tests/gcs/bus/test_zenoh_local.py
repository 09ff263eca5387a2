"""Agents of one session get each other's states in memory; other processes still get them by zenoh."""

import asyncio

import pytest
from test_zenoh_bus import Z, configs, publish_until_seen

from gcs.bus.payload import AgentState
from gcs.bus.zenoh_bus import ZenohSession

pytestmark = pytest.mark.timeout(30)


def test_a_local_neighbour_is_delivered_at_publish_time_without_a_subscriber():
    async def main():
        cfg, _ = configs("test_bus_local")
        with ZenohSession(cfg) as proc:
            l1, f1, f2 = proc.bus("l1"), proc.bus("f1"), proc.bus("f2")
            f1.subscribe(["l1"])
            f2.subscribe(["l1", "f1"])
            assert proc._subscribers == {}  # every neighbour is in this session
            l1.publish(AgentState("l1", 0.02, (1.0, 2.0, 3.0), Z, Z))
            # No await in between: the state is there as soon as it is published.
            assert f1.latest("l1").pos_m == (1.0, 2.0, 3.0) and f2.latest("l1").stamp_s == 0.02
            got = await f2.gather(["l1"], 0.02, timeout_s=0.0)
            assert got["l1"].fresh
            assert f2.latest("f1") is None and l1.latest("f1") is None  # l1 subscribed to nobody

    asyncio.run(main())


def test_a_remote_listener_gets_the_states_over_zenoh_with_one_subscriber_per_key():
    async def main():
        cfg_a, cfg_b = configs("test_bus_remote")
        with ZenohSession(cfg_a) as proc_a, ZenohSession(cfg_b) as proc_b:
            l1 = proc_a.bus("l1")
            f1, f2 = proc_b.bus("f1"), proc_b.bus("f2")
            f1.subscribe(["l1"])
            f2.subscribe(["l1"])
            assert list(proc_b._subscribers) == ["l1"]  # one zenoh subscriber for both agents
            await publish_until_seen(l1, f1, "l1", 0.5)
            await publish_until_seen(l1, f2, "l1", 0.5)
            f1.close()
            assert list(proc_b._subscribers) == ["l1"]  # f2 still listens
            f2.close()
            assert proc_b._subscribers == {}

    asyncio.run(main())
