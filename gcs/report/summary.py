"""The report's markdown summary: the same rows and numbers as `gcs fly`'s table."""

from __future__ import annotations

from pathlib import Path

from gcs.analysis.tables import summary_rows
from gcs.report.flight_data import FlightData

_ROUTINE = ("phase", "landed_state", "mode", "armed", "disarmed")  # per vehicle: left to the file


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def summary_markdown(flights: list[FlightData], figures: list[Path]) -> str:
    first = flights[0]
    meta = first.flight.metadata
    lines = [f"# Flight report: {first.flight.mission.name}", ""]
    for data in flights:
        m = data.flight.metadata
        lines.append(
            f"- `{data.flight.path.name}`: law {data.flight.law}, clock {m.get('clock', '?')}, "
            f"software {m.get('software_version', '?')}, seed {m.get('seed', '?')}"
        )
        if data.truncated:
            lines.append(f"  - **truncated**: {data.truncated}")
    if meta.get("command_line"):
        lines.append(f"- command line: `{meta['command_line']}`")
    lines += ["", _row(["", *(d.flight.law for d in flights)]), _row(["---"] * (len(flights) + 1))]
    columns = [dict(summary_rows(d.summary)) for d in flights]
    for label in columns[0]:
        lines.append(_row([label, *(c.get(label, "") for c in columns)]))
    for label, key in (("follower ticks saturated", "saturated_follower_ticks"),
                       ("setpoints limited", "limited_setpoint_ticks")):  # fmt: skip
        lines.append(_row([label, *(str(d.summary[key]) for d in flights)]))
    for name in first.summary["messages"]:
        cells = []
        for d in flights:
            msg = d.summary["messages"].get(name, {})
            cells.append(f"{msg.get('sent', '')} / {msg.get('received', '')}")
        lines.append(_row([f"{name}: MAVLink frames sent / received", *cells]))
    lines.append(_row(["final phases", *(_phases(d.summary["phases"]) for d in flights)]))
    lines += ["", "## Events", ""]
    for data in flights:
        notable = [e for e in data.events if e["vehicle"] is None or e["kind"] not in _ROUTINE]
        lines.append(f"{data.flight.law}:")
        lines += [f"- {e['t_s']:.2f} s {e['kind']} {e['vehicle'] or ''} {e['detail']}" for e in notable]
        lines.append("")
    lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    return "\n".join(lines) + "\n"


def _phases(phases: dict[str, str]) -> str:
    counts: dict[str, int] = {}
    for p in phases.values():
        counts[p] = counts.get(p, 0) + 1
    return ", ".join(f"{n} {k}" for k, n in counts.items())
