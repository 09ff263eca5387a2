"""The cluster leaders' finite-time formation law (3.3) and its bound (4.22)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs.control.graph import EdgeList
from gcs.control.saturation import sat_alpha
from gcs.mission.model import LeaderGains

F64 = NDArray[np.float64]


def leader_formation_input(
    pos_m: F64,
    vel_m_s: F64,
    edges: EdgeList,
    b: F64,
    offsets_m: F64,
    formation_center_m: F64,
    ref_pos_m: F64,
    ref_vel_m_s: F64,
    feedforward_m_s2: F64,
    gains: LeaderGains,
) -> F64:
    """(3.3), vectorised over leaders; rows are agents, columns the axes.

    u_i = −Σ_j a_ij [k1 sat_α1(p_i − p_j − Δ_ij) + k2 sat_α2(v_i − v_j)]
          − b_i [k1 sat_α1(p_i − p_d − Δ_i + mean Δ) + k2 sat_α2(v_i − v_d)]
          + (K_i/m_i) v_d + v̇_d

    `feedforward_m_s2` is the last term, (K_i/m_i) v_d + v̇_d, per leader (or broadcast).
    With α1 = α2 = 1 this is the PD law of Remark 3.1.
    """
    k1, k2, a1, a2 = gains.k1, gains.k2, gains.alpha1, gains.alpha2
    i, j = edges.receiver, edges.sender
    rel_pos = pos_m[i] - pos_m[j] - (offsets_m[i] - offsets_m[j])
    rel_vel = vel_m_s[i] - vel_m_s[j]
    consensus = edges.neighbour_sum(k1 * sat_alpha(rel_pos, a1) + k2 * sat_alpha(rel_vel, a2))
    pos_err = pos_m - ref_pos_m - offsets_m + formation_center_m
    vel_err = vel_m_s - ref_vel_m_s
    pinning = b[:, None] * (k1 * sat_alpha(pos_err, a1) + k2 * sat_alpha(vel_err, a2))
    return -consensus - pinning + feedforward_m_s2


def leader_input_bound(
    edges: EdgeList,
    b: F64,
    gains: LeaderGains,
    drag_per_mass_1_s: float,
    ref_vel_m_s: F64,
    ref_accel_m_s2: F64,
) -> F64:
    """(4.22) per leader and axis: (k1 + k2)(Σ_j a_ij + b_i) + (K/m)|v_d| + |v̇_d|."""
    coupling = (gains.k1 + gains.k2) * (edges.degree() + b)
    return coupling[:, None] + drag_per_mass_1_s * np.abs(ref_vel_m_s) + np.abs(ref_accel_m_s2)
