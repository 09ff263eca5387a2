"""Low batteries: an aircraft flying its part that reports less charge than the mission's
`[safety] land_below_battery` is named once; the loop lands it and whoever steers by it (as for
a lost aircraft), and the formation goes on without it."""

from __future__ import annotations

import logging

from gcs.vehicle.config import Phase
from gcs.vehicle.state_machine import Vehicle

log = logging.getLogger(__name__)
_WATCHED = (Phase.GOTO_START, Phase.READY, Phase.MISSION)


class BatteryWatch:
    def __init__(self, land_below: float) -> None:
        self.land_below = land_below
        self.landed: dict[str, tuple[float, float]] = {}  # name: (t_s, charge reported)

    def check(self, t_s: float, vehicles: dict[str, Vehicle]) -> list[str]:
        """The aircraft whose charge fell below the threshold since the last check."""
        out = []
        for name, v in vehicles.items():
            charge = v.telemetry.battery_remaining
            low = charge is not None and charge < self.land_below
            if low and v.phase in _WATCHED and name not in self.landed:
                self.landed[name] = (t_s, charge)
                log.warning("%s: battery at %.0f %% (below %.0f %%): landing it", name, 100 * charge,
                            100 * self.land_below)  # fmt: skip
                out.append(name)
        return out
