"""The tolerance map's heat maps and table (bench.bench_links), for docs/links.md."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

START = "<!-- links table: written by python -m bench.bench_links -->"
END = "<!-- end of links table -->"


def _columns(rows: list[dict[str, Any]]) -> list[tuple[float, float]]:
    return sorted({(r["latency_ms"], r["jitter_ms"]) for r in rows})


def _losses(rows: list[dict[str, Any]]) -> list[float]:
    return sorted({r["loss"] for r in rows})


def _mm(value: float | None) -> str:
    return "—" if value is None else f"{1000 * value:.2g}"


def _settle(row: dict[str, Any], threshold: str = "0.05") -> str:
    t = row["settle_time_s"].get(threshold)
    return "never" if t is None else f"{t:.2f}"


def heat_maps(rows: list[dict[str, Any]], folder: Path) -> list[Path]:
    """One figure: steady formation error per cell (colour, log scale), annotated with it in mm
    and the settle time at 5 cm; a panel per law and compensation setting."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import LogNorm

    panels = sorted({(r["law"], r["compensation"]) for r in rows}, key=lambda p: (p[0], not p[1]))
    columns, losses = _columns(rows), _losses(rows)
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 3.8), squeeze=False)
    norm = LogNorm(vmin=1e-4, vmax=3.0)
    image = None
    for ax, (law, comp) in zip(axes[0], panels, strict=True):
        grid = np.full((len(losses), len(columns)), np.nan)
        for r in rows:
            if (r["law"], r["compensation"]) != (law, comp):
                continue
            i, j = losses.index(r["loss"]), columns.index((r["latency_ms"], r["jitter_ms"]))
            grid[i, j] = max(r["steady_formation_error_m"] or math.nan, 1e-4)
            lost = " lost" if r["vehicles_lost"] else ""
            steady_mm = 1000 * (r["steady_formation_error_m"] or math.nan)
            ax.text(j, i, f"{steady_mm:.2g} mm\n{_settle(r)} s{lost}", ha="center", va="center",
                    fontsize=6.5)  # fmt: skip
        image = ax.imshow(grid, norm=norm, cmap="viridis_r", aspect="auto")
        ax.set_xticks(range(len(columns)), [f"{a:g}+{b:g}" for a, b in columns], fontsize=7)
        ax.set_yticks(range(len(losses)), [f"{100 * x:g} %" for x in losses], fontsize=7)
        ax.set_xlabel("latency + jitter, ms")
        if ax is axes[0][0]:
            ax.set_ylabel("loss, both ways")
        ax.set_title(f"{law}, compensation {'on' if comp else 'off'}", fontsize=9)
    fig.colorbar(image, ax=axes[0].tolist(), label="steady formation error, m")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "links-tolerance.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return [path]


def markdown_table(report: dict[str, Any]) -> str:
    m = report["machine"]
    lines = [
        START,
        f"Measured {m['date_utc'][:10]}, commit {m['commit']}, load {m['load_1m_5m_15m'][0]:.1f}, "
        f"{len(report['cells'])} lockstep flights in {report['wall_s'] / 60:.0f} min.",
        "",
        "| law | compensation | loss | latency + jitter, ms | settle 5 cm, s | settle 1 cm, s "
        "| steady error, mm | follower vel. error, m/s | min separation, m | closest, whole flight, m "
        "| guard ticks | lost | frames lost / reordered / duplicated | objectives |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in report["cells"]:
        f = r["frames"]
        lines.append(
            f"| {r['law']} | {'on' if r['compensation'] else 'off'} | {100 * r['loss']:g} % "
            f"| {r['latency_ms']:g} + {r['jitter_ms']:g} | {_settle(r)} | {_settle(r, '0.01')} "
            f"| {_mm(r['steady_formation_error_m'])} | {r['follower_velocity_error_m_s']:.3f} "
            f"| {r['min_separation_m']:.3f} | {_m(r.get('closest_pair_whole_flight_m'))} "
            f"| {r.get('guard_intervention_ticks', '-')} | {', '.join(r['vehicles_lost']) or 'none'} "
            f"| {f['lost']} / {f['reordered']} / {f['duplicated']} "
            f"| {'held' if not r['objectives_failed'] else r['objectives_failed'][0]} |"
        )
    lines.append(END)
    return "\n".join(lines)


def _m(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def rewrite_page(path: Path, table: str) -> None:
    """Replace the table between the markers (or append it) and keep the rest of the page."""
    text = path.read_text(encoding="utf-8") if path.exists() else "# Links\n\n"
    if START in text and END in text:
        head, rest = text.split(START, 1)
        text = head + table + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + table + "\n"
    path.write_text(text, encoding="utf-8")
