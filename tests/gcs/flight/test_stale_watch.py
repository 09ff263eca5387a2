"""gcs.flight.stale_watch: who flies on telemetry too old, and the spells' bookkeeping."""

import pytest

from gcs.flight.stale_watch import StaleTelemetryWatch


def test_older_than_the_bound_is_stale_until_fresh_again_with_its_spell_counted():
    watch = StaleTelemetryWatch(0.5)
    assert watch.check(0.0, {"l0": 0.02, "f1": 0.5}).became_stale == {}  # at the bound: not stale
    change = watch.check(0.02, {"l0": 0.54, "f1": 0.02})
    assert change.became_stale == {"l0": 0.54} and change.fresh_again == {}
    assert watch.stale == ("l0",)
    assert watch.check(0.04, {"l0": 0.56, "f1": 0.02}).became_stale == {}  # named once a spell
    change = watch.check(0.30, {"l0": 0.01, "f1": 0.02})
    assert change.fresh_again == {"l0": pytest.approx(0.28)} and watch.stale == ()
    assert watch.summary() == {"l0": {"periods": 2, "spells": 1, "longest_s": 0.28, "oldest_age_s": 0.56}}


def test_an_aircraft_that_stops_flying_ends_its_spell():
    watch = StaleTelemetryWatch(0.5)
    watch.check(1.0, {"f1": 2.0})
    assert watch.check(1.5, {}).fresh_again == {"f1": 0.5} and watch.stale == ()


def test_a_second_spell_is_counted_and_the_longest_kept():
    watch = StaleTelemetryWatch(0.1)
    for t, age in ((0.0, 0.2), (0.5, 0.0), (1.0, 0.3), (1.1, 0.4), (1.2, 0.0)):
        watch.check(t, {"l1": age})
    assert watch.summary()["l1"] == {"periods": 3, "spells": 2, "longest_s": 0.5, "oldest_age_s": 0.4}


@pytest.mark.parametrize("bound", [0.0, -1.0, float("nan")])
def test_a_bound_that_is_not_a_positive_time_is_refused(bound):
    with pytest.raises(ValueError, match="stale_after_s"):
        StaleTelemetryWatch(bound)


def test_a_spell_still_open_at_the_end_counts_to_the_latest_check():
    # the 11 PX4 SIH aircraft lost while braked showed a longest spell of 0.00 s (2026-12-17)
    watch = StaleTelemetryWatch(0.5)
    watch.check(1.0, {"l3": 0.6})
    watch.check(2.5, {"l3": 2.1})
    assert watch.summary()["l3"]["longest_s"] == 1.5
