"""Stamps between machines whose monotonic clocks have other origins (gcs.bus.wire_time)."""

import asyncio
import time

import pytest

from gcs.bus.payload import AgentState
from gcs.bus.wire_time import SharedClock, UtcOnTheWire
from gcs.bus.zenoh_bus import ZenohSession
from gcs.clock import WallClock
from tests.gcs.bus.test_zenoh_bus import configs

pytestmark = pytest.mark.timeout(30)
Z = (0.0, 0.0, 0.0)
BOOTED_EARLIER_S = 86_400.0  # machine A booted a day before machine B


class _MachineA:
    """Machine A's monotonic clock: a day ahead of this one's."""

    def now_s(self) -> float:
        return time.monotonic() + BOOTED_EARLIER_S


def test_a_stamp_leaves_in_utc_and_arrives_on_the_receivers_clock():
    utc = 1.8e9
    a = UtcOnTheWire(_Fixed(BOOTED_EARLIER_S + 10.0), lambda: utc)
    b = UtcOnTheWire(_Fixed(10.0), lambda: utc)
    sent_s = BOOTED_EARLIER_S + 9.98  # 20 ms ago on A
    assert a.to_wire(sent_s) == pytest.approx(utc - 0.02, abs=1e-6)
    assert b.from_wire(a.to_wire(sent_s)) == pytest.approx(9.98, abs=1e-6)  # 20 ms ago on B
    assert SharedClock().from_wire(SharedClock().to_wire(3.5)) == 3.5


class _Fixed:
    def __init__(self, now_s: float) -> None:
        self._now_s = now_s

    def now_s(self) -> float:
        return self._now_s


@pytest.mark.parametrize("utc_on_the_wire", [True, False])
def test_a_neighbour_on_another_machine_is_as_fresh_as_it_is(utc_on_the_wire: bool):
    """Real time across two machines: with UTC on the wire, a state A published just now is
    fresh on B; with each flight clock on the wire (as lockstep may), it is a day in B's future:
    never stale, even long after A has died."""

    async def main() -> float:
        cfg_a, cfg_b = configs("test_wire_time")
        clock_a, clock_b = _MachineA(), WallClock()
        wire_a = UtcOnTheWire(clock_a) if utc_on_the_wire else SharedClock()
        wire_b = UtcOnTheWire(clock_b) if utc_on_the_wire else SharedClock()
        with ZenohSession(cfg_a, wire_time=wire_a) as proc_a, ZenohSession(cfg_b, wire_time=wire_b) as proc_b:
            l1, f1 = proc_a.bus("l1"), proc_b.bus("f1")
            f1.subscribe(["l1"])
            async with asyncio.timeout(10.0):
                while f1.latest("l1") is None:
                    l1.publish(AgentState("l1", clock_a.now_s(), (1.0, 2.0, 3.0), Z, Z))
                    await asyncio.sleep(0.01)
            got = await f1.gather(["l1"], clock_b.now_s(), timeout_s=0.0)
            return got["l1"].age_s

    age_s = asyncio.run(main())
    if utc_on_the_wire:
        assert 0.0 <= age_s < 0.1  # one publish interval and a loopback hop
    else:
        assert age_s == pytest.approx(-BOOTED_EARLIER_S, abs=1.0)
