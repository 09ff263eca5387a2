"""`gcs`: thin command line over the library. Parses, sets up logging, calls, prints."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.logging import RichHandler

from gcs.analysis.tables import simulation_table
from gcs.mission import MissionConfigError, load_mission

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
console = Console()
MissionOpt = Annotated[str, typer.Option("--mission", help="Name in configs/missions/ or a path.")]


@app.callback()
def _root() -> None:
    """Ground control for finite-time hierarchical quadrotor formations."""


def _setup_logging(verbose: bool) -> None:
    """Warnings from everything; the flight's own milestones at INFO; all of it with --verbose."""
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.WARNING,
        format="%(message)s",
        handlers=[RichHandler(console=console, show_path=False)],
    )
    if not verbose:
        logging.getLogger("gcs.flight").setLevel(logging.INFO)


def _mission(name: str):  # type: ignore[no-untyped-def]
    try:
        return load_mission(name)
    except MissionConfigError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from exc


def _write_json(path: Path | None, payload: dict[str, Any]) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
        console.print(f"summary written to {path}")


@app.command()
def simulate(
    mission: MissionOpt = "triangle",
    law: Annotated[str, typer.Option(help="finite-time or pd")] = "finite-time",
    leader: Annotated[str, typer.Option(help="reference: l0 on the curve; vehicle: l0 tracks it")] = (
        "reference"
    ),
    disturbance: Annotated[bool | None, typer.Option("--disturbance/--no-disturbance")] = None,
    duration: Annotated[float | None, typer.Option(help="Simulated seconds.")] = None,
    dt: Annotated[float | None, typer.Option(help="RK4 step, s (default from mission: 1 ms).")] = None,
    compare: Annotated[bool, typer.Option(help="Run both laws side by side.")] = False,
    summary_json: Annotated[Path | None, typer.Option(help="Write the summary as JSON.")] = None,
    verbose: bool = False,
) -> None:
    """Ideal-model simulation (models (3.2) and (4.1), RK4), no MAVLink."""
    from gcs.sim.ideal import Scenario
    from gcs.sim.run import run_ideal, settle_ratios

    _setup_logging(verbose)
    if law not in ("finite-time", "pd") or leader not in ("reference", "vehicle"):
        console.print("[red]error:[/red] --law is finite-time or pd; --leader is reference or vehicle")
        raise typer.Exit(2)
    m = _mission(mission)
    laws = ["finite-time", "pd"] if compare else [law]
    results = {}
    with console.status("") as status:
        for name in laws:

            def progress(t: float, name: str = name) -> None:
                status.update(f"simulating {name}: t = {t:5.1f} s")

            scenario = Scenario(name, leader, disturbance, duration, dt)  # type: ignore[arg-type]
            results[name] = run_ideal(m, scenario, progress)
    ratios = settle_ratios(results["finite-time"], results["pd"]) if compare else None
    console.print(simulation_table(m.name, list(results.values()), ratios))
    if compare:
        _write_json(summary_json, {**results, "settle_ratio_ft_over_pd": ratios})
    else:
        _write_json(summary_json, results[law])


