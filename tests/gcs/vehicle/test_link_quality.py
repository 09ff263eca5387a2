"""Link quality over a window, with hysteresis, from a link's running frame totals."""

import pytest

from gcs.mission.model import LinkConfig
from gcs.vehicle.link_quality import LinkQuality

CONFIG = LinkConfig(degraded_below=0.7, quality_window_s=2.0)


def feed(q, t0, seconds, loss, rate_hz=50, totals=(0, 0)):
    """Frames at `rate_hz`, a fraction `loss` of them lost; returns the changes and the totals."""
    got, missed = totals
    changes = []
    for k in range(int(seconds * rate_hz)):
        t = t0 + k / rate_hz
        got, missed = got + 1, missed + 0  # keep integers exact: lose every n-th frame
        if loss and (k % round(1 / loss)) == 0:
            got, missed = got - 1, missed + 1
        change = q.update(t, got, missed)
        if change is not None:
            changes.append((round(t, 2), change.degraded, round(change.quality, 2)))
    return changes, (got, missed)


def test_a_clean_link_is_never_degraded():
    q = LinkQuality(CONFIG)
    changes, _ = feed(q, 0.0, 10.0, 0.0)
    assert changes == [] and q.quality == 1.0 and q.degraded_s == 0.0


def test_no_verdict_before_a_whole_window():
    q = LinkQuality(CONFIG)
    feed(q, 0.0, 1.0, 0.5)
    assert q.quality is None and not q.degraded


def test_half_the_frames_lost_is_degraded_until_the_link_recovers():
    q = LinkQuality(CONFIG)
    _, totals = feed(q, 0.0, 3.0, 0.0)
    bad, totals = feed(q, 3.0, 5.0, 0.5, totals=totals)
    assert [c[1] for c in bad] == [True] and bad[0][2] < 0.7
    good, _ = feed(q, 8.0, 5.0, 0.0, totals=totals)
    assert [c[1] for c in good] == [False] and good[0][2] >= 0.75
    assert q.min_quality == pytest.approx(0.5, abs=0.02)
    assert 4.0 < q.degraded_s < 7.0


def test_a_fifth_lost_is_not_degraded_at_the_default_threshold():
    q = LinkQuality(LinkConfig())
    changes, _ = feed(q, 0.0, 10.0, 0.2)
    assert changes == [] and q.quality == pytest.approx(0.8, abs=0.02)
