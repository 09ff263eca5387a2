"""A vehicle's clock and its link's latency, from TIMESYNC round trips (as PX4 and MAVSDK do).

We send TIMESYNC(tc1 = 0, ts1 = our time T1); the autopilot answers with tc1 = its own time Tv
and ts1 = T1, and the answer arrives at T2. With the two legs of the trip equal, the vehicle's
clock is ahead of ours by Tv − (T1 + T2) / 2 and a frame takes (T2 − T1) / 2 to arrive. Jitter and
queueing make legs unequal; the round trip with the least delay is the one least distorted
(NTP's clock filter). Clocks also run at different rates, and PX4 SIH's rate wanders: 0.98 of
the wall clock on a quiet machine, 0.82-0.97 on a loaded one, changing every few seconds
(2026-12-17). So the offset is a line through the answers whose round trip is within
`rtt_slack_s` of the fastest (or, with fewer than three such over `MIN_FIT_SPAN_S`, the better
half of the window), over the last `window` answers (1.6 s at `VehicleConfig.timesync_period_s`),
evaluated now; the latency a frame usually sees is half the median round trip. A
vehicle's clock does not jump without a reboot, so a sample whose offset disagrees with the
estimate by more than `reset_s` over `reset_after` answers in a row is a new clock, not noise.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

MIN_FIT_SPAN_S = 0.5  # answers closer together than this cannot tell a rate from their noise


@dataclass(frozen=True)
class ClockSample:
    round_trip_s: float
    offset_s: float  # vehicle clock minus ours
    at_s: float  # our clock, mid-trip


class ClockSync:
    """Estimates `offset_s` (vehicle − ground station) and `latency_s` (one way) from round trips."""

    def __init__(
        self, window: int = 16, reset_s: float = 1.0, reset_after: int = 3, rtt_slack_s: float = 0.002
    ) -> None:
        self._samples: deque[ClockSample] = deque(maxlen=window)
        self._rtt_slack_s = rtt_slack_s
        self._fit: tuple[float, float] = (0.0, 0.0)  # offset = a + b (t − t_ref), t_ref below
        self._t_ref = 0.0
        self._latency_s = 0.0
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
        mid_s = (sent_s + now_s) / 2.0
        sample = ClockSample(now_s - sent_s, tc1_ns / 1e9 - mid_s, mid_s)
        if self._samples and abs(sample.offset_s - self.offset_at(mid_s)) > self._reset_s:
            self._disagreeing += 1
            if self._disagreeing < self._reset_after:
                return True
            self._samples.clear()  # the vehicle rebooted: its clock started again
        self._disagreeing = 0
        self._samples.append(sample)
        self.answers += 1
        self._refit()
        return True

    def _refit(self) -> None:
        trips = sorted(s.round_trip_s for s in self._samples)
        self._latency_s = trips[len(trips) // 2] / 2.0  # read every tick: computed per answer
        fastest = trips[0]
        good = [s for s in self._samples if s.round_trip_s <= fastest + self._rtt_slack_s]
        if not _shows_a_rate(good):
            # Too few clean answers to see a rate: the better half of the window, noisier but
            # rate-aware (PX4 SIH's clock ran 3-18 % slow, changing every few seconds: an
            # offset alone was 0.2 s wrong within the window, 2026-12-17)
            good = [s for s in self._samples if s.round_trip_s <= trips[(len(trips) - 1) // 2]]
        best = min(good, key=lambda s: s.round_trip_s)
        self._fit, self._t_ref = (best.offset_s, 0.0), best.at_s
        if not _shows_a_rate(good):
            return
        t_ref = good[-1].at_s
        t = [s.at_s - t_ref for s in good]
        y = [s.offset_s for s in good]
        n, st, sy = len(t), sum(t), sum(y)
        stt, sty = sum(x * x for x in t), sum(x * v for x, v in zip(t, y, strict=True))
        rate = (n * sty - st * sy) / (n * stt - st * st)
        if abs(rate) * (t[-1] - t[0]) < max(s.round_trip_s for s in good):
            return  # a drift smaller than the answers can resolve is noise: fitting it would extrapolate it
        self._fit, self._t_ref = ((sy - rate * st) / n, rate), t_ref

    def offset_at(self, t_s: float) -> float:
        """The vehicle's clock minus ours at our time t."""
        if not self._samples:
            return 0.0
        a, b = self._fit
        return a + b * (t_s - self._t_ref)

    @property
    def offset_s(self) -> float:
        """At the latest answer."""
        return self.offset_at(self._samples[-1].at_s) if self._samples else 0.0

    @property
    def latency_s(self) -> float:
        """One way, as a frame usually takes it: half the median round trip (jitter included)."""
        return self._latency_s

    def to_local_s(self, vehicle_stamp_s: float) -> float:
        """A vehicle stamp on our clock (the offset taken where the stamp falls)."""
        guess = vehicle_stamp_s - self.offset_s
        return vehicle_stamp_s - self.offset_at(guess)


def _shows_a_rate(samples: list[ClockSample]) -> bool:
    """Enough answers, far enough apart, for a line through them to mean a rate."""
    return len(samples) >= 3 and samples[-1].at_s - samples[0].at_s >= MIN_FIT_SPAN_S
