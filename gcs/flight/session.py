"""What `gcs fly` does around a flight: recording, progress, summary table, exit status."""

from __future__ import annotations

import asyncio
import logging
import signal
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.table import Table

from gcs.analysis.tables import summary_rows
from gcs.autopilot import AutopilotKind
from gcs.autopilot.px4_sih import Px4SihError
from gcs.bus.zenoh_bus import BusConfig
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, default_log_path, fly
from gcs.flight.summary_file import write_summary
from gcs.flight.timing import TickTiming
from gcs.mission.model import Mission
from gcs.record.flight_log import record_outcome
from gcs.record.recorder import FlightRecorder
from mavframe.signing import Verdict, load_key

if TYPE_CHECKING:
    from firmware_sim.config import LinkImpairment

log = logging.getLogger(__name__)
MESSAGE_COUNTS = ("sent", "received", "lost", "reordered", "duplicated", "stale")  # the table's order


@dataclass(frozen=True)
class FlySettings:
    """Everything `gcs fly` was asked for, parsed once by the CLI."""

    laws: tuple[str, ...] = ("finite-time",)
    lockstep: bool = True
    duration_s: float | None = None
    connect: tuple[str, ...] = ()
    record: Path | None = None
    summary_json: Path | None = None
    api_base_port: int = 14540
    fleet_base_port: int | None = None  # None: api_base_port + 40, as PX4 SITL
    qgc_link: bool = True
    gcs_sysid: int = 255
    gcs_compid: int = 190
    bus: BusConfig = field(default_factory=BusConfig)
    seed: int = 0  # the mock fleet's (impairments); recorded so a file reproduces its flight
    autopilot: AutopilotKind = "mock"
    px4_sih_dir: Path | None = None
    positioning: str = "gps"  # PX4 SIH: its own GPS and baro, or "mocap" (gcs.autopilot.sih_truth)
    prediction: bool = True  # the mission's prediction stage (off: measure what it brings)
    disturbance_observer: bool = True
    latency_compensation: bool | None = None  # None: the mission's [prediction] latency
    separation_guard: bool = True  # False: the paper's law untouched, whatever [safety] says
    preflight_gate: bool = True  # False: each aircraft arms when its own autopilot lets it
    ideal_mock: bool = False
    discovery_timeout_s: float = 30.0  # on the flight's clock; lockstep's first period: wall time
    link_impairment: LinkImpairment | None = None  # the mock fleet's impaired links (--link-*)
    timing: bool = False  # the loop's wall-clock timing and CPU into the summary (gcs.flight.timing)
    signing_key_file: Path | None = None  # MAVLink 2 signing on every link (mavframe.signing)

    judged_as: str | None = None  # `gcs supervise`: what the agents fly, for the objectives

    @property
    def autopilot_name(self) -> str:
        """Which objectives apply ([objectives.<this>]): mock, ideal-mock, px4-sih or connect."""
        if self.judged_as is not None:
            return self.judged_as
        if self.connect:
            return "connect"
        return "ideal-mock" if self.ideal_mock else self.autopilot

    def options(
        self, mission: Mission, law: str, recorder: Any, stop: asyncio.Event, log_path: Path | None = None
    ) -> FlyOptions:
        """`log_path`: the recording; PX4 SIH's instance folders are kept beside it."""
        px4_logs = None if log_path is None else log_path.with_name(f"{log_path.stem}-px4-sih")
        return FlyOptions(
            mission, law=law, lockstep=self.lockstep, duration_s=self.duration_s,  # type: ignore[arg-type]
            connect=self.connect, autopilot=self.autopilot, px4_sih_dir=self.px4_sih_dir,
            prediction=self.prediction, disturbance_observer=self.disturbance_observer,
            latency_compensation=self.latency_compensation, separation_guard=self.separation_guard,
            preflight_gate=self.preflight_gate,
            ideal_mock=self.ideal_mock,
            autopilot_log_dir=px4_logs, api_base_port=self.api_base_port,
            fleet_base_port=self.fleet_base_port or self.api_base_port + 40, gcs_link=self.qgc_link,
            gcs_sysid=self.gcs_sysid, gcs_compid=self.gcs_compid, bus=self.bus,
            seed=self.seed, recorder=recorder, stop=stop, discovery_timeout_s=self.discovery_timeout_s,
            link_impairment=self.link_impairment, positioning=self.positioning,  # type: ignore[arg-type]
            timing=TickTiming(1.0 / mission.control_rate_hz) if self.timing else None,
            signing_key=None if self.signing_key_file is None else load_key(self.signing_key_file),
        )  # fmt: skip

    def log_path(self, mission: Mission, law: str) -> Path:
        if self.record is None:
            return default_log_path(mission.name, law)
        if len(self.laws) == 1:
            return self.record
        return self.record.with_name(f"{self.record.stem}-{law}{self.record.suffix}")


