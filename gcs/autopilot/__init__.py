"""Where the vehicles come from: one door, three answers.

- `mock`: the in-process firmware_sim fleet (the default; lockstep or real time);
- `px4-sih`: one real PX4 SITL process with its SIH simulator per aircraft, started and stopped
  by PID (`px4_sih.Px4SihFleet`);
- `--connect`: vehicles someone else runs (`ConnectedVehicles`).

Each is an async context manager with the same shape: entering starts the vehicles, `urls`
gives one MAVLink link per aircraft in fleet order, `kill(i)` cuts one aircraft's power (tests),
leaving stops everything it started and keeps its logs. The flight code does not know which
one it got.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal, Protocol

from flightmath.geodesy import GeoPoint

if TYPE_CHECKING:
    from gcs.mission.model import Mission

AutopilotKind = Literal["mock", "px4-sih"]
AUTOPILOT_KINDS: tuple[AutopilotKind, ...] = ("mock", "px4-sih")


# PX4 SIH's default location (SIH_LOC_LAT0/LON0/H0), where vehicles spawn without a [site].
SIH_DEFAULT_LOCATION = GeoPoint(47.397742, 8.545594, 489.4)
# How far PX4 SIH's own AUTO_TAKEOFF moves an aircraft sideways on the way up: 0.25-0.63 m in
# truth over 15 take-offs positioned by mocap (2026-12-16). Spawn points are spaced by twice this
# more (`gcs.flight.plan`); the mock climbs straight.
PX4_SIH_TAKEOFF_WANDER_M = 0.65
# The mock's, which models PX4's estimator errors (seeded tilt and velocity errors): 0.17-0.23 m
# median, 0.42 m at most, over the triangle's 66 take-offs of seeds 0-5 (2026-12-17); spaced for
# none, l2 and l3 came 0.38 and 0.44 m apart climbing with seeds 1 and 4.
MOCK_TAKEOFF_WANDER_M = 0.42


def takeoff_wander_m(autopilot: str, connect: bool, ideal: bool = False) -> float:
    """The sideways wander the spawn points of this autopilot allow for (none for `--connect`:
    those vehicles stand where they were put; none for the ideal mock, the paper's model, whose
    estimates are exact and whose climb is straight)."""
    if connect or (ideal and autopilot == "mock"):
        return 0.0
    return PX4_SIH_TAKEOFF_WANDER_M if autopilot == "px4-sih" else MOCK_TAKEOFF_WANDER_M


def spawn_world(mission: Mission) -> GeoPoint:
    """The origin of the frame spawn points are given in: the mission's site, or PX4 SIH's
    default location (the common frame is then l0's EKF origin, near but not at it)."""
    s = mission.site
    return SIH_DEFAULT_LOCATION if s is None else GeoPoint(s.lat_deg, s.lon_deg, s.alt_m)


class Autopilots(Protocol):
    urls: tuple[str, ...]
    lockstep_capable: bool

    async def __aenter__(self) -> Autopilots: ...

    async def __aexit__(self, *exc: object) -> None: ...

    def kill(self, index: int) -> None:
        """Simulated power loss of aircraft `index`."""
        ...


class ConnectError(ValueError):
    """`--connect` links that cannot fly this mission; the message says why."""


def check_connect_urls(urls: Sequence[str], aircraft: Sequence[str]) -> None:
    """One MAVLink URL per aircraft, in fleet order: with any other count, which link is
    which aircraft is anyone's guess."""
    if len(urls) != len(aircraft):
        raise ConnectError(
            f"--connect gave {len(urls)} URL(s) for {len(aircraft)} aircraft ({', '.join(aircraft)}):"
            " give one per aircraft, in this order"
        )


class ConnectedVehicles:
    """Vehicles already running elsewhere: nothing to start or stop."""

    lockstep_capable = True  # a firmware-sim fleet in lockstep can be connected to

    def __init__(self, urls: tuple[str, ...]) -> None:
        self.urls = urls

    async def __aenter__(self) -> ConnectedVehicles:
        return self

    async def __aexit__(self, *exc: object) -> None:
        return None

    def kill(self, index: int) -> None:
        raise RuntimeError("cannot cut the power of a vehicle someone else runs")
