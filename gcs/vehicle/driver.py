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
from collections.abc import Callable, Sequence

from gcs.clock import Clock, SimClock
from gcs.mavlink.channel import FrameTap, MavlinkChannel
from gcs.mavlink.codec import Encoder, Frame
from gcs.mavlink.transport import UdpLink
from gcs.vehicle.config import VehicleConfig
from gcs.vehicle.frames import VehicleFrame
from gcs.vehicle.state_machine import Vehicle
from mavframe.signing import SigningGate

log = logging.getLogger(__name__)


class LockstepStalled(Exception):
    """No vehicle reported a period for `stall_timeout_s` of wall time: the fleet is gone."""


class VehicleLink:
    """One vehicle's state machine wired to its MAVLink channel."""

    def __init__(self, vehicle: Vehicle, channel: MavlinkChannel, signing: SigningGate | None = None) -> None:
        self.vehicle = vehicle
        self.channel = channel
        self.signing = signing  # the link's MAVLink 2 signing gate, if it signs
        self._wake: asyncio.Event | None = None  # set on a lockstep period report
        self.on_position: Callable[[], None] | None = None  # called on each position frame
        channel.on_frame = self._on_frame

    def _on_frame(self, frame: Frame) -> None:
        self.channel.send_all(self.vehicle.on_message(frame))
        if self.vehicle.pending_period_s is not None and self._wake is not None:
            self._wake.set()
        if self.on_position is not None and frame.msg_type == "LOCAL_POSITION_NED":
            self.on_position()

    @classmethod
    async def open(
        cls,
        url: str,
        config: VehicleConfig,
        clock: Clock,
        tap: FrameTap | None = None,
        encoder: Encoder | None = None,
        frame: VehicleFrame | None = None,
    ) -> VehicleLink:
        """A vehicle on its own UDP link (see `gcs.mavlink.transport` for the URL forms)."""
        link = await UdpLink.open(url)
        channel = MavlinkChannel(link, clock, tap=tap, vehicle_sysid=config.sysid or 0)
        return cls(Vehicle(config, clock, encoder, frame), channel)

    def close(self) -> None:
        self.channel.close()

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
    """Periods end when every vehicle that reports periods has reported this one.

    Vehicles in every phase are waited for (the fleet waits for our answer to each of them,
    DONE and FAILED ones included). A vehicle that misses `report_wait_s` of wall time is not
    waited for again until it reports, so a vanished vehicle costs one wait, not one per
    period, while its heartbeat timeout (in simulated time) declares it lost. A report that
    comes after its period was ticked is answered at once, without ticking anyone again.
    """

    def __init__(
        self,
        links: Sequence[VehicleLink],
        clock: SimClock,
        report_wait_s: float = 0.4,
        stall_timeout_s: float = 5.0,
        first_period_timeout_s: float | None = None,
    ) -> None:
        super().__init__(links)
        self.clock = clock
        self.report_wait_s = report_wait_s
        self.stall_timeout_s = stall_timeout_s
        # Before its first period a fleet may still be starting: with no simulated time yet,
        # discovery can only be bounded in wall time. None: like any other period.
        self.first_period_timeout_s = first_period_timeout_s
        self._late: set[int] = set()  # indices into links
        self._last_t_s: float | None = None
        self._wake = asyncio.Event()
        for link in self.links:
            link._wake = self._wake

    async def next_period(self) -> float:
        loop = asyncio.get_running_loop()
        start = loop.time()
        stall_s = self.stall_timeout_s
        if self._last_t_s is None and self.first_period_timeout_s is not None:
            stall_s = self.first_period_timeout_s
        while True:
            self._answer_stragglers()
            pending = [lk.vehicle.pending_period_s for lk in self.links]
            reported = [i for i, p in enumerate(pending) if p is not None]
            waiting = [i for i, p in enumerate(pending) if p is None and i not in self._late]
            waited = loop.time() - start
            if reported and (not waiting or waited >= self.report_wait_s):
                break
            if waited >= stall_s:
                raise LockstepStalled(f"no vehicle reported a period for {waited:.1f} s")
            self._wake.clear()
            limit = self.report_wait_s if reported else stall_s
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._wake.wait(), max(1e-3, limit - waited))
        for i in waiting:
            log.warning(
                "vehicle %s did not report the period; not waiting for it", self.links[i].vehicle.name
            )
        self._late = (self._late | set(waiting)) - set(reported)
        t_s = max(p for p in pending if p is not None)
        self.clock.advance_to(t_s)
        self._last_t_s = t_s
        return t_s

    def _answer_stragglers(self) -> None:
        if self._last_t_s is None:
            return
        for link in self.links:
            p = link.vehicle.pending_period_s
            if p is not None and p <= self._last_t_s:
                response = link.vehicle.take_period_response()
                assert response is not None
                link.channel.send(response)