@app.command("fly")
def fly_command(
    mission: MissionOpt = "triangle",
    law: Annotated[str, typer.Option(help="finite-time or pd")] = "finite-time",
    compare: Annotated[bool, typer.Option(help="Fly both laws, one after the other.")] = False,
    clock: Annotated[
        str | None,
        typer.Option(
            help="lockstep (as fast as the CPU allows) or realtime; default: lockstep "
            "with the built-in fleet, realtime with --connect"
        ),
    ] = None,
    duration: Annotated[float | None, typer.Option(help="Mission seconds (default: mission's).")] = None,
    connect: Annotated[
        list[str] | None, typer.Option(help="A MAVLink URL per aircraft, in fleet order (real PX4).")
    ] = None,
    autopilot: Annotated[
        str, typer.Option(help="Vehicles to start: mock (in-process firmware_sim) or px4-sih (PX4 SITL).")
    ] = "mock",
    px4_sih_dir: Annotated[
        Path | None, typer.Option(help="PX4 SIH build (default $PX4_SIH_DIR, then ../shared/px4-sih).")
    ] = None,
    record: Annotated[
        Path | None, typer.Option(help="MCAP file (default logs/<time>-<mission>-<law>.mcap).")
    ] = None,
    summary_json: Annotated[Path | None, typer.Option(help="Write the summary as JSON.")] = None,
    base_port: Annotated[int, typer.Option(help="UDP port of aircraft 0; aircraft i uses +i.")] = 14540,
    fleet_base_port: Annotated[
        int | None, typer.Option(help="Mock fleet's own ports (default base-port + 40, as PX4 SITL).")
    ] = None,
    qgc_link: Annotated[bool, typer.Option(help="Mock fleet also talks to a GCS on 14550.")] = True,
    gcs_sysid: Annotated[int, typer.Option(help="Our MAVLink system id.")] = 255,
    gcs_compid: Annotated[int, typer.Option(help="Our MAVLink component id.")] = 190,
    zenoh_listen: Annotated[list[str] | None, typer.Option(help="zenoh endpoint to listen on.")] = None,
    zenoh_connect: Annotated[list[str] | None, typer.Option(help="zenoh endpoint to connect to.")] = None,
    seed: Annotated[int, typer.Option(help="Mock fleet seed (recorded in the file).")] = 0,
    prediction: Annotated[
        bool, typer.Option(help="Predict states over the actuation delay (mission [prediction]).")
    ] = True,
    disturbance_observer: Annotated[
        bool, typer.Option(help="Compensate unmodelled accelerations (mission [disturbance_observer]).")
    ] = True,
    ideal_mock: Annotated[
        bool, typer.Option(help="The mock as the paper's model: no actuation delay, no estimator error.")
    ] = False,
    verbose: bool = False,
) -> None:
    """Fly the formation over MAVLink: the mock PX4 fleet, PX4 SIH (--autopilot px4-sih), or --connect."""
    from gcs.autopilot import AUTOPILOT_KINDS
    from gcs.bus.zenoh_bus import BusConfig
    from gcs.flight.session import FlySettings, run_fly

    _setup_logging(verbose)
    clock = clock or ("realtime" if connect or autopilot == "px4-sih" else "lockstep")
    if law not in ("finite-time", "pd") or clock not in ("lockstep", "realtime"):
        console.print("[red]error:[/red] --law is finite-time or pd; --clock is lockstep or realtime")
        raise typer.Exit(2)
    if autopilot not in AUTOPILOT_KINDS:
        kinds = ", ".join(AUTOPILOT_KINDS)
        console.print(f"[red]error:[/red] --autopilot is one of {kinds}, not {autopilot!r}")
        raise typer.Exit(2)
    if autopilot == "px4-sih" and clock == "lockstep":
        console.print(
            "[red]error:[/red] PX4 SIH runs on the wall clock: --autopilot px4-sih needs --clock realtime"
        )
        raise typer.Exit(2)
    if ideal_mock and (connect or autopilot != "mock"):
        console.print("[red]error:[/red] --ideal-mock shapes the built-in mock fleet only")
        raise typer.Exit(2)
    if connect and autopilot != "mock":
        console.print("[red]error:[/red] --connect flies vehicles someone else runs: leave out --autopilot")
        raise typer.Exit(2)
    if not (1 <= gcs_sysid <= 255 and 0 <= gcs_compid <= 255):
        console.print("[red]error:[/red] --gcs-sysid is 1..255 and --gcs-compid 0..255")
        raise typer.Exit(2)
    m = _mission(mission)
    bus = BusConfig(listen=tuple(zenoh_listen or BusConfig().listen), connect=tuple(zenoh_connect or ()))
    settings = FlySettings(
        laws=("finite-time", "pd") if compare else (law,), lockstep=clock == "lockstep",
        duration_s=duration, connect=tuple(connect or ()), record=record, summary_json=summary_json,
        api_base_port=base_port, fleet_base_port=fleet_base_port, qgc_link=qgc_link,
        gcs_sysid=gcs_sysid, gcs_compid=gcs_compid, bus=bus, seed=seed,
        autopilot=autopilot, px4_sih_dir=px4_sih_dir, prediction=prediction,  # type: ignore[arg-type]
        disturbance_observer=disturbance_observer, ideal_mock=ideal_mock,
    )  # fmt: skip
    raise typer.Exit(run_fly(console, m, settings))


