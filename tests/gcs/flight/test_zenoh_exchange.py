"""Agents over zenoh: neighbour-only delivery, and a silent neighbour goes stale, unwaited."""

import asyncio
import time

import numpy as np

from gcs.agents.kinematics import NeighbourState
from gcs.bus.zenoh_bus import BusConfig, ZenohSession
from gcs.flight.free_ports import free_port_run
from gcs.flight.zenoh_exchange import ZenohExchange


def state(x, t):
    return NeighbourState(np.full(3, x), np.zeros(3), np.zeros(3), t)


def test_neighbours_only_and_stale_peers_are_not_waited_for():
    async def scenario():
        port = free_port_run(1)
        config = BusConfig(prefix=f"t{port}", listen=(f"tcp/127.0.0.1:{port}",), stale_after_s=0.1)
        with ZenohSession(config) as session:
            ex = ZenohExchange(session, {"a": ("b",), "b": ("a",), "c": ()}, wait_s=0.5)
            await asyncio.sleep(0.2)  # let the subscribers be declared
            for t in (0.0, 0.02):
                for name, x in (("a", 1.0), ("b", 2.0), ("c", 3.0)):
                    ex.publish(name, t, state(x, t))
                seen_a = await ex.gather("a", ("b",), t)
            assert set(seen_a) == {"b"} and not seen_a["b"].stale
            assert seen_a["b"].pos_m[0] == 2.0
            assert ex._buses["a"].latest("c") is None  # a never subscribed to c
            # b falls silent; once older than the bound, a reads it as stale without waiting.
            ex.publish("a", 0.5, state(1.0, 0.5))
            started = time.perf_counter()
            seen = await ex.gather("a", ("b",), 0.5)
            return seen, time.perf_counter() - started

    seen, waited = asyncio.run(scenario())
    assert seen["b"].stale and seen["b"].stamp_s == 0.02
    assert waited < 0.25


def test_gather_all_reads_each_agents_neighbours_and_shares_read_only_arrays():
    async def scenario():
        port = free_port_run(1)
        config = BusConfig(prefix=f"t{port}", listen=(f"tcp/127.0.0.1:{port}",), stale_after_s=0.1)
        with ZenohSession(config) as session:
            ex = ZenohExchange(session, {"a": ("c",), "b": ("a", "c"), "c": ()}, wait_s=0.5)
            await asyncio.sleep(0.2)
            for name, x in (("a", 1.0), ("b", 2.0), ("c", 3.0)):
                ex.publish(name, 0.02, state(x, 0.02))
            return await ex.gather_all({"a": ("c",), "b": ("a", "c")}, 0.02)

    seen = asyncio.run(scenario())
    assert {k: set(v) for k, v in seen.items()} == {"a": {"c"}, "b": {"a", "c"}}
    assert seen["b"]["a"].pos_m[0] == 1.0 and seen["b"]["c"].pos_m[0] == 3.0
    assert seen["a"]["c"] is seen["b"]["c"]  # one conversion for every reader of c's state
    try:
        seen["a"]["c"].pos_m[0] = 0.0
    except ValueError:
        pass
    else:
        raise AssertionError("a neighbour's shared state must not be writable")


def test_a_group_waits_for_a_late_remote_neighbour_once_per_tick_not_once_per_aircraft():
    """Real time across processes: a state of the tick never comes (the other process ticks at
    its own instants), so each tick waits its wait_s; two aircraft of one process that listen to
    it wait that once between them (waited once per aircraft, a group of six ran at 25 Hz)."""

    async def scenario():
        port = free_port_run(1)
        here = BusConfig(prefix=f"t{port}", listen=(f"tcp/127.0.0.1:{port}",), stale_after_s=1.0)
        there = BusConfig(prefix=f"t{port}", listen=(), connect=(f"tcp/127.0.0.1:{port}",), stale_after_s=1.0)
        with ZenohSession(here) as session, ZenohSession(there) as other:
            ex = ZenohExchange(session, {"a": ("z",), "b": ("z",)}, wait_s=0.3)
            remote = ZenohExchange(other, {"z": ()}, wait_s=0.3)
            for _ in range(50):  # until z's state of t = 0 has come through
                remote.publish("z", 0.0, state(9.0, 0.0))
                await asyncio.sleep(0.05)
                if ex.latest("a", "z") is not None:
                    break
            started = time.perf_counter()
            seen = await ex.gather_all({"a": ("z",), "b": ("z",)}, 0.02)  # z's state of 0.02 never comes
            return seen, time.perf_counter() - started, ex.late

    seen, waited, late = asyncio.run(scenario())
    assert seen["a"]["z"].pos_m[0] == 9.0 and seen["b"]["z"].pos_m[0] == 9.0  # the last one heard
    assert late == 2  # both gave up on this tick's state
    assert 0.3 <= waited < 0.55, waited  # one wait of 0.3 s, not two