class RealtimeDriver(_Driver):
    """Periods at a fixed wall-clock rate; vehicles answer TIMESYNC themselves.

    With `follow_telemetry`, a period starts as soon as every vehicle that sent its position
    during the last period has sent a newer one, so setpoints leave right after the telemetry
    they answer: a fleet that streams in step sets the loop's phase, and the latency from
    telemetry to setpoint is this process's work rather than a random part of a period. A
    period still starts no earlier than half a period after the last (a burst cannot tick
    twice) and no later than `slack` of a period after it was due (a lost frame costs a
    bounded wait); with nobody streaming, periods follow the clock alone.

    A period never starts before the event loop has read what the sockets hold: a loop behind
    its schedule would otherwise start every period at once, never await, and so never read
    (measured: the 11-aircraft triangle on PX4 SIH, its mission periods 32 ms apart on two cores
    beside 11 PX4s, read no frame for 3 s and lost every link). Reading a backlog takes
    at most one period of the clock, so a flood cannot stop the loop.
    """

    def __init__(
        self, links: Sequence[VehicleLink], clock: Clock, rate_hz: float = 50.0,
        follow_telemetry: bool = False, slack: float = 0.25,
    ) -> None:  # fmt: skip
        super().__init__(links)
        self.clock = clock
        self.period_s = 1.0 / rate_hz
        self.slack = slack
        self._next_s: float | None = None
        self._follow = follow_telemetry
        self._wake = asyncio.Event()
        self._seen: list[float | None] = [None] * len(self.links)  # position stamps last period
        self._streaming: list[int] = []  # indices of links that sent a position last period
        self._positions = 0  # position frames since the period started
        if follow_telemetry:
            for link in self.links:
                link.on_position = self._on_position

    def _on_position(self) -> None:
        # Look at every vehicle only once enough frames have come for all to be new.
        self._positions += 1
        if self._positions >= len(self._streaming):
            self._wake.set()

    async def next_period(self) -> float:
        if self._follow and self._next_s is not None:
            return await self._next_on_telemetry()
        now = self.clock.now_s()
        if self._next_s is not None and now < self._next_s:
            await asyncio.sleep(self._next_s - now)
        else:
            await self._read_the_sockets()
            if self._next_s is None or now - self._next_s > self.period_s:
                self._next_s = now  # the first period, or an overrun: skip, rather than burst
        self._next_s += self.period_s
        self._note_positions()
        return self.clock.now_s()

    async def _next_on_telemetry(self) -> float:
        assert self._next_s is not None
        due = self._next_s
        earliest = due - self.period_s / 2
        latest = due + self.slack * self.period_s if self._streaming else due
        if self.clock.now_s() >= latest:
            await self._read_the_sockets()
        while True:
            now = self.clock.now_s()
            arrived = bool(self._streaming) and self._positions >= len(self._streaming) and self._all_new()
            if now >= latest or (arrived and now >= earliest):
                break
            self._wake.clear()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._wake.wait(), (earliest if arrived else latest) - now)
        # The next period is due one period after this one started, unless we are behind.
        self._next_s = max(now, due - self.period_s / 2) + self.period_s
        self._note_positions()
        return now

    async def _read_the_sockets(self) -> None:
        """Turns of the event loop until one brings no frame (or a period has gone by)."""
        until_s = self.clock.now_s() + self.period_s
        before = self._frames_received()
        # A turn's reads run after this task resumes in it: each count is the turn before's.
        await asyncio.sleep(0)
        while self.clock.now_s() < until_s:
            await asyncio.sleep(0)
            now = self._frames_received()
            if now == before:
                return
            before = now

    def _frames_received(self) -> int:
        return sum(link.channel.frames_received for link in self.links)

    def _position_stamp(self, i: int) -> float | None:
        return self.links[i].vehicle.telemetry.pos_time_s

    def _all_new(self) -> bool:
        return all(self._position_stamp(i) != self._seen[i] for i in self._streaming)

    def _note_positions(self) -> None:
        self._positions = 0
        stamps = [self._position_stamp(i) for i in range(len(self.links))]
        self._streaming = [i for i, t in enumerate(stamps) if t is not None and t != self._seen[i]]
        self._seen = stamps
