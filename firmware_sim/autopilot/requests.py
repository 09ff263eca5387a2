"""What a vehicle's commander asks of the fleet's controllers for the next control tick."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from firmware_sim.autopilot.setpoints import AttitudeSetpoint

NAN3 = (math.nan, math.nan, math.nan)


class ControlKind(Enum):
    MOTORS_OFF = "motors_off"  # disarmed or terminated
    IDLE = "idle"  # armed on the ground: rotors at idle, no lift
    POSITION = "position"  # the internal position controller flies
    ATTITUDE = "attitude"  # an offboard attitude/thrust setpoint flies


@dataclass(frozen=True)
class ControlRequest:
    kind: ControlKind
    pos_ned_m: tuple[float, float, float] = NAN3
    vel_ned_m_s: tuple[float, float, float] = NAN3
    yaw_rad: float = 0.0
    up_limit_m_s: float = math.inf  # the commander's own climb/descent limits
    down_limit_m_s: float = math.inf
    attitude: AttitudeSetpoint | None = None


MOTORS_OFF = ControlRequest(ControlKind.MOTORS_OFF)
IDLE = ControlRequest(ControlKind.IDLE)


@dataclass(frozen=True)
class VehicleView:
    """The commander's view of its own vehicle (ground truth: the mock has perfect sensing)."""

    pos_ned_m: tuple[float, float, float]
    vel_ned_m_s: tuple[float, float, float]
    yaw_rad: float
    on_ground: bool

    @property
    def speed_m_s(self) -> float:
        return math.sqrt(sum(v * v for v in self.vel_ned_m_s))