@app.command("generate-mission")
def generate_mission(
    clusters: Annotated[int, typer.Option(help="M: cluster leaders on a ring.")],
    followers: Annotated[int, typer.Option(help="F: followers per cluster.")],
    out: Annotated[Path | None, typer.Option(help="Write here (default: print).")] = None,
) -> None:
    """A mission like the triangle with M clusters of F followers (1 + M + M·F aircraft)."""
    from gcs.mission.generate import generate_mission_toml

    try:
        text = generate_mission_toml(clusters, followers)
    except ValueError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from exc
    if out is None:
        typer.echo(text)
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
        console.print(f"mission with {1 + clusters + clusters * followers} aircraft written to {out}")


def _gains(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            console.print(f"[red]error:[/red] --gain {item!r}: expected NAME=NUMBER, e.g. k1=3.0")
            raise typer.Exit(2)
    return out


@app.command("replay")
def replay_command(
    file: Annotated[Path, typer.Argument(help="A flight recording (.mcap).")],
    check: Annotated[bool, typer.Option(help="Exit 1 if any setpoint differs beyond --tolerance.")] = False,
    tolerance: Annotated[float, typer.Option(help="Largest allowed |Δq|, |Δthrust|, |Δu|.")] = 0.0,
    law: Annotated[str | None, typer.Option(help="Replay with another law: finite-time or pd.")] = None,
    gain: Annotated[
        list[str] | None, typer.Option(help="Override a gain, e.g. k1=3.0 or follower.upsilon=2 (repeat).")
    ] = None,
    verbose: bool = False,
) -> None:
    """Re-run a recorded flight's controllers on its recorded inputs and compare the setpoints."""
    from gcs.replay.engine import replay
    from gcs.replay.recorded import ReplayError
    from gcs.replay.table import replay_table

    _setup_logging(verbose)
    try:
        result = replay(file, law, _gains(gain or []))
    except ReplayError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from exc
    console.print(replay_table(result, tolerance))
    if result.truncated:
        tau = "no tick" if result.last_tau_s is None else f"mission time {result.last_tau_s:.2f} s"
        console.print(f"[yellow]file cut:[/yellow] {result.truncated}; replayed up to {tau}")
    verdict = f"largest difference {result.largest:.3g} (tolerance {tolerance:g})"
    if result.largest > tolerance:
        console.print(f"[red]commands differ[/red]: {verdict}")
        raise typer.Exit(1 if check else 0)
    console.print(f"[green]replay matches[/green]: {verdict}")


@app.command("report")
def report_command(
    file: Annotated[Path, typer.Argument(help="A flight recording (.mcap).")],
    compare: Annotated[Path | None, typer.Option(help="A second recording to overlay (e.g. PD).")] = None,
    out: Annotated[Path | None, typer.Option(help="Output folder (default <file>-report/).")] = None,
    verbose: bool = False,
) -> None:
    """Figures (after the paper's Figures 3–5) and a markdown summary of a recorded flight."""
    from gcs.replay.recorded import ReplayError
    from gcs.report.writer import write_report

    _setup_logging(verbose)
    try:
        written = write_report(file, compare, out)
    except ReplayError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from exc
    for path in written:
        console.print(f"wrote {path}")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
