"""What `gcs fly --distributed` does around the supervisor: agents' options, the merged record,
the summary and the exit status, as `gcs fly` (`gcs.flight.session`) does for one process."""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import signal
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.live import Live
from rich.table import Table

from gcs.bus.supervision import AgentStatus
from gcs.flight.fleet_summary import fleet_summary
from gcs.flight.objectives import failed_objectives
from gcs.flight.session import FlySettings, flight_metadata, summary_table
from gcs.flight.summary_file import write_summary
from gcs.flight.supervisor import AgentLaunch, SupervisorRun, supervise, supervise_remote
from gcs.mission.model import Mission
from gcs.record.merge import merge_recordings

log = logging.getLogger(__name__)


def agent_args(settings: FlySettings, law: str) -> tuple[str, ...]:
    """The options every agent shares with the supervisor's own."""
    args = ["--law", law, "--clock", "lockstep" if settings.lockstep else "realtime",
            "--discovery-timeout", str(settings.discovery_timeout_s),
            "--gcs-sysid", str(settings.gcs_sysid), "--gcs-compid", str(settings.gcs_compid)]  # fmt: skip
    if settings.duration_s is not None:
        args += ["--duration", str(settings.duration_s)]
    flags = {
        "prediction": settings.prediction,
        "disturbance-observer": settings.disturbance_observer,
        "preflight-gate": settings.preflight_gate,
        "separation-guard": settings.separation_guard,
    }
    args += [f"--{name}" if on else f"--no-{name}" for name, on in flags.items()]
    if settings.timing:
        args.append("--timing")
    if settings.signing_key_file is not None:
        args += ["--signing-key", str(settings.signing_key_file.resolve())]
    if settings.latency_compensation is not None:
        args.append(
            "--latency-compensation" if settings.latency_compensation else "--no-latency-compensation"
        )
    return tuple(args)


def run_distributed(
    console: Console, mission: Mission, mission_ref: str, settings: FlySettings, router: str,
    verbose: bool = False, kill_agent_at_s: dict[str, float] | None = None,
    router_outage: tuple[float, float] | None = None, zenoh_config_dir: Path | None = None,
    aircraft_per_agent: int = 1, spawn_ned_m: dict[str, tuple[float, float, float]] | None = None,
) -> int:  # fmt: skip
    """`zenoh_config_dir`: a secured bus, every role's configuration (gcs.bus.secure_config);
    `aircraft_per_agent`: how many aircraft each agent process flies (in mission order).
    Tests: `kill_agent_at_s`, these agents' processes SIGKILLed at these mission times;
    `router_outage`, the router closed at a mission time for some seconds; `spawn_ned_m`, these
    aircraft spawned here (FlyOptions.spawn_ned_m: the fleet is the supervisor's)."""
    law = settings.laws[0]
    path = settings.log_path(mission, law)
    work = path.with_name(f"{path.stem}-agents")
    launch = AgentLaunch(
        mission_ref,
        agent_args(settings, law),
        work,
        router,
        verbose,
        dict(kill_agent_at_s or {}),
        router_outage,
        zenoh_config_dir,
        aircraft_per_agent,
    )
    summary = asyncio.run(_flight(console, mission, law, settings, launch, path, spawn_ned_m or {}))
    return _verdict(console, mission, law, settings, summary, f"{path} (agents' own in {work})")


def _verdict(
    console: Console, mission: Mission, law: str, settings: FlySettings, summary: dict[str, Any], where: str
) -> int:
    failures = failed_objectives(mission, summary)
    console.print(summary_table(mission.name, {law: summary}))
    console.print(f"{law}: merged recording written to {where}")
    if settings.summary_json is not None:
        write_summary(settings.summary_json, summary)
    if failures:
        more = f" (+{len(failures) - 1} more)" if len(failures) > 1 else ""
        console.print(f"[red]objective failed[/red] {failures[0]}{more}")
        return 1
    console.print("[green]all objectives held[/green]")
    return 0


async def _flight(
    console: Console, mission: Mission, law: str, settings: FlySettings, launch: AgentLaunch, path: Path,
    spawn_ned_m: dict[str, tuple[float, float, float]],
) -> dict[str, Any]:  # fmt: skip
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    opts = settings.options(mission, law, None, stop, path)  # PX4 SIH keeps its folders beside the record
    opts = dataclasses.replace(opts, spawn_ned_m=spawn_ned_m)
    try:
        with Live(
            fleet_table("starting", {}, mission.agent_names), console=console, refresh_per_second=4
        ) as live:

            def progress(stage: str, statuses: dict[str, AgentStatus]) -> None:
                live.update(fleet_table(stage, statuses, mission.agent_names))

            run = await supervise(opts, launch, stop, progress)
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
    return _judged(mission, law, settings, run, path, stop.is_set())


