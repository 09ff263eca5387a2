"""A vehicle's clock and its link's latency, from TIMESYNC round trips (as PX4 and MAVSDK do).

We send TIMESYNC(tc1 = 0, ts1 = our time T1); the autopilot answers with tc1 = its own time Tv
and ts1 = T1, and the answer arrives at T2. With the two legs of the trip equal, the vehicle's
clock is ahead of ours by Tv − (T1 + T2) / 2 and a frame takes (T2 − T1) / 2 to arrive. Jitter and
queueing make legs unequal; the round trip with the least delay is the one least distorted
(NTP's clock filter), so the clock offset is that sample's, over the last `window` answers; the
latency a frame usually sees is half the median round trip. A
vehicle's clock does not jump without a reboot, so a sample whose offset disagrees with the
estimate by more than `reset_s` over `reset_after` answers in a row is a new clock, not noise.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class ClockSample:
    round_trip_s: float
    offset_s: float  # vehicle clock minus ours


class ClockSync:
    """Estimates `offset_s` (vehicle − ground station) and `latency_s` (one way) from round trips."""

    def __init__(self, window: int = 16, reset_s: float = 1.0, reset_after: int = 3) -> None:
        self._samples: deque[ClockSample] = deque(maxlen=window)
        self._outstanding: deque[int] = deque(maxlen=8)  # our T1s not yet answered, ns
        self._reset_s = reset_s
        self._reset_after = reset_after
        self._disagreeing = 0
        self.answers = 0

    @property
    def synced(self) -> bool:
        return bool(self._samples)

    def request(self, now_s: float) -> int:
        """The ts1 (ns, non-zero) of a TIMESYNC request sent now; the answer will echo it."""
        ts1 = max(1, round(now_s * 1e9))
        self._outstanding.append(ts1)
        return ts1

    def on_answer(self, tc1_ns: int, ts1_ns: int, now_s: float) -> bool:
        """An answer (tc1 ≠ 0) arrived now; False if it answers no request of ours."""
        if ts1_ns not in self._outstanding:
            return False
        self._outstanding.remove(ts1_ns)
        sent_s = ts1_ns / 1e9
        sample = ClockSample(now_s - sent_s, tc1_ns / 1e9 - (sent_s + now_s) / 2.0)
        if self._samples and abs(sample.offset_s - self.offset_s) > self._reset_s:
            self._disagreeing += 1
            if self._disagreeing < self._reset_after:
                return True
            self._samples.clear()  # the vehicle rebooted: its clock started again
        self._disagreeing = 0
        self._samples.append(sample)
        self.answers += 1
        return True

    @property
    def _best(self) -> ClockSample:
        return min(self._samples, key=lambda s: s.round_trip_s)

    @property
    def offset_s(self) -> float:
        return self._best.offset_s if self._samples else 0.0

    @property
    def latency_s(self) -> float:
        """One way, as a frame usually takes it: half the median round trip (jitter included)."""
        if not self._samples:
            return 0.0
        trips = sorted(s.round_trip_s for s in self._samples)
        return trips[len(trips) // 2] / 2.0

    def to_local_s(self, vehicle_stamp_s: float) -> float:
        """A vehicle stamp on our clock."""
        return vehicle_stamp_s - self.offset_s
