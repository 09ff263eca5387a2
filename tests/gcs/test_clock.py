import pytest

from gcs.clock import Clock, SimClock, WallClock


def test_sim_clock_moves_only_when_advanced():
    clock = SimClock()
    assert clock.now_s() == 0.0
    clock.advance_to(0.02)
    clock.advance_to(0.02)  # idempotent: a period may be announced twice
    assert clock.now_s() == 0.02


def test_sim_clock_refuses_to_go_back():
    clock = SimClock(start_s=1.0)
    with pytest.raises(ValueError, match="cannot go back"):
        clock.advance_to(0.5)
    assert clock.now_s() == 1.0


def test_wall_clock_is_monotonic_and_a_clock():
    clock: Clock = WallClock()
    a, b = clock.now_s(), clock.now_s()
    assert b >= a
