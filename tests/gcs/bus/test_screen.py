"""Neighbour states refused for their content, each kind counted and logged once: a wrong
aircraft for its key, a stamp not newer than the last taken, a non-finite value, a speed no
aircraft of the fleet reaches."""

from __future__ import annotations

import asyncio
import logging

import pytest

from gcs.bus.payload import AgentState, encode
from gcs.bus.screen import Refusal, StateScreen
from gcs.bus.zenoh_bus import BusConfig, ZenohSession, state_key
from gcs.flight.free_ports import free_tcp_port

Z = (0.0, 0.0, 0.0)
pytestmark = pytest.mark.timeout(30)


def _state(name: str = "l1", stamp_s: float = 1.0, vel=Z, pos=(1.0, 2.0, 3.0)) -> AgentState:  # type: ignore[no-untyped-def]
    return AgentState(name, stamp_s, pos, vel, Z)


def test_each_kind_is_refused_and_a_good_state_taken():
    screen = StateScreen(max_speed_m_s=30.0)
    assert screen.check("l1", _state(stamp_s=1.0)) is None
    assert screen.check("l1", _state("l0", stamp_s=2.0)) is Refusal.WRONG_AIRCRAFT
    assert screen.check("l1", _state(stamp_s=1.0)) is Refusal.NOT_NEWER  # a repeat
    assert screen.check("l1", _state(stamp_s=0.5)) is Refusal.NOT_NEWER  # a replay
    assert screen.check("l1", _state(stamp_s=2.0, pos=(float("nan"), 0.0, 0.0))) is Refusal.NON_FINITE
    assert screen.check("l1", _state(stamp_s=float("inf"))) is Refusal.NON_FINITE
    assert screen.check("l1", _state(stamp_s=2.0, vel=(25.0, 25.0, 0.0))) is Refusal.TOO_FAST
    assert screen.check("l1", _state(stamp_s=2.0, vel=(20.0, 20.0, 0.0))) is None
    assert screen.check("f1", _state("f1", stamp_s=0.1)) is None  # each key its own stamps


def test_a_session_refuses_bad_states_from_another_and_takes_the_good(caplog):
    async def main() -> ZenohSession:
        port = free_tcp_port()
        mine = BusConfig(prefix="screen", listen=(f"tcp/127.0.0.1:{port}",))
        theirs = BusConfig(prefix="screen", listen=(), connect=(f"tcp/127.0.0.1:{port}",))
        with ZenohSession(mine) as session, ZenohSession(theirs) as rogue:
            f1 = session.bus("f1")
            f1.subscribe(["l1"])
            await asyncio.sleep(0.5)  # the subscription reaches the other session
            key = state_key("screen", "l1")
            bad = [_state("l0", 1.0), _state(stamp_s=2.0, pos=(float("nan"), 0, 0)),
                   _state(stamp_s=2.0, vel=(99.0, 0, 0)), _state(stamp_s=2.0), _state(stamp_s=2.0),
                   _state(stamp_s=1.5)]  # fmt: skip
            for state in bad:
                rogue.zenoh.put(key, encode(state))
            rogue.zenoh.put(key, b"not a state")
            async with asyncio.timeout(5.0):
                while sum(session.refused.values()) < 6:
                    await asyncio.sleep(0.01)
            return session

    with caplog.at_level(logging.WARNING, logger="gcs.bus.zenoh_bus"):
        session = asyncio.run(main())
    assert session.refused == {
        Refusal.WRONG_AIRCRAFT.value: 1, Refusal.NON_FINITE.value: 1, Refusal.TOO_FAST.value: 1,
        Refusal.NOT_NEWER.value: 2, "bad payload": 1,
    }  # fmt: skip
    warnings = [r.getMessage() for r in caplog.records if "refused a state" in r.getMessage()]
    assert len(warnings) == 5  # one per kind, however many of it
