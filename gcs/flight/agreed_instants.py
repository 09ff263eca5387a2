"""The fleet's two decisions on the simulated time line, so that a distributed lockstep flight
repeats to the bit (docs/bus.md, "Decisions in lockstep").

In one process the fleet arms and starts at the period its last aircraft is ready. Across
processes the supervisor decides from the agents' statuses, which cross zenoh on the wall
clock: ordering "now" would arm or start the fleet at whatever simulated instant the order
happened to arrive. So in lockstep the supervisor orders an *instant*, computed only from
simulated times the agents reported:

- arm at `max(every agent's gate-open time) + LEAD_S`;
- start at `max(every agent's ready time) + LEAD_S`;

and, while neither is decided, it tells the agents how far it has heard everyone (`as_of_s`:
the earliest of their latest statuses). Hearing everyone through `s` with some gate still
closed means that gate opens after `s`, so the arm instant is after `s + LEAD_S`: an agent may
fly on up to there without the decision. Only an agent that reaches an instant the decision
could fall on, without having heard the decision or a later `as_of_s`, waits for the word (the
fleet waits with it: lockstep). With the supervisor a few hundred milliseconds of wall time
behind, nobody waits at all.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gcs.bus.supervision import AgentStatus

LEAD_S = 2.0  # simulated s between the last report a decision rests on and the decided instant
AS_OF_EVERY_S = 0.5  # simulated s: how often the supervisor says "nothing decided yet"


@dataclass(frozen=True)
class FleetWord:
    """What the supervisor has heard from everyone, through `as_of_s`, and decided from it."""

    as_of_s: float
    arm_at_s: float | None  # every gate open: the fleet arms at this instant
    start_s: float | None  # every aircraft ready: the mission starts at this instant

    @classmethod
    def from_statuses(cls, statuses: Mapping[str, AgentStatus], names: tuple[str, ...]) -> FleetWord | None:
        """None until every agent has reported."""
        if any(n not in statuses for n in names):
            return None
        st = [statuses[n] for n in names]
        # an agent that does not say since when: its report's time, later than the truth
        gates = [_or(s.gate_since_s, s.t_s) for s in st if s.gate in ("open", "off")]
        ready = [_or(s.phase_since_s, s.t_s) for s in st if s.phase == "ready"]
        return cls(
            as_of_s=min(s.t_s for s in st),
            arm_at_s=_last_plus_lead(gates, len(st)),
            start_s=_last_plus_lead(ready, len(st)),
        )


def _or(since_s: float | None, t_s: float) -> float:
    return t_s if since_s is None else since_s


def _last_plus_lead(since_s: list[float], n: int) -> float | None:
    return max(since_s) + LEAD_S if len(since_s) == n else None


class AgreedInstants:
    """An agent's side: the words heard (on zenoh's thread), and whether a period may go on."""

    def __init__(self) -> None:
        self.heard_through_s = -math.inf
        self.arm_at_s: float | None = None
        self.start_s: float | None = None

    def hear(self, order: Mapping[str, Any]) -> str | None:
        """Take an order's instants; what is wrong with them, or None."""
        for key in ("as_of_s", "at_s", "start_s"):
            value = order.get(key)
            if key in order and not (isinstance(value, int | float) and math.isfinite(value)):
                return f"{key} must be a number: {value!r}"
        needs = {"arm": "at_s", "go": "start_s"}.get(order["order"])
        if needs is not None and needs not in order:
            return f"in lockstep, {order['order']} needs its instant ({needs})"
        if "as_of_s" in order:
            self.heard_through_s = max(self.heard_through_s, float(order["as_of_s"]))
        if order["order"] == "arm":
            self.arm_at_s = float(order["at_s"])
        if order["order"] == "go":
            self.start_s = float(order["start_s"])
        return None

    def may_go_on(self, t_s: float, gate_open_since_s: float | None, ready_since_s: float | None) -> bool:
        """False: period `t_s` could be the decided instant of a decision not yet heard."""
        beyond_word = t_s > self.heard_through_s + LEAD_S
        arm_due = (
            self.arm_at_s is None and gate_open_since_s is not None and t_s >= gate_open_since_s + LEAD_S
        )
        start_due = self.start_s is None and ready_since_s is not None and t_s >= ready_since_s + LEAD_S
        return not (beyond_word and (arm_due or start_due))


class WordSchedule:
    """The supervisor's side: when a "nothing decided yet" word is due."""

    def __init__(self) -> None:
        self._said_s = -math.inf

    def due(self, word: FleetWord) -> bool:
        if word.as_of_s < self._said_s + AS_OF_EVERY_S:
            return False
        self._said_s = word.as_of_s
        return True
