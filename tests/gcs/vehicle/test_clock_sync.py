"""TIMESYNC clock sync against a simulated vehicle clock and an asymmetric, jittery link."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.vehicle.clock_sync import ClockSync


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
