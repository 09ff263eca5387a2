"""What an agent refuses of a neighbour state that decoded well: pure checks of its content.

The bus authenticates who may put which key (gcs.bus.secure_config); this judges what was put,
as every agent must of input from the network: a state whose aircraft field is not its key's,
whose stamp is not newer than the last one taken from that key (a repeat, or a replay), with a
non-finite value, or moving faster than any aircraft of the fleet can (a configured limit). The
payload's own format and schema version are the decoder's (gcs.bus.payload).
"""

from __future__ import annotations

import enum
import math

from gcs.bus.payload import AgentState

MAX_SPEED_M_S = 30.0  # the class flies at 12 m/s at most (PX4's MPC_XY_VEL_MAX default)


class Refusal(enum.Enum):
    WRONG_AIRCRAFT = "its aircraft is not its key's"
    NOT_NEWER = "its stamp is not newer than the last taken"
    NON_FINITE = "a value is not finite"
    TOO_FAST = "faster than the speed limit"


class StateScreen:
    """Per key: the stamp of the last state taken; `check` also moves it when it takes one."""

    def __init__(self, max_speed_m_s: float = MAX_SPEED_M_S) -> None:
        self.max_speed_m_s = max_speed_m_s
        self._last_stamp_s: dict[str, float] = {}

    def check(self, key_aircraft: str, state: AgentState) -> Refusal | None:
        if state.name != key_aircraft:
            return Refusal.WRONG_AIRCRAFT
        values = (state.stamp_s, *state.pos_m, *state.vel_m_s, *state.u_m_s2)
        if not all(math.isfinite(v) for v in values):
            return Refusal.NON_FINITE
        if math.hypot(*state.vel_m_s) > self.max_speed_m_s:
            return Refusal.TOO_FAST
        last = self._last_stamp_s.get(key_aircraft)
        if last is not None and state.stamp_s <= last:
            return Refusal.NOT_NEWER
        self._last_stamp_s[key_aircraft] = state.stamp_s
        return None
