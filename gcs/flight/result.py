"""What a flight returns: final phases, the trace, its clock and message counts."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass
class FlightResult:
    law: str
    phases: dict[str, str]
    errors: dict[str, str]
    trace: Any
    mission_start_s: float | None
    sim_time_s: float  # flight duration on the flight's clock
    wall_time_s: float  # wall time over the same span (start-up and shutdown outside both)
    messages: dict[str, dict[str, int]]
    saturated_ticks: int = 0
    end_clock_s: float = 0.0  # the flight clock at the end (what recordings are stamped with)
    limited_ticks: int = 0
    link: dict[str, dict[str, float | None]] = field(default_factory=dict)  # gcs.flight.link_watch
    closest_pair: dict[str, object] | None = None  # gcs.flight.separation_watch, whole flight
    closest_pair_truth: dict[str, object] | None = None  # gcs.flight.truth_watch; None: no truth
    preflight_failures: list[str] = field(default_factory=list)  # gcs.flight.preflight_gate
    battery_landed: dict[str, object] | None = None  # gcs.flight.battery_watch; None: off
    geofence_breaches: dict[str, object] | None = None  # gcs.flight.fence_watch; None: no fence
    stale_telemetry: dict[str, object] | None = None  # gcs.flight.stale_watch; None: off
    separation_guard: dict[str, object] | None = None  # gcs.flight.separation_stage; None: off
    transit_guard: dict[str, object] | None = None  # gcs.flight.transit_stage; None: off
    signing: dict[str, dict[str, int]] | None = None  # frames received by verdict; None: unsigned
    # Periods the lockstep mock stepped on before every answer came (its wall-clock timeout):
    # each one makes the flight unrepeatable. None: not the in-process mock in lockstep.
    lockstep_timeouts: int | None = None
    # Each autopilot's clock against ours over the flight (Vehicle.clock_rate): PX4 SITL's below
    # 1 when its machine is short of CPU, and every PX4 behaviour then takes longer on ours.
    autopilot_clock_rate: dict[str, float | None] = field(default_factory=dict)


ProgressFn = Callable[[str, float, float | None], None]


def lockstep_timeouts_note(count: int | None) -> str | None:
    """What a flight says when its lockstep fleet stepped on without every answer; None if never."""
    if not count:
        return None
    return (f"lockstep: the fleet stepped on {count} times without every answer (its wall-clock wait "
            "ran out): this flight will not repeat to the bit")  # fmt: skip
