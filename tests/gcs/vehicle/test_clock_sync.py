"""TIMESYNC clock sync against a simulated vehicle clock and an asymmetric, jittery link."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.vehicle.clock_sync import ClockSync
from gcs.vehicle.config import VehicleConfig


def exchange(sync, now_s, offset_s, up_s, down_s):
    ts1 = sync.request(now_s)
    tc1 = round((now_s + up_s + offset_s) * 1e9)  # the vehicle's clock when it answers
    return sync.on_answer(tc1, ts1, now_s + up_s + down_s)


@settings(max_examples=25, deadline=None)
@given(st.floats(-100.0, 100.0), st.floats(0.0, 0.08), st.floats(0.0, 0.02), st.integers(0, 1000))
def test_offset_and_latency_within_the_fastest_round_trips_asymmetry(offset, latency, jitter, seed):
    rng = np.random.default_rng(seed)
    sync = ClockSync()
    for k in range(16):
        up, down = latency + rng.uniform(0, jitter), latency + rng.uniform(0, jitter)
        assert exchange(sync, 10.0 + 0.5 * k, offset, up, down)
    assert sync.offset_s == pytest.approx(offset, abs=jitter / 2 + 1e-6)
    assert sync.latency_s == pytest.approx(latency, abs=jitter + 1e-6)


def test_a_queued_outlier_does_not_move_the_estimate():
    sync = ClockSync()
    for k in range(5):
        exchange(sync, float(k), 3.0, 0.01, 0.01)
    exchange(sync, 6.0, 3.0, 0.01, 0.4)  # one answer stuck in a queue for 0.4 s
    assert sync.offset_s == pytest.approx(3.0, abs=1e-6)
    assert sync.latency_s == pytest.approx(0.01, abs=1e-6)
    assert sync.to_local_s(3.0 + 7.0) == pytest.approx(7.0, abs=1e-6)


def test_answers_to_someone_elses_request_are_ignored():
    sync = ClockSync()
    assert not sync.on_answer(5_000_000_000, 123, 1.0)
    assert not sync.synced and sync.offset_s == 0.0


def test_a_reboot_is_a_new_clock_after_three_answers_that_agree():
    sync = ClockSync()
    for k in range(5):
        exchange(sync, float(k), 50.0, 0.01, 0.01)
    for k in range(2):
        exchange(sync, 10.0 + k, -9.0, 0.01, 0.01)  # its clock restarted near zero
    assert sync.offset_s == pytest.approx(50.0, abs=1e-6)
    exchange(sync, 12.0, -9.0, 0.01, 0.01)
    assert sync.offset_s == pytest.approx(-9.0, abs=1e-6)


def test_a_clock_that_runs_slow_is_followed_not_averaged():
    # PX4 SIH's clock ran 2.3 % slower than the wall clock: 0.18 s over 16 answers at 2 Hz
    rng = np.random.default_rng(5)
    sync, rate, t = ClockSync(), 1.0 - 0.023, 100.0
    for _ in range(16):
        up, down = 0.001 + rng.uniform(0, 0.003), 0.001 + rng.uniform(0, 0.003)
        ts1 = sync.request(t)
        sync.on_answer(round(((t + up) * rate + 7.0) * 1e9), ts1, t + up + down)
        t += 0.5
    stamp_now = t * rate + 7.0  # a sample the vehicle stamps now
    assert sync.to_local_s(stamp_now) == pytest.approx(t, abs=0.005)


class SihClock:
    """A vehicle clock that runs slow at a rate that changes every few seconds, as PX4 SIH's did
    on a loaded 2-core machine (0.82-0.97 of ours, from the TIMESYNC answers of a failed CI
    flight, 2026-12-17), on a link whose round trips were 1-21 ms (10-90 %), with a queued
    straggler now and then (up to 110 ms)."""

    def __init__(self, seed: int, duration_s: float = 60.0, step_s: float = 0.001) -> None:
        self.rng = np.random.default_rng(seed)
        segments = int(duration_s / 2.5) + 1
        rates = np.repeat(self.rng.uniform(0.82, 0.97, segments), round(2.5 / step_s))
        self.t = np.arange(len(rates)) * step_s
        self.tau = 30.0 + np.concatenate([[0.0], np.cumsum(rates[:-1]) * step_s])

    def at(self, t_s: float) -> float:
        return float(np.interp(t_s, self.t, self.tau))

    def leg_s(self) -> float:
        queued = self.rng.uniform(0.005, 0.05) if self.rng.random() < 0.1 else 0.0
        return 0.0005 + self.rng.exponential(0.0025) + queued


def mapping_errors(period_s: float, seed: int) -> np.ndarray:
    """|our time of a vehicle stamp − the truth| for stamps taken at 42 Hz, after 10 s."""
    clock, sync, errors = SihClock(seed), ClockSync(), []
    t = 0.0
    while t < 55.0:
        up, down = clock.leg_s(), clock.leg_s()
        ts1 = sync.request(t)
        sync.on_answer(round(clock.at(t + up) * 1e9), ts1, t + up + down)
        for stamp_t in np.arange(t + up + down, t + period_s, 1 / 42):
            if stamp_t > 10.0:
                errors.append(abs(sync.to_local_s(clock.at(stamp_t)) - stamp_t))
        t += period_s
    return np.array(errors)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_clock_whose_rate_wanders_maps_stamps_to_within_a_few_periods(seed):
    """A stamp mapped d off puts its aircraft d off in time in the figures of merit (1 m/s: d
    metres). Before (answers at 2 Hz, an offset alone from the one fastest answer when fewer
    than three were within 2 ms of it) the 99th percentile was 0.65-0.78 s here, and the
    recorded flight's sample ages reached 1.5 s; at 10 Hz with that fallback, 0.19-0.20 s."""
    errors = mapping_errors(VehicleConfig("l0", (0.0, 0.0, 0.0)).timesync_period_s, seed)
    shown = np.percentile(errors, [50, 90, 99, 100])
    assert np.median(errors) < 0.005 and np.percentile(errors, 99) < 0.06, shown  # 3 control periods
