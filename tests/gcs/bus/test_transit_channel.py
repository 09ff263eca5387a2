"""The transit keys between two zenoh sessions on loopback, as two agent processes have them."""

import asyncio
import time

import pytest

from gcs.bus.payload import AgentState, encode
from gcs.bus.transit_channel import TransitChannel, transit_key
from gcs.bus.zenoh_bus import ZenohSession, state_key
from tests.gcs.bus.test_zenoh_bus import configs

pytestmark = pytest.mark.timeout(30)
Z = (0.0, 0.0, 0.0)
PERIOD_S = 0.02


def _until(seen, timeout_s: float = 5.0, put=lambda: None) -> None:
    """Subscriptions propagate asynchronously between sessions: put again until it lands."""
    deadline = time.monotonic() + timeout_s
    while not seen() and time.monotonic() < deadline:
        put()
        time.sleep(0.01)


def _state(name: str, k: int, x: float = 0.0) -> AgentState:
    return AgentState(name, k * PERIOD_S, (x, 0.0, 0.0), Z, Z)


def test_in_real_time_each_process_reads_the_others_newest_and_not_the_missions_keys():
    cfg_a, cfg_b = configs("test_transit_a")
    with ZenohSession(cfg_a) as proc_a, ZenohSession(cfg_b) as proc_b:
        a = TransitChannel(proc_a, own=("l1",), peers=("f1",), period_s=PERIOD_S)
        b = TransitChannel(proc_b, own=("f1",), peers=("l1",), period_s=PERIOD_S)
        k = iter(range(1, 10**6))
        _until(lambda: b.latest("l1") is not None, put=lambda: a.publish(_state("l1", next(k), 1.0)))
        assert a.latest("f1") is None
        last = b.latest("l1").stamp_s
        a.publish(AgentState("l1", last + 1.0, (4, 5, 6), Z, Z))
        _until(lambda: b.latest("l1").stamp_s > last)
        newest = asyncio.run(b.states_before(("l1",), 0.0))  # real time: the newest, whatever t
        assert newest["l1"].pos_m == (4.0, 5.0, 6.0)
        assert transit_key("formation", "l1") == "formation/agent/l1/transit" != state_key("formation", "l1")
        a.close()
        b.close()


def test_in_lockstep_a_period_reads_the_state_of_two_periods_before_and_waits_for_it():
    cfg_a, cfg_b = configs("test_transit_l")
    with ZenohSession(cfg_a) as proc_a, ZenohSession(cfg_b) as proc_b:
        a = TransitChannel(proc_a, own=("l1",), peers=(), period_s=PERIOD_S)
        b = TransitChannel(proc_b, own=(), peers=("l1",), period_s=PERIOD_S, lockstep_wait_s=0.6)
        k = iter(range(1, 10**6))
        _until(lambda: b.latest("l1") is not None, put=lambda: a.publish(_state("l1", next(k), 1.0)))
        first = round(b.latest("l1").stamp_s / PERIOD_S)
        for j in range(first + 1, first + 4):  # l1 runs ahead: periods first+1..first+3 all put
            a.publish(_state("l1", j, float(j)))
        _until(lambda: b.latest("l1").stamp_s >= (first + 3) * PERIOD_S - 1e-9)
        # period first+3 reads l1's state of first+1, not its newest
        got = asyncio.run(b.states_before(("l1",), (first + 3) * PERIOD_S))
        assert got["l1"].pos_m[0] == first + 1 and b.waits == 0

        async def late_peer():  # l1 puts period first+4 only 0.3 s after the read began
            asyncio.get_running_loop().call_later(0.3, a.publish, _state("l1", first + 4, 99.0))
            return await b.states_before(("l1",), (first + 6) * PERIOD_S)

        began = time.monotonic()
        got = asyncio.run(late_peer())
        assert got["l1"].pos_m[0] == 99.0 and b.waits == 1 and time.monotonic() - began >= 0.3
        # l1 has stopped putting: one more period waits its bound, the ones after do not wait
        began = time.monotonic()
        asyncio.run(b.states_before(("l1",), (first + 7) * PERIOD_S))
        assert b.waits == 2 and time.monotonic() - began >= 0.6
        began = time.monotonic()
        got = asyncio.run(b.states_before(("l1",), (first + 8) * PERIOD_S))
        assert b.waits == 2 and time.monotonic() - began < 0.1 and got["l1"].pos_m[0] == 99.0
        a.close()
        b.close()


def test_a_state_put_on_another_aircrafts_transit_key_or_not_newer_is_refused():
    cfg_a, cfg_b = configs("test_transit_b")
    with ZenohSession(cfg_a) as proc_a, ZenohSession(cfg_b) as proc_b:
        b = TransitChannel(proc_b, own=("f1",), peers=("l1",), period_s=PERIOD_S)
        key = transit_key("test_transit_b", "l1")
        k = iter(range(1, 10**6))
        _until(
            lambda: b.latest("l1") is not None,
            put=lambda: proc_a.zenoh.put(key, encode(_state("l1", next(k)))),
        )
        newest = b.latest("l1")
        proc_a.zenoh.put(key, encode(AgentState("l2", newest.stamp_s + 1.0, (7, 7, 7), Z, Z)))  # not l1's
        proc_a.zenoh.put(key, encode(AgentState("l1", newest.stamp_s - 1.0, (8, 8, 8), Z, Z)))  # older
        proc_a.zenoh.put(key, b"not a state")
        _until(lambda: b.refused >= 3)
        assert b.refused == 3 and b.latest("l1") == newest
        b.close()
