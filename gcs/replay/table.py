"""The replay's verdict as a rich table: the largest command difference per vehicle."""

from __future__ import annotations

from rich.table import Table

from gcs.replay.engine import ReplayResult


def _g(x: float) -> str:
    return "0" if x == 0 else f"{x:.3g}"


def replay_table(result: ReplayResult, tolerance: float) -> Table:
    f = result.flight
    what = f"{result.law}" + "".join(f", {k}={v:g}" for k, v in result.gains.items())
    title = f"replay of {f.path.name}: recorded {f.law}, replayed {what}, {result.ticks} ticks (largest Δ)"
    table = Table(title=title)
    for col in ("vehicle", "ticks", "|Δq|", "|Δthrust|", "|Δu| m/s²", "first Δ at τ", ""):
        table.add_column(col, justify="left" if col == "vehicle" else "right")
    for name, d in result.vehicles.items():
        first = "—" if d.first_diverged_tau_s is None else f"{d.first_diverged_tau_s:.2f} s"
        verdict = "[green]ok[/green]" if d.largest <= tolerance else "[red]differs[/red]"
        table.add_row(name, str(d.ticks), _g(d.q), _g(d.thrust), _g(d.u_m_s2), first, verdict)
    return table
