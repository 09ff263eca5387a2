"""Lost, reordered and duplicated frames from 8-bit sequence numbers: cases and properties."""

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gcs.mavlink.sequence import WINDOW, SequenceCounter


def counts(seqs):
    if not seqs:
        return 0, 0, 0
    c = SequenceCounter(seqs[0])
    for s in seqs[1:]:
        c.add(s)
    return c.lost, c.reordered, c.duplicated


def test_in_order_frames_count_nothing_across_the_wrap():
    assert counts([s & 0xFF for s in range(250, 850)]) == (0, 0, 0)


def test_a_gap_is_loss_and_a_late_frame_filling_it_takes_it_back():
    assert counts([0, 1, 4]) == (2, 0, 0)
    assert counts([0, 1, 4, 2]) == (1, 1, 0)
    assert counts([0, 1, 4, 3, 2]) == (0, 2, 0)


def test_pure_reordering_is_not_loss():
    """The old counter took a swapped pair's gap for loss: 1, 0 counted 254 lost frames back,
    then the next frame counted 0 -> 2 as one more."""
    assert counts([1, 0, 2, 4, 3, 5]) == (0, 2, 0)
    swapped = [s ^ 1 for s in range(10_000)]  # every pair swapped: 1, 0, 3, 2, ...
    assert counts([s & 0xFF for s in swapped]) == (0, 5_000, 0)


def test_repeats_are_duplicates_whether_of_the_newest_or_of_a_late_frame():
    assert counts([0, 1, 1, 2]) == (0, 0, 1)
    assert counts([0, 2, 1, 1, 2, 0]) == (0, 1, 3)


def test_wrap_around_255_to_0():
    assert counts([254, 255, 0, 1]) == (0, 0, 0)
    assert counts([254, 0, 255, 1]) == (0, 1, 0)
    assert counts([250, 3]) == (8, 0, 0)  # 251..255, 0..2
    assert counts([255, 0, 0, 255]) == (0, 0, 2)


def test_frames_older_than_the_first_widen_the_range():
    assert counts([5, 3, 4]) == (0, 2, 0)
    assert counts([5, 2]) == (2, 1, 0)  # 3 and 4 are holes now
    assert counts([5, 2, 3]) == (1, 2, 0)
    assert counts([1, 0, 255]) == (0, 2, 0)  # older across the wrap


def test_the_window_edge():
    top = WINDOW - 1
    assert counts([top, 0]) == (top - 1, 1, 0)  # WINDOW - 1 behind: still late
    assert counts([0, top, 1]) == (top - 2, 1, 0)
    # One more behind is read as a step ahead (8-bit numbers cannot tell them apart): the
    # WINDOW numbers skipped, then 255 - WINDOW more.
    assert counts([0, WINDOW + 1, 1]) == (255, 0, 0)


def test_a_hole_that_slides_out_of_the_window_stays_lost():
    seqs = [0] + list(range(2, 2 + 2 * WINDOW))
    assert counts(seqs) == (1, 0, 0)
    assert counts([*seqs, 2 * WINDOW]) == (1, 0, 1)


def test_a_burst_of_loss_up_to_the_largest_step_ahead():
    ahead = 256 - WINDOW
    assert counts([0, ahead, ahead + 1]) == (ahead - 1, 0, 0)


@st.composite
def deliveries(draw):
    """A sender's frames 0..n-1 (first number `start`), each dropped, sent once or twice, each
    copy delayed by up to `depth` frames (< WINDOW); returns the unwrapped numbers in arrival
    order."""
    start = draw(st.integers(0, 255))
    depth = draw(st.integers(0, WINDOW - 1))
    plan = draw(
        st.lists(
            st.tuples(st.sampled_from((1, 0, 2)), st.integers(0, depth), st.integers(0, depth)),
            max_size=700,
        )
    )
    copies = []
    for i, (n, *delays) in enumerate(plan):
        copies += [(i + delay, len(copies), i) for delay in delays[:n]]
    return [start + i for *_, i in sorted(copies)]


def truth(arrivals):
    """(lost, reordered, duplicated) by their definitions, on the unwrapped numbers."""
    if not arrivals:
        return 0, 0, 0
    got = set(arrivals)
    lost = max(arrivals) - min(arrivals) + 1 - len(got)
    seen, newest, reordered = set(), None, 0
    for s in arrivals:
        if s not in seen:
            reordered += newest is not None and s < newest
            seen.add(s)
        newest = s if newest is None else max(newest, s)
    return lost, reordered, len(arrivals) - len(got)


def max_step_ahead(arrivals):
    newest, step = None, 0
    for s in arrivals:
        if newest is not None and s > newest:
            step = max(step, s - newest)
        newest = s if newest is None else max(newest, s)
    return step


@settings(max_examples=300, deadline=None)
@given(deliveries())
def test_counts_equal_the_truth_for_any_delivery_within_the_window(arrivals):
    assume(max_step_ahead(arrivals) <= 256 - WINDOW)  # a longer burst of loss is unknowable
    assert counts([s & 0xFF for s in arrivals]) == truth(arrivals)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 255), st.lists(st.integers(0, WINDOW - 1), max_size=700))
def test_reordering_alone_loses_and_duplicates_nothing(start, delays):
    order = sorted((i + d, i) for i, d in enumerate(delays))
    arrivals = [start + i for _, i in order]
    lost, reordered, duplicated = counts([s & 0xFF for s in arrivals])
    assert (lost, duplicated) == (0, 0)
    assert reordered == truth(arrivals)[1]
