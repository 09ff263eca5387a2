"""The time line a state's stamp travels on between processes (docs/bus.md, "Stamps").

Inside a process every stamp is on the flight's clock. In lockstep that is the simulator's
time, which every agent's clock follows, so stamps travel as they are. In real time it is the
process's monotonic clock, whose origin is its own machine's boot: two companion computers'
stamps would differ by hours, and every neighbour would look stale (or fresh forever). So in
real time a stamp goes on the wire in UTC and comes off it on the receiver's clock; what is
left between two machines is their clocks' disagreement (NTP: a few ms on a LAN, PTP: µs).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

from gcs.clock import Clock


class WireTime(Protocol):
    def to_wire(self, t_s: float) -> float: ...

    def from_wire(self, t_s: float) -> float: ...


class SharedClock:
    """Every process's flight clock is the same time line (lockstep: simulated time)."""

    def to_wire(self, t_s: float) -> float:
        return t_s

    def from_wire(self, t_s: float) -> float:
        return t_s


class UtcOnTheWire:
    """Real time: the flight clock's time of a stamp, as UTC seconds, and back. The offset is
    taken at each conversion, so a clock slewed by NTP is followed; a stepped one shifts every
    stamp in flight by the step."""

    def __init__(self, clock: Clock, utc_s: Callable[[], float] = time.time) -> None:
        self._clock = clock
        self._utc_s = utc_s

    def _offset_s(self) -> float:
        return self._utc_s() - self._clock.now_s()

    def to_wire(self, t_s: float) -> float:
        return t_s + self._offset_s()

    def from_wire(self, t_s: float) -> float:
        return t_s - self._offset_s()


def wire_time_for(lockstep: bool, clock: Clock) -> WireTime:
    """The wire's time line for a flight on `clock`: simulated time as it is, else UTC."""
    return SharedClock() if lockstep else UtcOnTheWire(clock)
