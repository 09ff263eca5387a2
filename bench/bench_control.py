"""Benchmark 4: one control step of every agent's law, vectorised over the whole formation.

The step is what the ideal model evaluates per RK4 stage (gcs/sim/ideal.py): law (3.3) for all
cluster leaders on the leader graph, law (4.3)–(4.5) for all followers on the follower graph,
the α/β Euler update, then u → attitude and thrust for every aircraft (gcs/control/setpoint.py).
For contrast, the agents as `gcs fly` runs them (one agent object per aircraft on its local
star graph; the leaders' and the followers' laws in one call each,
`gcs.agents.controllers.agent_commands`, which `gcs replay` uses too) and one `command()` call
per agent are timed too.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import Figure, at_most, generated_mission
from gcs.agents.controllers import agent_commands, build_agents
from gcs.agents.kinematics import Kinematics, NeighbourState
from gcs.control.follower_law import follower_adaptive_law, initial_alpha, riccati_gain
from gcs.control.hierarchy import build_hierarchy
from gcs.control.leader_law import leader_formation_input
from gcs.control.setpoint import attitude_setpoint, thrust_limits
from gcs.mission import load_mission

SIZES = {10: (3, 2), 100: (9, 10), 1000: (27, 36)}  # aircraft: (clusters, followers per cluster)


def _best_ms(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def _vectorised_step(mission_path: Path):  # type: ignore[no-untyped-def]
    mission = load_mission(str(mission_path))
    h = build_hierarchy(mission)
    gains, fg = mission.leader_gains, mission.follower_gains
    riccati = riccati_gain(mission.vehicle.drag_per_mass_1_s, fg.zeta, fg.iota)
    limits = thrust_limits(mission.vehicle)
    m, n = len(h.leader_names), len(h.follower_names)
    rng = np.random.default_rng(0)
    p, v = rng.normal(size=(m, 3)), rng.normal(size=(m, 3))
    vf = rng.normal(size=(n, 3))
    alpha, beta = initial_alpha(fg, n), np.full(n, fg.beta0)
    p0, v0, u0 = np.zeros(3), np.ones(3), np.zeros(3)
    dt = 1.0 / mission.control_rate_hz

    def step() -> None:
        nonlocal alpha, beta
        u = leader_formation_input(p, v, h.leader_edges, h.b, h.offsets_m, h.formation_center_m,
                                   p0, v0, u0, gains)  # fmt: skip
        cmd = follower_adaptive_law(vf, v[h.leader_of_follower], h.follower_edges, h.d, alpha, beta,
                                    riccati, fg)  # fmt: skip
        alpha = alpha + dt * cmd.alpha_dot
        beta = beta + dt * cmd.beta_dot
        attitude_setpoint(np.vstack([u0, u, cmd.u_sat_m_s2]), mission.yaw_ned_rad, limits)

    def laws_only() -> None:
        leader_formation_input(p, v, h.leader_edges, h.b, h.offsets_m, h.formation_center_m,
                               p0, v0, u0, gains)  # fmt: skip
        follower_adaptive_law(vf, v[h.leader_of_follower], h.follower_edges, h.d, alpha, beta, riccati, fg)

    return mission, h, step, laws_only


def _agent_steps(mission, h):  # type: ignore[no-untyped-def]
    """(every agent's own command() call, the tick `gcs fly` runs: leaders, followers in one call each)."""
    agents = build_agents(mission, h, "finite-time")
    rng = np.random.default_rng(1)
    own = {name: Kinematics(rng.normal(size=3), rng.normal(size=3)) for name in agents}
    states = {name: NeighbourState(k.pos_m, k.vel_m_s, np.zeros(3), 0.0) for name, k in own.items()}
    seen = {name: {nb: states[nb] for nb in a.neighbours} for name, a in agents.items()}
    flown = list(agents.values())

    def each_alone() -> None:
        for name, agent in agents.items():
            agent.command(1.0, own[name], seen[name])

    def as_flown() -> None:
        agent_commands(flown, 1.0, own, seen)

    return each_alone, as_flown


def run(quick: bool = False) -> list[Figure]:
    figures: list[Figure] = []
    repeats = 20 if quick else 200
    with tempfile.TemporaryDirectory() as tmp:
        for n_aircraft, (clusters, followers) in SIZES.items():
            path = generated_mission(clusters, followers, Path(tmp))
            mission, h, step, laws_only = _vectorised_step(path)
            step()
            full_ms = _best_ms(step, repeats)
            laws_ms = _best_ms(laws_only, repeats)
            figures.append(Figure(
                "4 control step", f"{n_aircraft} agents, vectorised laws + setpoints", full_ms, "ms",
                "≤ 1" if n_aircraft == 1000 else "", at_most(full_ms, 1.0) if n_aircraft == 1000 else None,
                detail={"laws_only_ms": round(laws_ms, 4)},
            ))  # fmt: skip
            each_alone, as_flown = _agent_steps(mission, h)
            flown_ms = _best_ms(as_flown, max(3, repeats // 10))
            figures.append(Figure(
                "4 control step", f"{n_aircraft} agents, as gcs fly and replay run them",
                flown_ms, "ms",
            ))  # fmt: skip
            if n_aircraft <= 100:
                alone_ms = _best_ms(each_alone, max(3, repeats // 10))
                figures.append(Figure(
                    "4 control step", f"{n_aircraft} agents, one command() call each", alone_ms, "ms",
                ))  # fmt: skip
    return figures
