"""The geofence as barrier rows for the guard's QP (gcs.control.separation).

A fence of a floor, a ceiling (heights in the paper frame, z up from the formation origin) and a
horizontal radius around the site (the paper frame's x-y origin). For each aircraft and
boundary, with d its distance inside it less the margin and ḋ its rate, the guard keeps the
second-order barrier (a high-order control barrier function, Xiao and Belta, CDC 2019)

    d̈ + 2γ ḋ + γ² d ≥ 0,

critically damped: d never goes below zero from d ≥ 0 with ḋ ≥ −γ d. With d̈ = nᵀ(u − k v)
(− |v_t|² / ρ for the circle, whose inward normal turns as the aircraft moves along it) it is
one linear row −nᵀ u ≤ γ² d + (2γ − k) ḋ − |v_t|² / ρ in the aircraft's own input, n the
boundary's inward normal. Unlike the pairs' square-root barrier it stays feasible (a finite
demand) when an aircraft is already inside the margin, which the actuation delay makes happen.
Predicted breaches bend the command inward; an actual breach is the flight's to act on
(gcs.flight.fence_watch).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs.control.barrier import BarrierRows

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Fence:
    floor_m: float  # paper-frame z (formation origin at 0)
    ceiling_m: float
    radius_m: float  # around the paper frame's x-y origin
    margin_m: float  # the barrier sits this far inside
    gamma_1_s: float
    drag_1_s: float

    def outside(self, pos_m: F64) -> NDArray[np.bool_]:
        """Which of the (N, 3) positions are beyond the fence itself (not its margin)."""
        rho = np.linalg.norm(pos_m[:, :2], axis=1)
        return (pos_m[:, 2] < self.floor_m) | (pos_m[:, 2] > self.ceiling_m) | (rho > self.radius_m)


def fence_rows(pos_m: F64, vel_m_s: F64, fence: Fence) -> BarrierRows:
    """Three rows per aircraft: floor, ceiling, radius (`BarrierRows.other` is −1)."""
    n = len(pos_m)
    rho = np.maximum(np.linalg.norm(pos_m[:, :2], axis=1), 1e-9)
    inward_h = np.zeros((n, 3))
    inward_h[:, :2] = -pos_m[:, :2] / rho[:, None]
    up = np.tile([0.0, 0.0, 1.0], (n, 1))
    normals = np.concatenate([up, -up, inward_h])
    dist = np.concatenate([pos_m[:, 2] - fence.floor_m, fence.ceiling_m - pos_m[:, 2], fence.radius_m - rho])
    vel = np.concatenate([vel_m_s, vel_m_s, vel_m_s])
    rate = np.einsum("ij,ij->i", normals, vel)
    tangential = np.zeros(3 * n)
    v_h = vel_m_s[:, :2]
    radial = -rate[2 * n :]  # outward radial speed
    tangential[2 * n :] = (np.einsum("ij,ij->i", v_h, v_h) - radial**2) / rho
    room = dist - fence.margin_m
    g = fence.gamma_1_s
    h = rate + g * room  # ḣ + γ h ≥ 0 with this h is the row below
    b = g * g * room + (2.0 * g - fence.drag_1_s) * rate - tangential
    agent = np.tile(np.arange(n), 3)
    return BarrierRows(agent=agent, other=np.full(3 * n, -1), a=-normals, b=b, h=h)
