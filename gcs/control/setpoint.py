"""The virtual input u of (3.1), paper frame, to a PX4 attitude setpoint (q NED→FRD, thrust)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flightmath.frames import paper_to_ned
from flightmath.thrust_attitude import ThrustLimits, attitude_thrust_from_accel
from gcs.mission.model import VehicleParams

F64 = NDArray[np.float64]


def thrust_limits(vehicle: VehicleParams) -> ThrustLimits:
    return ThrustLimits(
        hover_thrust=vehicle.hover_thrust,
        max_tilt_rad=float(np.deg2rad(vehicle.max_tilt_deg)),
        thrust_min=vehicle.thrust_min,
        thrust_max=vehicle.thrust_max,
        gravity_m_s2=vehicle.gravity_m_s2,
    )


def attitude_setpoint(
    u_paper_m_s2: F64, yaw_ned_rad: float, limits: ThrustLimits
) -> tuple[F64, F64, NDArray[np.bool_]]:
    """Rows of u (paper frame) → (q_wxyz NED→body FRD, thrust 0..1, limited flags)."""
    return attitude_thrust_from_accel(paper_to_ned(u_paper_m_s2), yaw_ned_rad, limits)
