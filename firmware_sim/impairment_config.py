"""Typed, frozen configuration of the seeded link impairments (docs/firmware_sim.md, "Impairments").

`ImpairmentConfig` is one direction of one vehicle's links; `LinkImpairment` is what the command
lines set: one impairment on every vehicle, on what they send ("down"), receive ("up") or both.
Values are checked here, once, so every deeper layer can trust them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from firmware_sim.config import VehicleConfig

LinkDirection = Literal["both", "down", "up"]
LINK_DIRECTIONS: tuple[LinkDirection, ...] = ("both", "down", "up")


class ImpairmentError(ValueError):
    """A bad impairment value; `key` is the config field, so each front end names its own option."""

    def __init__(self, key: str, expected: str, value: object) -> None:
        super().__init__(f"{key}: expected {expected}, got {value!r}")
        self.key, self.expected, self.value = key, expected, value


def _check(key: str, value: float, ok: bool, expected: str) -> None:
    if not ok or math.isnan(value):
        raise ImpairmentError(key, expected, value)


@dataclass(frozen=True)
class ImpairmentConfig:
    """Seeded impairments of one direction of a vehicle's links.

    loss_prob is the long-run fraction of datagrams lost; burst_len the mean number of datagrams
    lost in a row: 1 gives independent losses, above 1 losses come in bursts (a Gilbert–Elliott
    chain, `mavlink.burst_loss`). Each datagram is delayed by latency_ms plus a uniform jitter in
    [0, jitter_ms], duplicated with duplicate_prob, and held back behind the next one with
    reorder_prob. outages_s lists (start, end) windows of simulated seconds in which everything is
    lost (a cut link).
    """

    loss_prob: float = 0.0
    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    duplicate_prob: float = 0.0
    burst_len: float = 1.0
    reorder_prob: float = 0.0
    outages_s: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        loss = self.loss_prob
        _check("loss_prob", loss, 0.0 <= loss < 1.0, "a probability in [0, 1)")
        for key in ("latency_ms", "jitter_ms"):
            value = getattr(self, key)
            _check(key, value, 0.0 <= value < math.inf, "a finite delay ≥ 0 ms")
        for key in ("duplicate_prob", "reorder_prob"):
            value = getattr(self, key)
            _check(key, value, 0.0 <= value <= 1.0, "a probability in [0, 1]")
        _check("burst_len", self.burst_len, 1.0 <= self.burst_len < math.inf, "a mean burst length ≥ 1")
        # Bursts of mean length B at loss rate P need P/((1 - P)·B) ≤ 1 (p_good_to_bad).
        shortest = loss / (1.0 - loss)
        if self.burst_len > 1.0 and self.burst_len < shortest:
            raise ImpairmentError(
                "burst_len", f"1 or at least loss/(1 - loss) = {shortest:.3g}", self.burst_len
            )
        for window in self.outages_s:
            start, end = window
            if not 0.0 <= start < end < math.inf:
                raise ImpairmentError("outages_s", "(start, end) windows with 0 ≤ start < end", window)

    @property
    def is_clean(self) -> bool:
        return not (
            self.loss_prob
            or self.latency_ms
            or self.jitter_ms
            or self.duplicate_prob
            or self.reorder_prob
            or self.outages_s
        )

    def describe(self) -> str:
        """The fields that differ from a clean link, as `key=value` (recordings, logs)."""
        clean = ImpairmentConfig()
        changed = [
            f"{f.name}={getattr(self, f.name)!r}"
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(clean, f.name)
        ]
        return ", ".join(changed) or "none"


@dataclass(frozen=True)
class LinkImpairment:
    """One impairment on every vehicle's links: "down" is what the vehicles send (telemetry,
    ACKs), "up" what they receive (the ground station's setpoints and commands)."""

    impairment: ImpairmentConfig
    direction: LinkDirection = "both"

    def __post_init__(self) -> None:
        if self.direction not in LINK_DIRECTIONS:
            raise ImpairmentError("direction", "both, down or up", self.direction)

    def applied_to(self, vehicle: VehicleConfig) -> VehicleConfig:
        """The vehicle with this impairment in its direction(s); the other one is left as it was."""
        changes: dict[str, ImpairmentConfig] = {}
        if self.direction in ("both", "down"):
            changes["impairment"] = self.impairment
        if self.direction in ("both", "up"):
            changes["uplink_impairment"] = self.impairment
        return dataclasses.replace(vehicle, **changes)  # type: ignore[arg-type]

    def describe(self) -> str:
        return f"{self.direction}: {self.impairment.describe()}"


def link_impairment(
    direction: str | None = None,
    *,
    loss: float | None = None,
    burst_len: float | None = None,
    latency_ms: float | None = None,
    jitter_ms: float | None = None,
    duplicate: float | None = None,
    reorder: float | None = None,
    default_direction: LinkDirection = "both",
) -> LinkImpairment | None:
    """The command lines' impairment options, parsed once; None when no value was given.
    Raises ImpairmentError naming the field, which each command line turns into its option."""
    values = {
        "loss_prob": loss,
        "burst_len": burst_len,
        "latency_ms": latency_ms,
        "jitter_ms": jitter_ms,
        "duplicate_prob": duplicate,
        "reorder_prob": reorder,
    }
    if direction is not None and direction not in LINK_DIRECTIONS:
        raise ImpairmentError("direction", "both, down or up", direction)
    given = {key: value for key, value in values.items() if value is not None}
    if not given:
        return None
    return LinkImpairment(ImpairmentConfig(**given), direction or default_direction)  # type: ignore[arg-type]
