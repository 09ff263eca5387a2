"""The battery as PX4 SITL simulates it, and PX4's low-battery levels.

PX4's battery simulator (SITL, SIH included): full while disarmed; armed, the charge falls
linearly from 100 % over SIM_BAT_DRAIN seconds and stops at SIM_BAT_MIN_PCT (PX4's default
50 %: a default SITL flight never runs low); the voltage goes linearly per cell from
BAT1_V_EMPTY to BAT1_V_CHARGED with the charge. No current is measured (-1), as in SITL. The
mock's own SIM_BAT_START_PCT (100 %) is the charge while disarmed: a pack not fully charged.

PX4's warning levels come from the remaining charge: low below BAT_LOW_THR, critical below
BAT_CRIT_THR, emergency below BAT_EMERGEN_THR. COM_LOW_BAT_ACT says what the failsafe does at
the critical and emergency levels (PX4's commander, read, not measured on SIH here): 0 warn
only, 2 land, 3 return at critical and land at emergency; low is a warning whatever it says.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping


class BatteryLevel(enum.IntEnum):
    """MAV_BATTERY_CHARGE_STATE's order (OK 1, LOW 2, CRITICAL 3, EMERGENCY 4)."""

    OK = 1
    LOW = 2
    CRITICAL = 3
    EMERGENCY = 4


class BatterySimulator:
    def __init__(self) -> None:
        self._armed_at_us: int | None = None
        self.remaining = 1.0

    def update(self, now_us: int, armed: bool, params: Mapping[str, float]) -> float:
        """The remaining charge (0..1) at `now_us`."""
        start = params["SIM_BAT_START_PCT"] / 100.0
        if not armed:
            self._armed_at_us = None
            self.remaining = start
            return self.remaining
        if self._armed_at_us is None:
            self._armed_at_us = now_us
        drained = (now_us - self._armed_at_us) / (params["SIM_BAT_DRAIN"] * 1e6)
        self.remaining = min(start, max(start - drained, params["SIM_BAT_MIN_PCT"] / 100.0))
        return self.remaining

    def cell_voltage_v(self, params: Mapping[str, float]) -> float:
        empty, full = params["BAT1_V_EMPTY"], params["BAT1_V_CHARGED"]
        return empty + self.remaining * (full - empty)

    def level(self, params: Mapping[str, float]) -> BatteryLevel:
        if self.remaining < params["BAT_EMERGEN_THR"]:
            return BatteryLevel.EMERGENCY
        if self.remaining < params["BAT_CRIT_THR"]:
            return BatteryLevel.CRITICAL
        if self.remaining < params["BAT_LOW_THR"]:
            return BatteryLevel.LOW
        return BatteryLevel.OK


# COM_LOW_BAT_ACT: per level, "land", "return" or None (a warning only)
LOW_BATTERY_ACTIONS: dict[int, dict[BatteryLevel, str | None]] = {
    0: {},
    2: {BatteryLevel.CRITICAL: "land", BatteryLevel.EMERGENCY: "land"},
    3: {BatteryLevel.CRITICAL: "return", BatteryLevel.EMERGENCY: "land"},
}
WARNINGS = {
    BatteryLevel.LOW: "Low battery level",
    BatteryLevel.CRITICAL: "Critical battery level",
    BatteryLevel.EMERGENCY: "Emergency battery level",
}