def fleet_table(stage: str, statuses: dict[str, AgentStatus], names: tuple[str, ...]) -> Table:
    """The supervisor's live view: one row per aircraft, as its agent last reported."""
    table = Table(title=f"distributed flight: {stage}", title_justify="left")
    for column in ("aircraft", "phase", "pre-flight", "mission τ", "link", "error", "guard ticks", "agent"):
        table.add_column(column, justify="left" if column in ("aircraft", "phase", "agent") else "right")
    for name in names:
        s = statuses.get(name)
        if s is None:
            table.add_row(name, "[dim]not heard[/dim]", "", "", "", "", "", "")
            continue
        flying = s.mission_start_s is not None and s.phase == "mission"  # after it, τ would run on
        tau = f"{s.t_s - s.mission_start_s:.1f} s" if flying else ""
        link = "" if s.link_quality is None else f"{s.link_quality:.0%}"
        phase = f"[red]{s.phase}[/red]" if s.phase in ("failed", "lost", "unseen") else s.phase
        table.add_row(name, phase, s.gate, tau, link, _error(s), str(s.guard_ticks), f"{s.pid}@{s.host}")
    return table


def _error(s: AgentStatus) -> str:
    """A leader's formation error (m), a follower's velocity error (m/s): what its objectives judge."""
    if s.formation_error_m is not None:
        return f"{s.formation_error_m:.2f} m"
    if s.velocity_error_m_s is not None:
        return f"{s.velocity_error_m_s:.2f} m/s"
    return ""


def run_supervise(console: Console, mission: Mission, settings: FlySettings, router: str,
                  agents_dir: Path) -> int:  # fmt: skip
    """`gcs supervise`: the phases of agents started elsewhere, met at `router`; their records
    merged and judged if `agents_dir` holds them."""
    law = settings.laws[0]
    path = settings.log_path(mission, law)

    async def main() -> dict[str, Any]:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        try:
            with Live(fleet_table("waiting for agents", {}, mission.agent_names), console=console) as live:

                def progress(stage: str, statuses: dict[str, AgentStatus]) -> None:
                    live.update(fleet_table(stage, statuses, mission.agent_names))

                opts = settings.options(
                    mission, law, None, stop, path
                )  # PX4 SIH keeps its folders beside the record
                run = await supervise_remote(opts, router, agents_dir, stop, progress)
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
        await _summaries_written(run, SUMMARY_WAIT_S)
        return _judged(mission, law, settings, run, path, stop.is_set())

    return _verdict(
        console, mission, law, settings, asyncio.run(main()), f"{path} (agents' own in {agents_dir})"
    )


SUMMARY_WAIT_S = 15.0  # an agent writes its summary once its recording is closed


async def _summaries_written(run: SupervisorRun, within_s: float) -> None:
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline and not all(a.summary.exists() for a in run.agents):
        await asyncio.sleep(0.1)


def _judged(
    mission: Mission, law: str, settings: FlySettings, run: SupervisorRun, path: Path, interrupted: bool
) -> dict[str, Any]:
    """The fleet's summary from the agents' parts, written with the merged record."""
    parts = {a.name: a.record for a in run.agents if a.record.exists()}  # a group's part: its aircraft's
    processes = len({a.pid for a in run.agents})
    metadata = flight_metadata(mission, law, settings) | {"distributed": str(processes)}
    started = time.perf_counter()
    summary = fleet_summary(
        mission, parts, {a.name: a.summary for a in run.agents}, run, settings.autopilot_name,
        settings.positioning,
    )  # fmt: skip
    summary["log"] = str(path)
    summary["interrupted"] = interrupted
    if not parts:
        log.error("no agent left a recording: nothing to merge into %s", path)
        return summary
    failures = failed_objectives(mission, summary)
    files = list(dict.fromkeys(parts.values()))
    merge_recordings(files, path, summary=summary, extra_metadata=metadata, failures=failures)
    log.info("merged %d recordings in %.1f s", len(files), time.perf_counter() - started)
    return summary
