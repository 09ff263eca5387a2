import asyncio

import pytest

from gcs.bus.memory import MemoryHub
from gcs.bus.payload import AgentState

pytestmark = pytest.mark.timeout(10)
Z = (0.0, 0.0, 0.0)


def state(name, t, x=0.0):
    return AgentState(name, t, (x, 0.0, 0.0), Z, Z)


def test_an_agent_sees_only_its_neighbours():
    async def main():
        hub = MemoryHub()
        l0, l1, f1 = hub.bus("l0"), hub.bus("l1"), hub.bus("f1")
        f1.subscribe(["l1"])
        l0.publish(state("l0", 0.0))
        l1.publish(state("l1", 0.0, x=5.0))
        assert f1.latest("l1").pos_m == (5.0, 0.0, 0.0)
        assert f1.latest("l0") is None  # published, but not f1's neighbour
        with pytest.raises(ValueError, match="not subscribed"):
            await f1.gather(["l0"], 0.0, 0.1)
        with pytest.raises(ValueError, match="cannot publish"):
            f1.publish(state("l1", 1.0))

    asyncio.run(main())


def test_gather_waits_for_this_ticks_states():
    async def main():
        hub = MemoryHub()
        a, b, c = hub.bus("a"), hub.bus("b"), hub.bus("c")
        c.subscribe(["a", "b"])
        a.publish(state("a", 0.02))
        b.publish(state("b", 0.0))  # last tick's: not enough for tick 0.02
        loop = asyncio.get_running_loop()
        loop.call_later(0.05, b.publish, state("b", 0.02, x=1.0))
        t0 = loop.time()
        got = await c.gather(["a", "b"], 0.02, timeout_s=2.0)
        waited = loop.time() - t0
        assert 0.04 < waited < 1.0
        assert got["b"].state.pos_m[0] == 1.0 and got["b"].fresh and not got["b"].stale
        assert got["a"].age_s == 0.0

    asyncio.run(main())


def test_gather_times_out_and_flags_stale_and_missing():
    async def main():
        hub = MemoryHub(stale_after_s=0.1)
        a, c = hub.bus("a"), hub.bus("c")
        c.subscribe(["a", "ghost"])
        a.publish(state("a", 1.0))
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        got = await c.gather(["a", "ghost"], 1.5, timeout_s=0.1)
        assert 0.09 < loop.time() - t0 < 1.0
        assert got["a"].stale and not got["a"].fresh and got["a"].age_s == pytest.approx(0.5)
        assert got["ghost"].state is None and got["ghost"].stale
        # within the bound: late (not fresh) but usable
        near = await c.gather(["a"], 1.05, timeout_s=0.0)
        assert not near["a"].fresh and not near["a"].stale

    asyncio.run(main())


def test_an_older_state_never_replaces_a_newer_one():
    async def main():
        hub = MemoryHub()
        a, c = hub.bus("a"), hub.bus("c")
        c.subscribe(["a"])
        a.publish(state("a", 2.0, x=2.0))
        a.publish(state("a", 1.0, x=1.0))
        assert c.latest("a").stamp_s == 2.0

    asyncio.run(main())