def run_fly(console: Console, mission: Mission, settings: FlySettings) -> int:
    laws = list(settings.laws)
    summary_json = settings.summary_json
    summaries, failures = {}, {}
    for law in laws:
        try:
            summary = asyncio.run(_one_flight(console, mission, law, settings))
        except Px4SihError as exc:
            console.print(f"[red]error:[/red] {exc}")
            return 2
        except OSError as exc:  # a port already taken, mostly: say which and what to do
            console.print(
                f"[red]error:[/red] could not open the flight's UDP/zenoh sockets: {exc.strerror or exc}"
                f" (ports {settings.api_base_port}+i and the fleet's own; is another flight or PX4"
                " SITL running? choose others with --base-port / --fleet-base-port)"
            )
            return 2
        summaries[law] = summary
        failures[law] = failed_objectives(mission, summary)
    console.print(summary_table(mission.name, summaries))
    for law, summary in summaries.items():
        console.print(f"{law}: recording written to {summary['log']}")
    if summary_json is not None:
        payload = summaries[laws[0]] if len(laws) == 1 else summaries
        write_summary(summary_json, payload)
        console.print(f"summary written to {summary_json}")
    if len(laws) == 2:
        ft = summaries["finite-time"]["settle_time_s"].get("0.01")
        pd = summaries["pd"]["settle_time_s"].get("0.01")

        def fmt(v: float | None) -> str:
            return "never" if v is None else f"{v:.2f} s"

        verdict = "finite-time first" if ft is not None and (pd is None or ft < pd) else "PD not beaten"
        console.print(f"settle time at 0.01 m: finite-time {fmt(ft)}, PD {fmt(pd)} ({verdict})")
    bad = [f"{law}: {line}" for law, lines in failures.items() for line in lines]
    if bad:
        console.print(
            f"[red]objective failed[/red] {bad[0]}" + (f" (+{len(bad) - 1} more)" if len(bad) > 1 else "")
        )
        return 1
    console.print("[green]all objectives held[/green]")
    return 0


async def _one_flight(console: Console, mission: Mission, law: str, settings: FlySettings) -> dict[str, Any]:
    path = settings.log_path(mission, law)
    metadata = flight_metadata(mission, law, settings)
    recorder = FlightRecorder(path, metadata, {"mission.toml": Path(mission.source).read_text()})
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    opts = settings.options(mission, law, recorder, stop, path)
    try:
        with console.status(f"{law}: starting") as status:

            def progress(phase: str, t_s: float, tau: float | None) -> None:
                extra = "" if tau is None else f", mission t = {tau:5.1f} s"
                status.update(f"{law}: {phase}; sim t = {t_s:6.1f} s{extra}")

            result = await fly(opts, progress)
        summary = flight_summary(mission, result, str(path), metadata["autopilot"], settings.positioning)
        summary["interrupted"] = stop.is_set()
        if opts.timing is not None:
            summary["timing"] = opts.timing.report().as_dict()
        record_outcome(recorder, result.end_clock_s, summary, failed_objectives(mission, summary))
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
        recorder.close()
    return summary


def flight_metadata(mission: Mission, law: str, settings: FlySettings) -> dict[str, str]:
    """The recording's "flight" metadata: what flew, and how."""
    return {
        "mission": mission.name, "law": law, "clock": "lockstep" if settings.lockstep else "realtime",
        "command_line": " ".join(sys.argv), "software_version": _version(), "seed": str(settings.seed),
        "autopilot": settings.autopilot_name, "positioning": settings.positioning,
        "link_impairment": settings.link_impairment.describe() if settings.link_impairment else "none",
        "separation_guard": "on" if settings.separation_guard and mission.safety.separation_guard else "off",
        "signing": "off" if settings.signing_key_file is None else "on",
    }  # fmt: skip


def _version() -> str:
    from importlib.metadata import version

    return version("formation-gcs")


