"""Figures of merit of a flight: formation error, settle times, follower consensus, bounds."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.analysis.trace import Trace
from gcs.control.hierarchy import Hierarchy
from gcs.control.leader_law import leader_input_bound
from gcs.mission.model import LeaderGains

F64 = NDArray[np.float64]
SETTLE_THRESHOLDS_M = (0.1, 0.05, 0.01, 0.001)
STEADY_WINDOW_S = 10.0


def formation_error(trace: Trace, hierarchy: Hierarchy) -> F64:
    """e(t) = max over leaders and axes of |p_i − Δ_i + mean(Δ) − p_l0|."""
    shape = hierarchy.offsets_m - hierarchy.formation_center_m
    err = trace.leader_pos_m - shape[None] - trace.l0_pos_m[:, None, :]
    # fmax skips NaN: a tick with no leader measured is NaN, without nanmax's all-NaN warning
    return np.fmax.reduce(np.abs(err).reshape(len(err), -1), axis=1)


def _rms_of_measured(squares: F64) -> float:
    """√mean over the samples there are; NaN (not measured) with none, e.g. every follower landed."""
    measured = squares[~np.isnan(squares)]
    return float(np.sqrt(measured.mean())) if measured.size else float("nan")


def settle_time(t_s: F64, error: F64, threshold: float) -> float | None:
    """The last time e(t) exceeds the threshold: 0 if never above, None if above at the end."""
    above = np.nonzero(error > threshold)[0]
    if len(above) == 0:
        return 0.0
    if above[-1] == len(error) - 1:
        return None
    return float(t_s[above[-1]])


def min_separation(trace: Trace) -> float:
    """Smallest distance between any two aircraft over the flight."""
    pos = np.concatenate([trace.l0_pos_m[:, None], trace.leader_pos_m, trace.follower_pos_m], axis=1)
    i, j = np.triu_indices(pos.shape[1], k=1)
    return float(np.nanmin(np.linalg.norm(pos[:, i] - pos[:, j], axis=2)))


def summarize(
    trace: Trace, hierarchy: Hierarchy, gains: LeaderGains, drag_per_mass_1_s: float, law: str,
    extra_thresholds_m: tuple[float, ...] = (),
) -> dict[str, Any]:
    """The summary keys shared by `gcs simulate` and `gcs fly` (see docs/results.md); settle
    times at SETTLE_THRESHOLDS_M and at `extra_thresholds_m` (an objective's own)."""
    t = trace.t_s
    err = formation_error(trace, hierarchy)
    steady = t >= t[-1] - STEADY_WINDOW_S
    leader_of = hierarchy.leader_of_follower
    vel_err = trace.follower_vel_m_s - trace.leader_vel_m_s[:, leader_of]
    vel_sq_steady = (vel_err[steady] ** 2).sum(axis=2)
    rel = trace.follower_pos_m - trace.leader_pos_m[:, leader_of]
    drift = np.linalg.norm(rel - rel[:1], axis=2)  # NaN where an aircraft had no sample
    l0_accel = trace.l0_u_m_s2 - drag_per_mass_1_s * trace.l0_vel_m_s
    bound = leader_input_bound(
        hierarchy.leader_edges,
        hierarchy.b,
        gains,
        drag_per_mass_1_s,
        np.abs(trace.l0_vel_m_s)[:, None, :],
        np.abs(l0_accel)[:, None, :],
    )
    has_followers = trace.follower_vel_m_s.shape[1] > 0
    return {
        "law": law,
        "settle_time_s": {
            str(h): settle_time(t, err, h) for h in dict.fromkeys(SETTLE_THRESHOLDS_M + extra_thresholds_m)
        },
        "steady_formation_error_m": float(np.nanmax(err[steady])),
        "follower_velocity_error_m_s": _rms_of_measured(vel_sq_steady) if has_followers else 0.0,
        "follower_offset_drift_m": float(np.nanmax(drift)) if has_followers else 0.0,
        "min_separation_m": min_separation(trace),
        "leader_accel_bound_ratio": float(np.nanmax(np.abs(trace.leader_u_m_s2) / bound)),
        "follower_input_max": float(np.nanmax(np.abs(trace.follower_u_sat_m_s2))) if has_followers else 0.0,
        "min_beta": float(np.nanmin(trace.follower_beta)) if has_followers else None,
        "sim_time_s": float(t[-1] - t[0]),
    }
