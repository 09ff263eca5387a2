"""Fixed-step RK4 integration of the ideal models (3.2) and (4.1) under the paper's laws.

The state is one flat vector (l0, leaders, followers, adaptive α_f and β_f) so that each RK4
stage is a handful of numpy operations, whatever the number of agents.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from gcs.analysis.trace import Trace
from gcs.control.follower_law import follower_adaptive_law, initial_alpha, riccati_gain
from gcs.control.hierarchy import build_hierarchy
from gcs.control.leader_law import leader_formation_input
from gcs.control.reference import ReferenceCurve, ReferenceSample, tracking_input
from gcs.mission.model import LeaderLaw, Mission

F64 = NDArray[np.float64]
LeaderMode = Literal["reference", "vehicle"]


class _Layout:
    def __init__(self, m: int, n: int) -> None:
        sizes = {"p0": 3, "v0": 3, "p": 3 * m, "v": 3 * m, "pf": 3 * n, "vf": 3 * n, "al": 9 * n, "be": n}
        self.slices: dict[str, slice] = {}
        start = 0
        for key, size in sizes.items():
            self.slices[key] = slice(start, start + size)
            start += size
        self.size = start


@dataclass(frozen=True)
class Scenario:
    """What to simulate; None takes the mission's own setting."""

    law: LeaderLaw = "finite-time"
    leader_mode: LeaderMode = "reference"  # l0 exactly on the reference, or flying its tracker
    disturbance: bool | None = None
    duration_s: float | None = None
    dt_s: float | None = None


def simulate_ideal(
    mission: Mission, scenario: Scenario, progress: Callable[[float], None] | None = None
) -> Trace:
    """Integrate the whole hierarchy under `scenario`.

    `progress`, if given, is called with the simulated time now and then.
    """
    law, leader_mode = scenario.law, scenario.leader_mode
    disturbance, duration_s, dt_s = scenario.disturbance, scenario.duration_s, scenario.dt_s
    h = build_hierarchy(mission)
    gains = mission.gains_for(law)
    fg = mission.follower_gains
    kmv = mission.vehicle.drag_per_mass_1_s
    riccati = riccati_gain(kmv, fg.zeta, fg.iota)
    dist = mission.disturbance
    use_dist = dist.enabled if disturbance is None else disturbance
    d_amp = np.asarray(dist.amplitude_m_s2) if use_dist else np.zeros(3)
    d_omega, d_phase = np.asarray(dist.omega_rad_s), np.asarray(dist.phase_rad)
    center = h.formation_center_m
    m, n = len(h.leader_names), len(h.follower_names)
    lay = _Layout(m, n)
    s = lay.slices

    curve = ReferenceCurve(mission.reference)

    def l0_state(t: float, y: F64) -> tuple[F64, F64, F64, ReferenceSample]:
        ref = curve.at(t)
        if leader_mode == "reference":
            u0 = ref.accel_m_s2 + kmv * ref.vel_m_s
            return ref.pos_m, ref.vel_m_s, u0, ref
        p0, v0 = y[s["p0"]], y[s["v0"]]
        return p0, v0, tracking_input(p0, v0, ref, mission.exogenous, kmv), ref

    def derivative(t: float, y: F64) -> tuple[F64, tuple[F64, ...]]:
        d_t = d_amp * np.sin(d_omega * t + d_phase)
        p0, v0, u0, _ = l0_state(t, y)
        p, v = y[s["p"]].reshape(m, 3), y[s["v"]].reshape(m, 3)
        vf = y[s["vf"]].reshape(n, 3)
        alpha, beta = y[s["al"]].reshape(n, 3, 3), y[s["be"]]
        # l0's own commanded input is the feedforward (K/m) v_d + v̇_d when it tracks exactly.
        u = leader_formation_input(p, v, h.leader_edges, h.b, h.offsets_m, center, p0, v0, u0, gains)
        cmd = follower_adaptive_law(
            vf, v[h.leader_of_follower], h.follower_edges, h.d, alpha, beta, riccati, fg
        )
        dy = np.empty(lay.size)
        dy[s["p0"]] = v0
        dy[s["v0"]] = -kmv * v0 + u0 + d_t
        dy[s["p"]] = v.ravel()
        dy[s["v"]] = (-kmv * v + u + d_t).ravel()
        dy[s["pf"]] = vf.ravel()
        dy[s["vf"]] = (-kmv * vf + cmd.u_sat_m_s2 + d_t).ravel()
        dy[s["al"]] = cmd.alpha_dot.ravel()
        dy[s["be"]] = cmd.beta_dot
        return dy, (p0, v0, u0, u, cmd.u_sat_m_s2)

    duration = mission.duration_s if duration_s is None else duration_s
    dt = mission.sim_dt_s if dt_s is None else dt_s
    steps = round(duration / dt)
    y = np.zeros(lay.size)
    y[s["p0"]] = mission.exogenous.initial_position_m
    leader_start = np.array([l.initial_position_m for l in mission.leaders])
    y[s["p"]] = leader_start.ravel()
    y[s["pf"]] = (leader_start[h.leader_of_follower] + h.slot_offsets_m).ravel()
    y[s["al"]] = initial_alpha(fg, n).ravel()
    y[s["be"]] = fg.beta0

    out = _Recorder(steps + 1, m, n)
    for k in range(steps + 1):
        t = k * dt
        k1, sample = derivative(t, y)
        out.store(k, t, y, lay, sample)
        if k == steps:
            break
        if progress is not None and k % 500 == 0:
            progress(t)
        k2, _ = derivative(t + dt / 2, y + dt / 2 * k1)
        k3, _ = derivative(t + dt / 2, y + dt / 2 * k2)
        k4, _ = derivative(t + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out.trajectory()


class _Recorder:
    def __init__(self, size: int, m: int, n: int) -> None:
        self.t = np.empty(size)
        self.l0 = np.empty((3, size, 3))
        self.leaders = np.empty((3, size, m, 3))
        self.followers = np.empty((3, size, n, 3))
        self.beta = np.empty((size, n))
        self.m, self.n = m, n

    def store(self, k: int, t: float, y: F64, lay: _Layout, sample: tuple[F64, ...]) -> None:
        s, m, n = lay.slices, self.m, self.n
        p0, v0, u0, u, uf = sample
        self.t[k] = t
        self.l0[:, k] = (p0, v0, u0)
        self.leaders[0, k] = y[s["p"]].reshape(m, 3)
        self.leaders[1, k] = y[s["v"]].reshape(m, 3)
        self.leaders[2, k] = u
        self.followers[0, k] = y[s["pf"]].reshape(n, 3)
        self.followers[1, k] = y[s["vf"]].reshape(n, 3)
        self.followers[2, k] = uf
        self.beta[k] = y[s["be"]]

    def trajectory(self) -> Trace:
        return Trace(self.t, *self.l0, *self.leaders, *self.followers, follower_beta=self.beta)
