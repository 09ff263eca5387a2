"""What an agent knows of an aircraft: position and velocity in the mission frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flightmath.frames import ned_to_paper, paper_to_ned

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Kinematics:
    """Paper frame (ENU, z up), origin at the formation origin."""

    pos_m: F64
    vel_m_s: F64


@dataclass(frozen=True)
class NeighbourState:
    """A neighbour's published state: kinematics plus its commanded (3.1) input."""

    pos_m: F64
    vel_m_s: F64
    u_m_s2: F64
    stamp_s: float = 0.0
    stale: bool = False


@dataclass(frozen=True)
class MissionFrame:
    """The formation origin sits `origin_alt_m` above the shared home of the fleet's NED frame."""

    origin_alt_m: float
    _origin_paper: F64 = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_origin_paper", np.array([0.0, 0.0, self.origin_alt_m]))

    def from_ned(self, pos_ned_m: F64, vel_ned_m_s: F64) -> Kinematics:
        return Kinematics(ned_to_paper(pos_ned_m) - self._origin_paper, ned_to_paper(vel_ned_m_s))

    def from_ned_rows(self, pos_ned_m: F64, vel_ned_m_s: F64) -> list[Kinematics]:
        """`from_ned` of many aircraft at once: rows of (N, 3) arrays, one conversion each."""
        pos, vel = ned_to_paper(pos_ned_m) - self._origin_paper, ned_to_paper(vel_ned_m_s)
        return [Kinematics(p, v) for p, v in zip(pos, vel, strict=True)]

    def to_ned(self, pos_m: F64) -> F64:
        return paper_to_ned(np.asarray(pos_m) + self._origin_paper)
