"""`python -m tools.conformance`: both autopilots, the side-by-side table, the doc's table."""

from __future__ import annotations

import argparse
import asyncio
import datetime
import json
import logging
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from tools.conformance.rows import Row, rows
from tools.conformance.session import run

START, END = "<!-- conformance table: written by python -m tools.conformance -->", "<!-- end of table -->"


def main() -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.conformance", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="land on command instead of waiting out the RTL")
    ap.add_argument("--json", type=Path, help="write both sets of figures here")
    ap.add_argument("--markdown", type=Path, help="replace the table between the markers in this file")
    ap.add_argument("--px4-sih-dir", type=Path, default=None)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    console = Console()
    figures: dict[str, Any] = {}
    for kind in ("mock", "px4-sih"):
        with console.status(f"flying the conformance script against {kind} (about a minute)"):
            figures[kind] = asyncio.run(run(kind, quick=args.quick, px4_sih_dir=args.px4_sih_dir))
    table_rows = rows(figures["mock"], figures["px4-sih"])
    console.print(_table(table_rows))
    bad = [r for r in table_rows if r.ok is False]
    console.print(f"{len(table_rows) - len(bad)} of {len(table_rows)} rows inside tolerance or informational")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2, default=str) + "\n")
    if args.markdown:
        _write_markdown(args.markdown, table_rows, args.quick)
        console.print(f"table written to {args.markdown}")
    return 0


def _table(table_rows: list[Row]) -> Table:
    t = Table(title="mock vs PX4 SIH: one scripted pymavlink client")
    for col in ("", "mock", "PX4 SIH", "tolerance", ""):
        t.add_column(col)
    for r in table_rows:
        mark = "" if r.ok is None else "[green]ok[/green]" if r.ok else "[red]out[/red]"
        t.add_row(r.label, r.mock, r.px4, r.tolerance, mark)
    return t


def _write_markdown(path: Path, table_rows: list[Row], quick: bool) -> None:
    commit = subprocess.run(
        ["git", "describe", "--always", "--dirty"], capture_output=True, text=True
    ).stdout.strip()
    load = os.getloadavg()[0]
    stamp = datetime.date.today().isoformat()
    lines = [
        START,
        f"Measured {stamp}, commit {commit}, 1-minute load {load:.1f}, the {'quick' if quick else 'full'}"
        " script.",
        "",
        "| behaviour | mock | PX4 SIH | tolerance | inside |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in table_rows:
        mark = "—" if r.ok is None else "yes" if r.ok else "**no**"
        note = f" ({r.note})" if r.note else ""
        lines.append(f"| {r.label}{note} | {r.mock} | {r.px4} | {r.tolerance} | {mark} |")
    lines.append(END)
    text = path.read_text() if path.exists() else f"# Conformance\n\n{START}\n{END}\n"
    head, _, rest = text.partition(START)
    _, _, tail = rest.partition(END)
    path.write_text(head + "\n".join(lines) + tail)


if __name__ == "__main__":
    sys.exit(main())
