"""Telemetry too old to fly on: who is flying on a view of itself older than the mission's
`[safety] stale_telemetry_s`.

A position sample's age is our clock now minus its autopilot stamp on our clock (the clock
sync's mapping), so it grows when the link stops delivering (an outage one way) and when the
ground station stops reading (a stalled process: the backlog then comes in a burst, oldest
first). On real PX4 both left the ground station commanding from samples seconds old as if
current: 13-90 m/s² and aircraft 15-35 m off (docs/safety.md). The loop brakes each stale
aircraft on its autopilot's own estimate and holds the reference while any is stale, so the
formation waits rather than running on without it; it flies the law again the period its
telemetry is fresh.

Pure bookkeeping: the loop acts, logs and records (`gcs.flight.loop`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

STALE_HOLD = "stale telemetry"  # the reference's hold reason (gcs.control.reference)


@dataclass
class _Spells:
    periods: int = 0  # control periods braked
    spells: int = 0
    longest_s: float = 0.0
    oldest_age_s: float = 0.0


@dataclass(frozen=True)
class StaleChange:
    became_stale: dict[str, float] = field(default_factory=dict)  # name: the sample's age (s)
    fresh_again: dict[str, float] = field(default_factory=dict)  # name: how long it was stale (s)


class StaleTelemetryWatch:
    def __init__(self, stale_after_s: float) -> None:
        if not stale_after_s > 0:
            raise ValueError(f"stale_after_s: expected a time in seconds > 0, got {stale_after_s!r}")
        self.stale_after_s = stale_after_s
        self._since: dict[str, float] = {}  # the stale now: since when (our clock, s)
        self._spells: dict[str, _Spells] = {}
        self._last_s = 0.0  # the latest check: a spell still open at the end lasted until then

    @property
    def stale(self) -> tuple[str, ...]:
        return tuple(self._since)

    def check(self, t_s: float, ages_s: dict[str, float]) -> StaleChange:
        """`ages_s`: the age of each flying aircraft's newest position at `t_s`. An aircraft
        that is no longer flying (landing, lost) ends its spell too."""
        change = StaleChange()
        self._last_s = t_s
        for name, age in ages_s.items():
            if age > self.stale_after_s:
                spells = self._spells.setdefault(name, _Spells())
                spells.periods += 1
                spells.oldest_age_s = max(spells.oldest_age_s, age)
                if name not in self._since:
                    self._since[name] = t_s
                    spells.spells += 1
                    change.became_stale[name] = age
        for name, since in list(self._since.items()):
            if ages_s.get(name, 0.0) <= self.stale_after_s:
                del self._since[name]
                self._spells[name].longest_s = max(self._spells[name].longest_s, t_s - since)
                change.fresh_again[name] = t_s - since
        return change

    def summary(self) -> dict[str, dict[str, float | int]]:
        """Per aircraft that was ever stale: periods braked, spells, the longest (one still open
        counted to the latest check), the oldest sample."""
        longest = {n: max(s.longest_s, self._last_s - self._since.get(n, self._last_s))
                   for n, s in self._spells.items()}  # fmt: skip
        return {
            n: {"periods": s.periods, "spells": s.spells, "longest_s": round(longest[n], 3),
                "oldest_age_s": round(s.oldest_age_s, 3)}
            for n, s in self._spells.items()
        }  # fmt: skip
