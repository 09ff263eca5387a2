"""The drivers' waiting rules, with fake autopilots whose reports we hold back, on virtual time
(in-memory links: every wait is measured exactly, whatever the machine's load)."""

import asyncio

import pytest
from fake_autopilot import FakeAutopilot
from harness import DT_S, Flight, config
from virtual_time import LoopClock, run_on_virtual_time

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
        assert loop.time() - t0 == pytest.approx(0.05)  # waited for b, once
        driver.finish_period(0.02)
        assert aps[0].timesync_answers == [20_000_000] and aps[1].timesync_answers == []

        flight.ends[1].send(held)  # b's report for 0.02 arrives after 0.02 was ticked
        emit(0)
        t0 = loop.time()
        assert await driver.next_period() == pytest.approx(0.04)  # b is late: not waited for
        assert loop.time() - t0 == 0.0
        assert aps[1].timesync_answers == [20_000_000]  # answered at once, no second tick
        driver.finish_period(0.04)
        emit(0), emit(1)  # b is a period behind now: its 0.04 is answered, a's 0.06 ticked
        assert await driver.next_period() == pytest.approx(0.06)
        assert aps[1].timesync_answers == [20_000_000, 40_000_000]

    run_on_virtual_time(main())


def test_a_silent_fleet_stalls_the_driver_with_an_error():
    async def main():
        flight = Flight.make([config()], [FakeAutopilot(sysid=1)])
        driver = LockstepDriver(flight.links, flight.clock, stall_timeout_s=0.05)
        with pytest.raises(LockstepStalled, match="no vehicle reported"):
            await driver.next_period()

    run_on_virtual_time(main())


def _realtime_flight(n: int):  # type: ignore[no-untyped-def]
    import dataclasses

    from gcs.mavlink.channel import MavlinkChannel
    from gcs.mavlink.fake_link import FakeLink
    from gcs.vehicle.driver import VehicleLink
    from gcs.vehicle.state_machine import Vehicle

    clock = LoopClock()
    aps, links, ends = [], [], []
    for i in range(n):
        gcs_end, ap_end = FakeLink.pair()
        ap_end.set_receiver(lambda _data: None)
        vehicle = Vehicle(dataclasses.replace(config(f"v{i}", i + 1), lockstep=False), clock)
        links.append(VehicleLink(vehicle, MavlinkChannel(gcs_end, clock)))
        aps.append(FakeAutopilot(sysid=i + 1))
        ends.append(ap_end)
    return clock, aps, links, ends


def test_a_telemetry_paced_period_starts_when_every_position_has_arrived():
    from gcs.vehicle.driver import RealtimeDriver

    async def main():
        clock, aps, links, ends = _realtime_flight(2)
        driver = RealtimeDriver(links, clock, rate_hz=50.0, follow_telemetry=True)
        loop = asyncio.get_running_loop()

        def stream(i):
            for raw in aps[i].period(DT_S)[:-1]:  # heartbeat, position, ...; no TIMESYNC
                ends[i].send(raw)

        stream(0), stream(1)
        await driver.next_period()  # the first period follows the clock
        driver.finish_period(0.0)
        stream(0), stream(1)
        await driver.next_period()  # both streamed: from now on they are waited for
        # Positions at 15 ms and 17 ms: the period starts at the second, before its due time.
        t0 = loop.time()
        loop.call_later(0.015, stream, 0)
        loop.call_later(0.017, stream, 1)
        await driver.next_period()
        assert loop.time() - t0 == pytest.approx(0.017)  # before the clock would have started it
        # One vehicle silent: the period starts a quarter period after it was due (20 ms after
        # the last one started), not when the other's position came (2 ms) nor never.
        t0 = loop.time()
        loop.call_later(0.002, stream, 0)
        await driver.next_period()
        assert loop.time() - t0 == pytest.approx(0.025)

    run_on_virtual_time(main())


def _udp_vehicle(clock):  # type: ignore[no-untyped-def]
    """A vehicle on a real loopback UDP link and the autopilot's socket talking to it."""
    import dataclasses
    import socket

    from gcs.mavlink.channel import MavlinkChannel
    from gcs.mavlink.transport import UdpLink
    from gcs.vehicle.driver import VehicleLink
    from gcs.vehicle.state_machine import Vehicle

    async def open_():
        udp = await UdpLink.open("udpin://127.0.0.1:0")
        vehicle = Vehicle(dataclasses.replace(config("v0", 1), lockstep=False), clock)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.connect(udp.local_address)
        return VehicleLink(vehicle, MavlinkChannel(udp, clock)), sock

    return open_()


@pytest.mark.parametrize("follow_telemetry", [False, True])
def test_a_loop_behind_its_periods_still_reads_every_frame_before_each_period(follow_telemetry):
    """Each period's work costs 1.5 periods (virtual time burnt by the test): the driver is always
    behind, yet every frame the autopilot sent before a period starts has been read by then."""
    from gcs.vehicle.driver import RealtimeDriver

    async def main():
        clock = LoopClock()
        link, sock = await _udp_vehicle(clock)
        autopilot = FakeAutopilot(sysid=1)
        driver = RealtimeDriver([link], clock, rate_hz=50.0, follow_telemetry=follow_telemetry)
        loop = asyncio.get_running_loop()
        sent = 0
        for _ in range(30):
            for raw in autopilot.period(DT_S)[:-1]:
                sock.send(raw)
                sent += 1
            t_s = await driver.next_period()
            assert link.channel.frames_received == sent
            loop.virtual_s += 1.5 * driver.period_s  # the period's work  # type: ignore[attr-defined]
            driver.finish_period(t_s)
        sock.close()
        link.close()

    run_on_virtual_time(main())


def test_reading_a_flood_takes_at_most_one_period():
    """A socket that never runs dry (each read costs 0.1 ms and brings another datagram) keeps
    the period from starting for one period of the clock, not for ever."""
    from gcs.vehicle.driver import RealtimeDriver

    async def main():
        clock = LoopClock()
        link, sock = await _udp_vehicle(clock)
        heartbeat = FakeAutopilot(sysid=1).period(1.0)[0]
        driver = RealtimeDriver([link], clock, rate_hz=50.0)
        loop = asyncio.get_running_loop()
        await driver.next_period()
        driver.finish_period(0.0)

        def flood() -> None:
            sock.send(heartbeat)
            loop.virtual_s += 1e-4  # type: ignore[attr-defined]
            loop.call_soon(flood)

        flood()
        loop.virtual_s += 3 * driver.period_s  # type: ignore[attr-defined]
        t0 = loop.time()
        await driver.next_period()
        assert driver.period_s <= loop.time() - t0 <= driver.period_s + 1e-3
        assert link.channel.frames_received > 150
        sock.close()
        link.close()

    run_on_virtual_time(main())
