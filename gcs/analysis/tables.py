"""Rich tables of flight and simulation summaries, shared by `gcs simulate` and `gcs fly`."""

from __future__ import annotations

from typing import Any

from rich.table import Table


def _fmt(value: Any, unit: str = "", digits: int = 3) -> str:
    if value is None:
        return "never"
    if isinstance(value, float):
        return f"{value:.{digits}g}{unit}"
    return f"{value}{unit}"


def summary_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    settle = summary["settle_time_s"]  # the usual thresholds, and an objective's own
    thresholds = sorted(settle, key=float, reverse=True)
    rows = [(f"settle time, e ≤ {h} m", _fmt(settle[h], " s", 4)) for h in thresholds]
    rows += [
        ("steady formation error (last 10 s)", _fmt(summary["steady_formation_error_m"], " m")),
        ("follower velocity error, RMS", _fmt(summary["follower_velocity_error_m_s"], " m/s")),
        ("follower offset drift, max", _fmt(summary["follower_offset_drift_m"], " m")),
        ("minimum separation", _fmt(summary["min_separation_m"], " m")),
        ("leader |u| / bound (4.22), max", _fmt(summary["leader_accel_bound_ratio"])),
        ("follower |sat(u)|, max", _fmt(summary["follower_input_max"], " m/s²")),
        ("min β_f", _fmt(summary["min_beta"], "", 5)),
        ("formation time, simulated", _fmt(summary["sim_time_s"], " s")),
    ]
    if "flight_sim_time_s" in summary:  # a flight: take-off and landing too, on the flight's clock
        rows.append(("flight, take-off to landing, simulated", _fmt(summary["flight_sim_time_s"], " s")))
    rows.append(("wall time", _fmt(summary.get("wall_time_s"), " s")))
    return rows


def simulation_table(
    mission: str, summaries: list[dict[str, Any]], ratios: dict[str, float | None] | None
) -> Table:
    table = Table(title=f"{mission}: ideal model")
    table.add_column("")
    for s in summaries:
        table.add_column(s["law"], justify="right")
    if ratios is not None:
        table.add_column("FT / PD", justify="right")
    columns = [summary_rows(s) for s in summaries]
    for index, (label, _) in enumerate(columns[0]):
        cells = [col[index][1] for col in columns]
        if ratios is not None:
            h = label.split("≤ ")[-1].split(" m")[0] if label.startswith("settle") else None
            cells.append(_fmt(ratios.get(h)) if h else "")
        table.add_row(label, *cells)
    return table
