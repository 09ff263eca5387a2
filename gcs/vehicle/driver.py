"""Period drivers: the one loop shape the orchestrator runs in lockstep and in real time.

    driver = LockstepDriver(links, sim_clock)        # or RealtimeDriver(links, WallClock(), 50.0)
    while flying:
        t_s = await driver.next_period()             # telemetry up to t_s has been applied
        ...agents read link.vehicle.telemetry, call vehicle.set_attitude_target(...)...
        driver.finish_period(t_s)                    # on_tick + send, then the TIMESYNC answers

Each `VehicleLink` feeds its channel's frames to its vehicle as they arrive and sends the
vehicle's immediate replies, so nothing here runs per-vehicle logic on its own.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Sequence

from gcs.clock import Clock, SimClock
from gcs.mavlink.channel import MavlinkChannel
from gcs.mavlink.codec import Frame
from gcs.vehicle.state_machine import Vehicle

log = logging.getLogger(__name__)


class LockstepStalled(Exception):
    """No vehicle reported a period for `stall_timeout_s` of wall time: the fleet is gone."""


class VehicleLink:
    """One vehicle's state machine wired to its MAVLink channel."""

    def __init__(self, vehicle: Vehicle, channel: MavlinkChannel) -> None:
        self.vehicle = vehicle
        self.channel = channel
        self._wake: asyncio.Event | None = None
        channel.on_frame = self._on_frame

    def _on_frame(self, frame: Frame) -> None:
        self.channel.send_all(self.vehicle.on_message(frame))
        if self.vehicle.pending_period_s is not None and self._wake is not None:
            self._wake.set()

    def tick(self, now_s: float) -> None:
        """This period's setpoints and commands, then (lockstep) the period's release."""
        self.channel.send_all(self.vehicle.on_tick(now_s))
        response = self.vehicle.take_period_response()
        if response is not None:
            self.channel.send(response)


class _Driver:
    def __init__(self, links: Sequence[VehicleLink]) -> None:
        self.links = list(links)

    def finish_period(self, t_s: float) -> None:
        for link in self.links:
            link.tick(t_s)


class LockstepDriver(_Driver):
    """Periods end when every active vehicle has reported one (a TIMESYNC request).

    A vehicle that misses `report_wait_s` of wall time is not waited for again until it
    reports, so a vanished vehicle costs one wait, not one per period, while its heartbeat
    timeout (in simulated time) declares it lost.
    """

    def __init__(
        self,
        links: Sequence[VehicleLink],
        clock: SimClock,
        report_wait_s: float = 0.4,
        stall_timeout_s: float = 5.0,
    ) -> None:
        super().__init__(links)
        self.clock = clock
        self.report_wait_s = report_wait_s
        self.stall_timeout_s = stall_timeout_s
        self._late: set[str] = set()
        self._wake = asyncio.Event()
        for link in self.links:
            link._wake = self._wake

    async def next_period(self) -> float:
        loop = asyncio.get_running_loop()
        start = loop.time()
        while True:
            reported = [lk for lk in self.links if lk.vehicle.pending_period_s is not None]
            waiting = [
                lk
                for lk in self.links
                if lk.vehicle.active and lk.vehicle.pending_period_s is None
                and lk.vehicle.name not in self._late
            ]  # fmt: skip
            waited = loop.time() - start
            if reported and (not waiting or waited >= self.report_wait_s):
                break
            if waited >= self.stall_timeout_s:
                raise LockstepStalled(f"no vehicle reported a period for {waited:.1f} s")
            self._wake.clear()
            limit = self.report_wait_s if reported else self.stall_timeout_s
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._wake.wait(), max(1e-3, limit - waited))
        for lk in waiting:
            log.warning("vehicle %s did not report the period; not waiting for it", lk.vehicle.name)
            self._late.add(lk.vehicle.name)
        for lk in reported:
            self._late.discard(lk.vehicle.name)
        t_s = max(lk.vehicle.pending_period_s for lk in reported)  # type: ignore[type-var]
        self.clock.advance_to(t_s)
        return t_s


class RealtimeDriver(_Driver):
    """Periods at a fixed wall-clock rate; vehicles answer TIMESYNC themselves."""

    def __init__(self, links: Sequence[VehicleLink], clock: Clock, rate_hz: float = 50.0) -> None:
        super().__init__(links)
        self.clock = clock
        self.period_s = 1.0 / rate_hz
        self._next_s: float | None = None

    async def next_period(self) -> float:
        now = self.clock.now_s()
        if self._next_s is None:
            self._next_s = now
        elif now < self._next_s:
            await asyncio.sleep(self._next_s - now)
        else:
            behind = now - self._next_s
            if behind > self.period_s:  # overrun: skip missed periods rather than burst
                self._next_s = now
        self._next_s += self.period_s
        return self.clock.now_s()
