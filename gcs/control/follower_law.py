"""The followers' adaptive, saturated velocity-consensus law (4.1)–(4.5)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_continuous_are

from gcs.control.graph import EdgeList
from gcs.control.saturation import saturate_input
from gcs.mission.model import FollowerGains

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class RiccatiGain:
    """Lemma 2.3: Q > 0 solving AᵀQ + QA − ζ Q B Bᵀ Q + ι I = 0, and K = −Bᵀ Q."""

    a: F64
    q: F64
    k: F64

    def residual(self, zeta: float, iota: float) -> F64:
        a, q = self.a, self.q
        return a.T @ q + q @ a - zeta * q @ q + iota * np.eye(len(q))


@functools.lru_cache(maxsize=32)
def riccati_gain(drag_per_mass_1_s: float, zeta: float, iota: float) -> RiccatiGain:
    """Solve Lemma 2.3 for the follower model (4.1): A = −(K/m) I3, B = I3.

    Cached: every follower of a mission shares the gains, and one solve costs milliseconds
    (a 90-follower flight spent seconds here before its first period). The arrays are made
    read-only, since every caller shares them.
    """
    a = -drag_per_mass_1_s * np.eye(3)
    b = np.eye(3)
    # scipy solves AᵀX + XA − X B R⁻¹ Bᵀ X + Q = 0, so R = I/ζ and Q = ι I.
    q = solve_continuous_are(a, b, iota * np.eye(3), np.eye(3) / zeta)
    q = (q + q.T) / 2
    gain = RiccatiGain(a=a, q=q, k=-b.T @ q)
    for array in (gain.a, gain.q, gain.k):
        array.flags.writeable = False
    return gain


def initial_alpha(gains: FollowerGains, n: int) -> F64:
    """α_f(0): the paper's [0.2 0.1; 0.1 0.2] read as diagonal 0.2, off-diagonal 0.1, 3×3."""
    one = np.full((3, 3), gains.alpha0_offdiag)
    np.fill_diagonal(one, gains.alpha0_diag)
    return np.broadcast_to(one, (n, 3, 3)).copy()


@dataclass(frozen=True)
class FollowerCommand:
    u_m_s2: F64  # (N, 3) u_f = u_TC + u_LI before saturation
    u_sat_m_s2: F64  # (N, 3) sat(u_f), what is applied
    alpha_dot: F64  # (N, 3, 3)
    beta_dot: F64  # (N,)
    eta_m_s: F64  # (N, 3) η_f
    e_fl_m_s: F64  # (N, 3) the error the adaptive terms use


def follower_adaptive_law(
    vel_m_s: F64,
    leader_vel_m_s: F64,
    edges: EdgeList,
    d: F64,
    alpha: F64,
    beta: F64,
    gain: RiccatiGain,
    gains: FollowerGains,
) -> FollowerCommand:
    """(4.3)–(4.5), vectorised over followers.

    `leader_vel_m_s` is each follower's own cluster leader velocity, row for row.
    η_f = Σ_j a_fj (v_f − v_j) + d_fl (v_f − v_l)
    u_TC = α_f K η_f,       α̇_f = (Γ⁻¹)ᵀ K e_fl η_fᵀ Kᵀ − ϑ α_f
    u_LI = β_f K e_fl / (χ + ‖K e_fl‖),   β̇_f = θ (1 − β_f) + ϱ ‖K e_fl‖
    In `consensus` mode a follower does not read its leader's velocity and uses η_f for e_fl.
    """
    i, j = edges.receiver, edges.sender
    eta = edges.neighbour_sum(vel_m_s[i] - vel_m_s[j]) + d[:, None] * (vel_m_s - leader_vel_m_s)
    e_fl = vel_m_s - leader_vel_m_s if gains.mode == "leader" else eta
    k_eta = eta @ gain.k.T
    k_e = e_fl @ gain.k.T
    k_e_norm = np.linalg.norm(k_e, axis=1)

    u_tc = np.einsum("nij,nj->ni", alpha, k_eta)
    u_li = beta[:, None] * k_e / (gains.chi + k_e_norm)[:, None]
    u = u_tc + u_li
    alpha_dot = np.einsum("ni,nj->nij", k_e, k_eta) / gains.gamma - gains.vartheta * alpha
    beta_dot = gains.theta * (1.0 - beta) + gains.varrho * k_e_norm
    return FollowerCommand(
        u_m_s2=u,
        u_sat_m_s2=saturate_input(u, gains.upsilon),
        alpha_dot=alpha_dot,
        beta_dot=beta_dot,
        eta_m_s=eta,
        e_fl_m_s=e_fl,
    )