def summary_table(mission: str, summaries: dict[str, dict[str, Any]]) -> Table:
    table = Table(title=f"{mission}: full loop over MAVLink")
    table.add_column("")
    for law in summaries:
        table.add_column(law, justify="right")
    rows = {
        law: dict(summary_rows(s)) if "steady_formation_error_m" in s else {} for law, s in summaries.items()
    }
    first = next(iter(summaries.values()))
    labels = [label for label, _ in summary_rows(first)] if "steady_formation_error_m" in first else []
    for label in labels:
        table.add_row(label, *(rows[law].get(label, "") for law in summaries))
    table.add_row("real-time factor", *(_factor(s["real_time_factor"]) for s in summaries.values()))
    if any("timing" in s for s in summaries.values()):
        distributed = "agents" in first.get("timing", {})
        for label, of_agents, cell in TIMING_ROWS:
            label += f" ({of_agents})" if distributed else ""
            table.add_row(label, *(cell(s["timing"]) if "timing" in s else "-" for s in summaries.values()))
    table.add_row(
        "follower ticks saturated", *(str(s["saturated_follower_ticks"]) for s in summaries.values())
    )
    table.add_row("separation guard: ticks changed", *(_guard(s) for s in summaries.values()))
    table.add_row("transit guard: periods changed", *(_transit(s) for s in summaries.values()))
    table.add_row("stale telemetry: periods braked", *(_stale(s) for s in summaries.values()))
    table.add_row("MAVLink signing: frames dropped", *(_signing(s) for s in summaries.values()))
    closest = (_closest(s.get("closest_pair")) for s in summaries.values())
    table.add_row("closest pair, whole flight", *closest)
    if any(s.get("closest_pair_truth") for s in summaries.values()):
        truth = (_closest(s.get("closest_pair_truth")) for s in summaries.values())
        table.add_row("closest pair, simulator's truth", *truth)
    if any(_slowest_clock(s) for s in summaries.values()):
        clocks = (_slowest_clock(s) or "-" for s in summaries.values())
        table.add_row("autopilot clock / ours, slowest", *clocks)
    for name in first["messages"]:
        cells = []
        for s in summaries.values():
            m = s["messages"][name]
            cells.append(" / ".join(str(m[k]) for k in MESSAGE_COUNTS))
        table.add_row(f"{name}: {' / '.join(MESSAGE_COUNTS)}", *cells)
    table.add_row("final phases", *(_phases(s["phases"]) for s in summaries.values()))
    return table


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f} ms"


# --timing: one process's figures, or the agents' (gcs.flight.fleet_summary.fleet_timing): the
# lowest agent's rate, the worst agent's latency, the median agent's CPU
TIMING_ROWS = (
    ("control rate, wall clock", "lowest agent", lambda t: f"{t['rate_hz']:.1f} Hz"),
    ("missed deadlines", "all agents", lambda t: f"{t['missed_deadlines']} of {t['periods']}"),
    ("telemetry → setpoint p99", "worst agent", lambda t: _ms(t["latency_p99_ms"])),
    ("CPU per control period, per process", "median agent", lambda t: _ms(t["cpu_ms_per_period"])),
)


def _stale(summary: dict[str, Any]) -> str:
    """Periods braked on stale telemetry (gcs.flight.stale_watch), all aircraft, and the worst."""
    spells = summary.get("stale_telemetry")
    if spells is None:
        return "off"
    if not spells:
        return "0"
    worst = max(spells, key=lambda n: spells[n]["periods"])
    total = sum(s["periods"] for s in spells.values())
    return f"{total} ({len(spells)} aircraft; {worst}: {spells[worst]['longest_s']:.2f} s)"


def _transit(summary: dict[str, Any]) -> str:
    """Periods the transit guard (gcs.flight.transit_stage) changed, all aircraft, and the most changed."""
    t = summary.get("transit_guard")
    if t is None:
        return "off"
    periods = t["periods"]
    if not periods:
        return "0"
    most = max(periods, key=periods.__getitem__)
    return f"{sum(periods.values())} ({len(periods)} aircraft; {most}: {periods[most]})"


def _slowest_clock(summary: dict[str, Any]) -> str | None:
    rates = {n: r for n, r in (summary.get("autopilot_clock_rate") or {}).items() if r is not None}
    if not rates:
        return None
    name = min(rates, key=rates.__getitem__)
    return f"{rates[name]:.2f} ({name})"


def _guard(summary: dict[str, Any]) -> str:
    g = summary.get("separation_guard") or {"on": False}
    if not g["on"]:
        return "off"
    return f"{g['intervention_ticks']} (at {g['min_separation_m']} m)"


def _signing(summary: dict[str, Any]) -> str:
    signing = summary.get("signing") or {"on": False}
    if not signing["on"]:
        return "off"
    dropped: dict[str, int] = {}
    for counts in signing["received"].values():
        for verdict, n in counts.items():
            if n and not Verdict(verdict).accepted:
                dropped[verdict] = dropped.get(verdict, 0) + n
    return "on, none dropped" if not dropped else "on: " + ", ".join(f"{n} {v}" for v, n in dropped.items())


def _closest(pair: dict[str, Any] | None) -> str:
    if pair is None:
        return "-"
    a, b = pair["pair"]
    return f"{pair['distance_m']:.3g} m, {a}/{b} ({pair['phases'][0]})"


def _factor(real_time_factor: float | None) -> str:
    return "-" if real_time_factor is None else f"{real_time_factor:.1f}×"  # None: no period ran


def _phases(phases: dict[str, str]) -> str:
    counts: dict[str, int] = {}
    for p in phases.values():
        counts[p] = counts.get(p, 0) + 1
    return ", ".join(f"{n} {k}" for k, n in counts.items())
