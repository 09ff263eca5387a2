"""The lockstep driver's waiting rules, with fake autopilots whose reports we hold back."""

import asyncio

import pytest
from fake_autopilot import FakeAutopilot
from harness import DT_S, Flight, config

from gcs.vehicle.driver import LockstepDriver, LockstepStalled

pytestmark = pytest.mark.timeout(10)


def test_late_vehicle_is_waited_for_once_and_its_late_report_answered_without_a_tick():
    async def main():
        aps = [FakeAutopilot(sysid=1), FakeAutopilot(sysid=2)]
        flight = Flight.make([config("a", 1), config("b", 2)], aps)
        driver = LockstepDriver(flight.links, flight.clock, report_wait_s=0.05)
        loop = asyncio.get_running_loop()

        def emit(i, hold_report=False):
            frames = aps[i].period(DT_S)
            for raw in frames[:-1] if hold_report else frames:
                flight.ends[i].send(raw)
            return frames[-1]  # the TIMESYNC request

        emit(0)
        held = emit(1, hold_report=True)
        t0 = loop.time()
        assert await driver.next_period() == pytest.approx(0.02)
        assert loop.time() - t0 >= 0.05  # waited for b, once
        driver.finish_period(0.02)
        assert aps[0].timesync_answers == [20_000_000] and aps[1].timesync_answers == []

        flight.ends[1].send(held)  # b's report for 0.02 arrives after 0.02 was ticked
        emit(0)
        t0 = loop.time()
        assert await driver.next_period() == pytest.approx(0.04)  # b is late: not waited for
        assert loop.time() - t0 < 0.04
        assert aps[1].timesync_answers == [20_000_000]  # answered at once, no second tick
        driver.finish_period(0.04)
        emit(0), emit(1)  # b is a period behind now: its 0.04 is answered, a's 0.06 ticked
        assert await driver.next_period() == pytest.approx(0.06)
        assert aps[1].timesync_answers == [20_000_000, 40_000_000]

    asyncio.run(main())


def test_a_silent_fleet_stalls_the_driver_with_an_error():
    async def main():
        flight = Flight.make([config()], [FakeAutopilot(sysid=1)])
        driver = LockstepDriver(flight.links, flight.clock, stall_timeout_s=0.05)
        with pytest.raises(LockstepStalled, match="no vehicle reported"):
            await driver.next_period()

    asyncio.run(main())
