"""Landed-state detection in the manner of PX4's land detector.

PX4 declares "landed" after ground contact (low thrust, no vertical motion) persisted for a
trigger time, and "in air" at once when that stops. The mock's ground contact comes from the
physics (resting on the ground = thrust below weight), plus PX4's low-speed condition.
"""

from __future__ import annotations

from dataclasses import dataclass

LANDED_TRIGGER_S = 1.0  # PX4: LNDMC_TRIG_TIME, with its maybe-landed stage folded in
MAX_SPEED_M_S = 0.5  # PX4: LNDMC_Z_VEL_MAX


@dataclass
class LandDetector:
    landed: bool = True
    _contact_since_us: int | None = 0

    def update(self, now_us: int, on_ground: bool, speed_m_s: float) -> bool:
        contact = on_ground and speed_m_s < MAX_SPEED_M_S
        if not contact:
            self._contact_since_us = None
            self.landed = False
        elif self._contact_since_us is None:
            self._contact_since_us = now_us
        if contact and now_us - self._contact_since_us >= LANDED_TRIGGER_S * 1e6:
            self.landed = True
        return self.landed
