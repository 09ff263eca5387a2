"""`gcs report`: load one flight (or two, to compare) and write figures and summary.md."""

from __future__ import annotations

import logging
from pathlib import Path

from gcs.report import figures
from gcs.report.flight_data import FlightData, load_flight
from gcs.report.summary import summary_markdown

log = logging.getLogger(__name__)


def default_out_dir(path: Path) -> Path:
    return path.with_name(f"{path.stem}-report")


def write_report(path: Path, compare: Path | None = None, out: Path | None = None) -> list[Path]:
    """Every file written: the PNG figures, then summary.md."""
    out = out or default_out_dir(path)
    out.mkdir(parents=True, exist_ok=True)
    flights: list[FlightData] = [load_flight(path)]
    if compare is not None:
        flights.append(load_flight(compare))
    main = flights[0]
    written = [
        figures.leaders_figure(main, out / "leaders.png"),
        figures.followers_figure(main, out / "followers.png"),
        figures.trajectories_figure(main, out / "trajectories.png"),
        figures.error_figure(flights, out / "formation_error.png"),
    ]
    summary = out / "summary.md"
    summary.write_text(summary_markdown(flights, written), encoding="utf-8")
    log.info("report of %s written to %s", path, out)
    return [*written, summary]
