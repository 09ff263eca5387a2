"""The report's figures, after the paper's Figures 3–5, drawn with matplotlib's Agg backend."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from gcs.analysis.metrics import SETTLE_THRESHOLDS_M, formation_error, settle_time
from gcs.control.hierarchy import Hierarchy, build_hierarchy
from gcs.report.flight_data import FlightData

DPI = 100
SIZE_IN = (12.0, 7.0)  # every figure: 1200 × 700 px
AXES = "xyz"


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def leaders_figure(data: FlightData, path: Path) -> Path:
    """Figure 3: positions and velocities of l0 and the cluster leaders, per axis."""
    tr, h = data.trace, build_hierarchy(data.flight.mission)
    fig, axes = plt.subplots(2, 3, figsize=SIZE_IN, sharex=True, layout="constrained")
    for k in range(3):
        for row, (l0, lead, unit) in enumerate(
            ((tr.l0_pos_m, tr.leader_pos_m, "m"), (tr.l0_vel_m_s, tr.leader_vel_m_s, "m/s"))
        ):
            ax = axes[row, k]
            ax.plot(tr.t_s, l0[:, k], "k--", lw=1.2, label=data.flight.mission.exogenous.name)
            for i, name in enumerate(h.leader_names):
                ax.plot(tr.t_s, lead[:, i, k], lw=1.0, label=name)
            ax.set_ylabel(f"{'p' if row == 0 else 'v'}_{AXES[k]} ({unit})")
            ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("mission time τ (s)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{data.flight.mission.name}, {data.flight.law}: l0 and the cluster leaders")
    return _save(fig, path)


def followers_figure(data: FlightData, path: Path) -> Path:
    """Figure 4: each follower's velocity against its cluster leader's, per axis."""
    tr, h = data.trace, build_hierarchy(data.flight.mission)
    fig, axes = plt.subplots(3, 1, figsize=SIZE_IN, sharex=True, layout="constrained")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, ax in enumerate(axes):
        for i, name in enumerate(h.leader_names):
            c = colors[i % len(colors)]
            ax.plot(tr.t_s, tr.leader_vel_m_s[:, i, k], color=c, lw=2.0, label=name)
            for j in np.nonzero(h.leader_of_follower == i)[0]:
                ax.plot(tr.t_s, tr.follower_vel_m_s[:, j, k], color=c, lw=0.8, ls="--",
                        label=h.follower_names[j])  # fmt: skip
        ax.set_ylabel(f"v_{AXES[k]} (m/s)")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("mission time τ (s)")
    axes[0].legend(fontsize=7, ncol=6)
    fig.suptitle("followers (dashed) against their cluster leader (solid)")
    return _save(fig, path)


def trajectories_figure(data: FlightData, path: Path, instants: int = 4) -> Path:
    """Figure 5: 3D trajectories, the leaders' triangle drawn at a few instants."""
    tr, h = data.trace, build_hierarchy(data.flight.mission)
    fig = plt.figure(figsize=SIZE_IN, layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.plot(*tr.l0_pos_m.T, "k--", lw=1.2, label=data.flight.mission.exogenous.name)
    for i, name in enumerate(h.leader_names):
        ax.plot(*tr.leader_pos_m[:, i].T, lw=1.2, label=name)
    for j in range(len(h.follower_names)):
        ax.plot(*tr.follower_pos_m[:, j].T, lw=0.5, color="0.6")
    for idx in np.linspace(0, len(tr.t_s) - 1, instants).astype(int):
        tri = np.vstack([tr.leader_pos_m[idx], tr.leader_pos_m[idx][:1]])
        ax.plot(*tri.T, color="tab:red", lw=1.5)
        ax.text(*tr.leader_pos_m[idx].mean(axis=0), f"τ={tr.t_s[idx]:.0f} s", fontsize=8)
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_zlabel("z up (m)")
    ax.legend(fontsize=8)
    ax.set_title("trajectories (paper frame); followers grey, the leaders' triangle at a few instants")
    return _save(fig, path)


def error_figure(flights: list[FlightData], path: Path) -> Path:
    """The formation error e(t) on a log scale, the settle thresholds marked; with two
    flights, both overlaid and both settle times annotated."""
    fig, ax = plt.subplots(figsize=SIZE_IN, layout="constrained")
    target = flights[0].flight.mission.objectives.settle_threshold_m
    for h in SETTLE_THRESHOLDS_M:
        ax.axhline(h, color="0.5", lw=0.8, ls=":")
        ax.text(0.0, h, f" {h} m", va="bottom", fontsize=8, color="0.4")
    for n, data in enumerate(flights):
        hier: Hierarchy = build_hierarchy(data.flight.mission)
        err = formation_error(data.trace, hier)
        line = ax.semilogy(data.trace.t_s, np.maximum(err, 1e-9), lw=1.2, label=f"{data.flight.law}")[0]
        ts = settle_time(data.trace.t_s, err, target)
        if ts is not None:
            ax.axvline(ts, color=line.get_color(), lw=1.0, ls="--")
            ax.annotate(f"{data.flight.law}: settles to {target} m at {ts:.2f} s", (ts, target),
                        xytext=(8, 30 + 22 * n), textcoords="offset points", color=line.get_color(),
                        arrowprops={"arrowstyle": "->", "color": line.get_color()})  # fmt: skip
    ax.set_xlabel("mission time τ (s)")
    ax.set_ylabel("formation error e (m)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("formation error, max over leaders and axes")
    return _save(fig, path)
