"""What the formation does when an aircraft is lost in flight (lost link, or its autopilot took
over): whoever steers by it lands, the rest fly on.

- l0 lost: every cluster leader tracks l0, so the whole formation lands.
- A cluster leader lost: its followers land (their law needs its state; the last one received
  would have them chase a frozen value); the other clusters fly on.
- A follower lost: its cluster's other followers drop its edge (`gcs.agents.controllers`) and
  fly on.
The lost aircraft itself is left to its autopilot's failsafe (PX4: return and land).
"""

from __future__ import annotations

from gcs.control.hierarchy import Hierarchy


def dependents(lost: str, exogenous: str, hierarchy: Hierarchy) -> tuple[str, ...]:
    """The aircraft that steer by `lost`, directly or through a lost cluster leader."""
    if lost == exogenous:
        return hierarchy.leader_names + hierarchy.follower_names
    if lost in hierarchy.leader_names:
        index = hierarchy.leader_names.index(lost)
        return tuple(
            f for f, leader in zip(hierarchy.follower_names, hierarchy.leader_of_follower, strict=True)
            if leader == index
        )  # fmt: skip
    return ()
