"""Lost, reordered and duplicated frames of one MAVLink sender, from its 8-bit sequence numbers.

Each sending component numbers its frames 0..255 and wraps, so a number is read relative to
the highest one seen so far (`top`): up to `WINDOW` - 1 behind it is a late frame, anything
else is ahead of it (a forward step of up to 256 - `WINDOW`). A bitmap over the `WINDOW`
numbers up to `top` says which have arrived. The rule:

- ahead by d: the d - 1 numbers skipped are counted lost now, as holes in the window;
- behind, its number not yet received: reordered, and the hole it fills is un-counted as lost;
- its number already received (top included): duplicated;
- a hole that slides out of the window stays lost (nothing can fill it any more).

The first frame has nothing before it: a late frame older than every frame so far is reordered
and widens the range, the numbers between it and the range's old start becoming holes. So
at any time `lost` is the numbers between the oldest and the newest received that have not
arrived (a frame still on its way counts until it comes), `reordered` the frames that came
after a newer one, `duplicated` the extra copies. What it cannot tell, as no 8-bit counter
can: a frame more than `WINDOW` - 1 late, or a step ahead of more than 256 - `WINDOW`, is
read as the other one (e.g. after a burst of 200 lost frames the next 55 look late); a sender that
restarts its numbering shows as one step of either kind.
"""

from __future__ import annotations

# Reordering up to 63 frames deep, loss bursts up to 191 frames: jitter of tens of ms moves a
# frame a few places in a vehicle's few hundred frames a second; a longer outage is likelier.
WINDOW = 64
_AHEAD = 256 - WINDOW  # the largest forward step
_MASK = (1 << WINDOW) - 1


class SequenceCounter:
    """The counts of one (sysid, compid); `add` runs once per received frame, so it is a few
    integer operations and no allocation."""

    __slots__ = ("_seen", "_span", "_top", "duplicated", "lost", "reordered")

    def __init__(self, first_seq: int) -> None:
        """Starts at the sender's first frame received, numbered `first_seq`."""
        self._top = first_seq  # the highest sequence number seen, 0..255
        self._seen = 1  # bit i: number top - i has arrived (i < WINDOW)
        self._span = 1  # the range seen so far: the span numbers up to top (it only grows)
        self.lost = 0
        self.reordered = 0
        self.duplicated = 0

    def add(self, seq: int) -> None:
        """Count one more received frame, numbered `seq` (0..255)."""
        ahead = (seq - self._top) & 0xFF
        if ahead == 1:  # in order: most frames, so the shortest path
            self._seen = ((self._seen << 1) | 1) & _MASK
            self._top = seq
            self._span += 1
            return
        if 0 < ahead <= _AHEAD:
            self.lost += ahead - 1
            self._seen = ((self._seen << ahead) | 1) & _MASK
            self._top = seq
            self._span += ahead
            return
        behind = (self._top - seq) & 0xFF  # 0 (top itself) .. WINDOW - 1
        bit = 1 << behind
        if self._seen & bit:
            self.duplicated += 1
            return
        self._seen |= bit
        self.reordered += 1
        if behind < self._span:
            self.lost -= 1  # it filled a hole
        else:  # older than anything so far: the numbers in between are holes now
            self.lost += behind - self._span
            self._span = behind + 1
