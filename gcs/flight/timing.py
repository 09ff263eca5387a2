"""Wall-clock timing of the control loop, for benchmarks: off (None) unless a flight asks for it.

A `TickTiming` sees the loop through two hooks and nothing else:
- `tap(vehicle)` is a `FrameTap` for the vehicle's channel: it stamps the arrival of each
  LOCAL_POSITION_NED (the telemetry the formation computes from) and the departure of each
  SET_ATTITUDE_TARGET (the setpoint computed from it);
- `period(start_s, end_s, mission)` is called by the runner once per control period, with the
  stamps of the period's start (the driver released it) and end (setpoints and answers sent).

Latency is, per setpoint sent, the time since its vehicle's newest LOCAL_POSITION_NED arrived
(arrival is stamped when the frame has been decoded, i.e. after the socket read of its
datagram). A period misses its deadline when it ends more than one period after it started,
or when the driver skipped it (its start came more than 1.5 periods after the previous one).
Only mission periods (the formation computing) are counted. Stamps come from `now`, a wall
clock, whatever clock the flight itself runs on. `cpu` is the process's CPU clock (all its
threads: zenoh's and the sockets' too): its time from the first mission period's start to the
last one's end, per period, is what the process costs per control period (with the built-in
mock fleet in the same process, the fleet's share too).
"""

from __future__ import annotations

import time
from array import array
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gcs.mavlink import ids
from gcs.mavlink.channel import FrameTap

_TELEMETRY_ID = ids.MSG_ID_LOCAL_POSITION_NED
_SETPOINT_ID = 82  # SET_ATTITUDE_TARGET


def message_id(raw: bytes) -> int:
    """The message id from a MAVLink 2 (or 1) frame's header bytes."""
    if raw[0] == 0xFD:
        return raw[7] | raw[8] << 8 | raw[9] << 16
    return raw[5]


@dataclass(frozen=True)
class TimingReport:
    periods: int  # mission periods run
    duration_s: float  # from the first mission period's start to the last one's end
    rate_hz: float  # periods run per second of wall time
    missed_deadlines: int  # overran or skipped periods
    overruns: int
    skipped: int
    setpoints: int
    latency_median_ms: float | None
    latency_p99_ms: float | None
    latency_max_ms: float | None
    period_work_median_ms: float | None  # start → end of a period
    period_work_max_ms: float | None
    cpu_ms_per_period: float | None  # the process's CPU over the mission periods, per period

    def as_dict(self) -> dict[str, float | int | None]:
        return dict(self.__dict__)


class TickTiming:
    def __init__(
        self, period_s: float, now: Callable[[], float] = time.monotonic,
        cpu: Callable[[], float] = time.process_time,
    ) -> None:  # fmt: skip
        self.period_s = period_s
        self._now = now
        self._cpu = cpu
        self._cpu_first_s: float | None = None
        self._cpu_last_s = 0.0
        self._last_rx: dict[str, float] = {}
        self._latency_s = array("d")
        self._starts = array("d")
        self._ends = array("d")

    def tap(self, vehicle: str) -> FrameTap:
        last_rx, latency, now = self._last_rx, self._latency_s, self._now

        def on_frame(direction: Literal["rx", "tx"], _t_s: float, _sysid: int, raw: bytes) -> None:
            mid = message_id(raw)
            if direction == "rx":
                if mid == _TELEMETRY_ID:
                    last_rx[vehicle] = now()
            elif mid == _SETPOINT_ID and vehicle in last_rx:
                latency.append(now() - last_rx[vehicle])

        return on_frame

    def now_s(self) -> float:
        return self._now()

    def period(self, start_s: float, end_s: float, mission: bool) -> None:
        if mission:
            cpu_s = self._cpu()
            if self._cpu_first_s is None:  # the first period's own work is not counted, as its start
                self._cpu_first_s = cpu_s
            self._cpu_last_s = cpu_s
            self._starts.append(start_s)
            self._ends.append(end_s)

    def report(self) -> TimingReport:
        starts, ends = np.asarray(self._starts), np.asarray(self._ends)
        lat_ms = np.asarray(self._latency_s) * 1e3
        n = len(starts)
        work = ends - starts
        overruns = int(np.sum(work > self.period_s))
        gaps = np.diff(starts)
        skipped = int(np.sum(np.maximum(np.round(gaps / self.period_s) - 1, 0)[gaps > 1.5 * self.period_s]))
        duration = float(ends[-1] - starts[0]) if n else 0.0

        def stat(x: np.ndarray, q: float) -> float | None:
            return float(np.quantile(x, q)) if len(x) else None

        return TimingReport(
            periods=n,
            duration_s=duration,
            rate_hz=(n - 1) / float(starts[-1] - starts[0]) if n > 1 else 0.0,
            missed_deadlines=overruns + skipped,
            overruns=overruns,
            skipped=skipped,
            setpoints=len(lat_ms),
            latency_median_ms=stat(lat_ms, 0.5),
            latency_p99_ms=stat(lat_ms, 0.99),
            latency_max_ms=float(lat_ms.max()) if len(lat_ms) else None,
            period_work_median_ms=stat(work * 1e3, 0.5),
            period_work_max_ms=float(work.max() * 1e3) if n else None,
            cpu_ms_per_period=self._cpu_ms_per_period(n),
        )

    def _cpu_ms_per_period(self, n: int) -> float | None:
        if n < 2 or self._cpu_first_s is None:
            return None
        return (self._cpu_last_s - self._cpu_first_s) * 1e3 / (n - 1)


def compose_taps(*taps: FrameTap | None) -> FrameTap | None:
    """One tap calling each given one in order (None when none is given)."""
    present = [t for t in taps if t is not None]
    if not present:
        return None
    if len(present) == 1:
        return present[0]

    def both(direction: Literal["rx", "tx"], t_s: float, sysid: int, raw: bytes) -> None:
        for tap in present:
            tap(direction, t_s, sysid, raw)

    return both
