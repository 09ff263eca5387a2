"""`gcs`: thin command line over the library. Parses, sets up logging, calls, prints."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer
from rich.console import Console
from rich.logging import RichHandler
from rich.markup import escape

from gcs.analysis.tables import simulation_table
from gcs.mission import MissionConfigError, load_mission

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
console = Console()
# Errors go to stderr, each on one line however long (soft wrap): scripts and logs read them whole.
err_console = Console(stderr=True, soft_wrap=True)
MissionOpt = Annotated[str, typer.Option("--mission", help="Name in configs/missions/ or a path.")]
SIGNING_HELP = (
    "MAVLink 2 signing on every vehicle link: a key file of 64 hex characters, mode 600"
    " (default: the mission's [link] signing_key_file; `gcs keygen` makes one)."
)
ZenohConfigOpt = Annotated[
    Path | None,
    typer.Option(
        help="zenoh's own JSON5 configuration (TLS, authentication, access control; docs/security.md)"
        ": our endpoints, mode and scouting are laid over it."
    ),
]
TIMING_HELP = (
    "Measure the control loop on the wall clock (rate, missed deadlines, telemetry → setpoint"
    " latency, CPU per period; gcs.flight.timing) into the summary: for benchmarks."
)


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


def _fail(message: str) -> NoReturn:
    """Bad input: one line on stderr naming the problem, exit status 2."""
    err_console.print(f"[red]error:[/red] {escape(message)}")  # escaped: "[leaders]" is no markup
    raise typer.Exit(2)


def _zenoh_config_file(path: Path | None) -> Path | None:
    """A --zenoh-config file zenoh can read (or None); anything else is one error line."""
    if path is None:
        return None
    from gcs.bus.zenoh_bus import BusConfig, BusConfigError

    try:
        BusConfig(listen=(), config_file=path).zenoh_config()
    except BusConfigError as exc:
        _fail(str(exc))
    return path


def _check_zenoh_config_dir(folder: Path, aircraft: tuple[str, ...], distributed: bool) -> None:
    if not distributed:
        _fail("--zenoh-config-dir is for --distributed (one process: --zenoh-config FILE)")
    from gcs.bus.secure_config import SUPERVISOR_CN

    for role in ("router", SUPERVISOR_CN, *aircraft):
        path = folder / f"{role}.json5"
        if not path.is_file():
            _fail(f"{folder}: no {path.name} (gcs bus-config writes one per role)")
        _zenoh_config_file(path)


def _check_signing_key(path: Path) -> None:
    from mavframe.signing import SigningKeyError, load_key

    try:
        load_key(path)
    except SigningKeyError as exc:
        _fail(str(exc))


def _mission(name: str):  # type: ignore[no-untyped-def]
    try:
        return load_mission(name)
    except MissionConfigError as exc:
        _fail(str(exc))


def _connect_urls(urls: list[str] | None) -> list[str] | None:
    """--connect's URLs are checked as the options are parsed, before any socket is opened."""
    from gcs.mavlink.links import check_link_url

    for url in urls or []:
        try:
            check_link_url(url)
        except ValueError as exc:
            _fail(f"--connect: {exc}")
    return urls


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
        _fail("--law is finite-time or pd; --leader is reference or vehicle")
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
        list[str] | None,
        typer.Option(help="A MAVLink URL per aircraft, in fleet order (real PX4).", callback=_connect_urls),
    ] = None,
    discovery_timeout: Annotated[
        float, typer.Option(help="Seconds to wait for every aircraft's first heartbeat before giving up.")
    ] = 30.0,
    autopilot: Annotated[
        str, typer.Option(help="Vehicles to start: mock (in-process firmware_sim) or px4-sih (PX4 SITL).")
    ] = "mock",
    px4_sih_dir: Annotated[
        Path | None, typer.Option(help="PX4 SIH build (default $PX4_SIH_DIR, then ../shared/px4-sih).")
    ] = None,
    positioning: Annotated[
        str,
        typer.Option(
            help="PX4 SIH's position source: gps (its simulated GPS and baro) or mocap "
            "(a motion-capture system made of SIH's ground truth, EKF2 on external vision)."
        ),
    ] = "gps",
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
    latency_compensation: Annotated[
        bool | None,
        typer.Option(
            help="Predict each sample from when it was taken (default: the mission's prediction.latency)."
        ),
    ] = None,
    preflight_gate: Annotated[
        bool, typer.Option(help="Arm nobody unless every pre-flight check passes for every aircraft.")
    ] = True,
    separation_guard: Annotated[
        bool,
        typer.Option(
            help="Keep the mission's [safety] min_separation_m between aircraft (off: the paper's law). "
            "On PX4's GPS it separates estimates, not aircraft (docs/safety.md)."
        ),
    ] = True,
    ideal_mock: Annotated[
        bool, typer.Option(help="The mock as the paper's model: no actuation delay, no estimator error.")
    ] = False,
    link_loss: Annotated[
        float | None, typer.Option(help="Mock fleet's links: fraction of datagrams lost, in [0, 1).")
    ] = None,
    link_burst_len: Annotated[
        float | None, typer.Option(help="Mean datagrams lost in a row (default 1: independent losses).")
    ] = None,
    link_latency_ms: Annotated[float | None, typer.Option(help="Delay of every datagram, ms.")] = None,
    link_jitter_ms: Annotated[
        float | None, typer.Option(help="Plus a uniform [0, J] ms (reorders datagrams closer than J).")
    ] = None,
    link_duplicate: Annotated[float | None, typer.Option(help="Chance a datagram arrives twice.")] = None,
    link_reorder: Annotated[
        float | None, typer.Option(help="Probability a datagram is held back behind the next one.")
    ] = None,
    link_direction: Annotated[
        str | None,
        typer.Option(help="Which way: both (default), down (telemetry) or up (setpoints, commands)."),
    ] = None,
    distributed: Annotated[
        bool,
        typer.Option(
            help="One `gcs agent` process per aircraft, through a zenoh router (docs/deployment.md)."
        ),
    ] = False,
    aircraft_per_agent: Annotated[
        int,
        typer.Option(help="--distributed: aircraft each agent process flies together, in mission order."),
    ] = 1,
    timing: Annotated[bool, typer.Option(help=TIMING_HELP)] = False,
    signing_key: Annotated[Path | None, typer.Option(help=SIGNING_HELP)] = None,
    zenoh_config: ZenohConfigOpt = None,
    zenoh_config_dir: Annotated[
        Path | None,
        typer.Option(help="--distributed, secured bus: every role's zenoh configuration (gcs bus-config)."),
    ] = None,
    verbose: bool = False,
) -> None:
    """Fly the formation over MAVLink: the mock PX4 fleet, PX4 SIH (--autopilot px4-sih), or --connect."""
    from gcs.autopilot import AUTOPILOT_KINDS, ConnectError, check_connect_urls
    from gcs.bus.zenoh_bus import BusConfig
    from gcs.flight.session import FlySettings, run_fly

    _setup_logging(verbose)
    clock = clock or ("realtime" if connect or autopilot == "px4-sih" else "lockstep")
    if law not in ("finite-time", "pd") or clock not in ("lockstep", "realtime"):
        _fail("--law is finite-time or pd; --clock is lockstep or realtime")
    if autopilot not in AUTOPILOT_KINDS:
        kinds = ", ".join(AUTOPILOT_KINDS)
        _fail(f"--autopilot is one of {kinds}, not {autopilot!r}")
    if autopilot == "px4-sih" and clock == "lockstep":
        _fail("PX4 SIH runs on the wall clock: --autopilot px4-sih needs --clock realtime")
    if ideal_mock and (connect or autopilot != "mock"):
        _fail("--ideal-mock shapes the built-in mock fleet only")
    if connect and autopilot != "mock":
        _fail("--connect flies vehicles someone else runs: leave out --autopilot")
    if positioning not in ("gps", "mocap"):
        _fail(f"--positioning is gps or mocap, not {positioning!r}")
    if positioning == "mocap" and autopilot != "px4-sih":
        _fail("--positioning mocap is made of PX4 SIH's ground truth: only with --autopilot px4-sih")
    if not (1 <= gcs_sysid <= 255 and 0 <= gcs_compid <= 255):
        _fail("--gcs-sysid is 1..255 and --gcs-compid 0..255")
    if not discovery_timeout > 0:
        _fail(f"--discovery-timeout is a number of seconds > 0, not {discovery_timeout:g}")
    link = _link_impairment(
        link_direction, loss=link_loss, burst_len=link_burst_len, latency_ms=link_latency_ms,
        jitter_ms=link_jitter_ms, duplicate=link_duplicate, reorder=link_reorder,
    )  # fmt: skip
    given = link is not None or link_direction is not None
    if given and (connect or autopilot != "mock"):
        _fail("--link-* impair the built-in mock fleet's links: not with --connect or --autopilot px4-sih")
    m = _mission(mission)
    signing_key = signing_key or m.link.signing_key_file
    if signing_key is not None:
        _check_signing_key(signing_key)
        if autopilot == "px4-sih":
            _fail("the PX4 SIH build here has no MAVLink signing (docs/security.md): not with a signing key")
    if connect:
        try:
            check_connect_urls(connect, m.agent_names)
        except ConnectError as exc:
            _fail(f"{m.source}: {exc}")
    if zenoh_config is not None and distributed:
        _fail("each agent has its own zenoh identity: with --distributed, give --zenoh-config-dir"
              " (router.json5, supervisor.json5, one NAME.json5 per aircraft: gcs bus-config)")  # fmt: skip
    if zenoh_config_dir is not None:
        _check_zenoh_config_dir(zenoh_config_dir, m.agent_names, distributed)
    bus = BusConfig(listen=tuple(zenoh_listen or [_ctl_endpoint()]), connect=tuple(zenoh_connect or ()),
                    config_file=_zenoh_config_file(zenoh_config))  # fmt: skip
    logging.getLogger("gcs.flight").info(
        "operator commands: gcs ctl hold|resume|land|abort --mission %s --zenoh-connect %s",
        m.name, bus.listen[0].replace("0.0.0.0", "127.0.0.1"),
    )  # fmt: skip
    settings = FlySettings(
        laws=("finite-time", "pd") if compare else (law,), lockstep=clock == "lockstep",
        duration_s=duration, connect=tuple(connect or ()), record=record, summary_json=summary_json,
        api_base_port=base_port, fleet_base_port=fleet_base_port, qgc_link=qgc_link,
        gcs_sysid=gcs_sysid, gcs_compid=gcs_compid, bus=bus, seed=seed,
        autopilot=autopilot, px4_sih_dir=px4_sih_dir, prediction=prediction,  # type: ignore[arg-type]
        disturbance_observer=disturbance_observer, ideal_mock=ideal_mock,
        discovery_timeout_s=discovery_timeout,
        latency_compensation=latency_compensation, link_impairment=link,
        separation_guard=separation_guard, preflight_gate=preflight_gate, positioning=positioning,
        timing=timing, signing_key_file=signing_key,
    )  # fmt: skip
    if distributed:
        from gcs.flight.distributed_session import run_distributed

        if compare or connect:
            _fail(
                "--distributed starts its own vehicles (the mock fleet or PX4 SIH) and flies one law: "
                "not with --compare or --connect"
            )
        if aircraft_per_agent < 1:
            _fail(f"--aircraft-per-agent is 1 or more, not {aircraft_per_agent}")
        if aircraft_per_agent > 1 and zenoh_config_dir is not None:
            _fail("a secured bus gives each aircraft's agent its own identity: --zenoh-config-dir"
                  " flies one aircraft per agent, not with --aircraft-per-agent")  # fmt: skip
        raise typer.Exit(run_distributed(
            console, m, mission, settings, bus.listen[0], verbose, zenoh_config_dir=zenoh_config_dir,
            aircraft_per_agent=aircraft_per_agent,
        ))  # fmt: skip
    if aircraft_per_agent != 1:
        _fail("--aircraft-per-agent groups the agents of --distributed")
    raise typer.Exit(run_fly(console, m, settings))


@app.command("agent")
def agent_command(
    aircraft: Annotated[
        list[str],
        typer.Option(help="The aircraft this agent flies (a name in the mission); again for a group."),
    ],
    connect: Annotated[
        list[str],
        typer.Option(help="Its autopilot's MAVLink URL (udpin://, udpout://, serial://); one each."),
    ],
    zenoh_connect: Annotated[
        list[str], typer.Option(help="The zenoh router to meet the supervisor and the other agents at.")
    ],
    mission: MissionOpt = "triangle",
    law: Annotated[str, typer.Option(help="finite-time or pd")] = "finite-time",
    clock: Annotated[str, typer.Option(help="lockstep (a firmware-sim fleet in lockstep) or realtime.")] = (
        "realtime"
    ),
    duration: Annotated[float | None, typer.Option(help="Mission seconds (default: mission's).")] = None,
    record: Annotated[Path | None, typer.Option(help="This aircraft's MCAP file.")] = None,
    summary_json: Annotated[Path | None, typer.Option(help="Write its summary as JSON.")] = None,
    discovery_timeout: Annotated[float, typer.Option(help="Seconds to wait for its first heartbeat.")] = 30.0,
    prediction: Annotated[bool, typer.Option(help="The mission's prediction stage.")] = True,
    disturbance_observer: Annotated[bool, typer.Option(help="The disturbance stage.")] = True,
    latency_compensation: Annotated[bool | None, typer.Option(help="Default: the mission's.")] = None,
    preflight_gate: Annotated[bool, typer.Option(help="Its own pre-flight checks before arming.")] = True,
    separation_guard: Annotated[bool, typer.Option(help="The mission's [safety] guard.")] = True,
    gcs_sysid: Annotated[int, typer.Option(help="Our MAVLink system id.")] = 255,
    gcs_compid: Annotated[int, typer.Option(help="Our MAVLink component id.")] = 190,
    timing: Annotated[bool, typer.Option(help=TIMING_HELP)] = False,
    signing_key: Annotated[Path | None, typer.Option(help=SIGNING_HELP)] = None,
    zenoh_config: ZenohConfigOpt = None,
    verbose: bool = False,
) -> None:
    """Fly one aircraft of a mission as its own process (started by `gcs fly --distributed`), or
    a group of them (--aircraft and --connect once per aircraft)."""
    from gcs.bus.zenoh_bus import BusConfig
    from gcs.flight.agent_session import run_agent
    from gcs.flight.session import FlySettings

    _setup_logging(verbose)
    _connect_urls(connect)
    if law not in ("finite-time", "pd") or clock not in ("lockstep", "realtime"):
        _fail("--law is finite-time or pd; --clock is lockstep or realtime")
    m = _mission(mission)
    signing_key = signing_key or m.link.signing_key_file
    if signing_key is not None:
        _check_signing_key(signing_key)
    unknown = [a for a in aircraft if a not in m.agent_names]
    if unknown:
        known = ", ".join(m.agent_names)
        _fail(f"{m.source}: no aircraft {', '.join(map(repr, unknown))} (its aircraft: {known})")
    if len(set(aircraft)) != len(aircraft):
        _fail(f"--aircraft names each aircraft once: {', '.join(aircraft)}")
    if len(connect) != len(aircraft):
        _fail(f"one --connect per --aircraft, in its order: {len(aircraft)} aircraft, {len(connect)} links")
    settings = FlySettings(
        laws=(law,), lockstep=clock == "lockstep", duration_s=duration, connect=tuple(connect), record=record,
        summary_json=summary_json, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
        bus=BusConfig(mode="client", listen=(), connect=tuple(zenoh_connect),
                      config_file=_zenoh_config_file(zenoh_config)),
        prediction=prediction, disturbance_observer=disturbance_observer,
        latency_compensation=latency_compensation, preflight_gate=preflight_gate,
        separation_guard=separation_guard, discovery_timeout_s=discovery_timeout, timing=timing,
        signing_key_file=signing_key,
    )  # fmt: skip
    raise typer.Exit(run_agent(m, tuple(aircraft), settings))


@app.command("supervise")
def supervise_command(
    zenoh_connect: Annotated[list[str], typer.Option(help="The zenoh router the agents meet at.")],
    mission: MissionOpt = "triangle",
    law: Annotated[str, typer.Option(help="finite-time or pd (as the agents fly)")] = "finite-time",
    clock: Annotated[str, typer.Option(help="lockstep or realtime, as the agents run.")] = "realtime",
    duration: Annotated[float | None, typer.Option(help="Mission seconds, as the agents were given.")] = None,
    agents_dir: Annotated[
        Path, typer.Option(help="Where the agents write NAME.mcap and NAME.json (merged and judged).")
    ] = Path("logs/agents"),
    autopilot: Annotated[
        str,
        typer.Option(
            help="What the agents fly: its [objectives.<autopilot>] judge (mock, px4-sih, connect)."
        ),
    ] = "mock",
    record: Annotated[Path | None, typer.Option(help="The merged MCAP file.")] = None,
    summary_json: Annotated[Path | None, typer.Option(help="Write the summary as JSON.")] = None,
    discovery_timeout: Annotated[
        float, typer.Option(help="Seconds to wait for every agent's report.")
    ] = 30.0,
    zenoh_config: ZenohConfigOpt = None,
    verbose: bool = False,
) -> None:
    """Drive agents started elsewhere (`gcs agent` on companion computers) through their phases."""
    from gcs.autopilot import AUTOPILOT_KINDS
    from gcs.bus.zenoh_bus import BusConfig
    from gcs.flight.distributed_session import run_supervise
    from gcs.flight.session import FlySettings

    _setup_logging(verbose)
    if law not in ("finite-time", "pd") or clock not in ("lockstep", "realtime"):
        _fail("--law is finite-time or pd; --clock is lockstep or realtime")
    if autopilot not in (*AUTOPILOT_KINDS, "connect"):
        _fail(f"--autopilot is one of {', '.join(AUTOPILOT_KINDS)} or connect, not {autopilot!r}")
    m = _mission(mission)
    settings = FlySettings(
        laws=(law,), lockstep=clock == "lockstep", duration_s=duration, record=record,
        summary_json=summary_json, bus=BusConfig(mode="client", listen=(), connect=tuple(zenoh_connect),
                                                 config_file=_zenoh_config_file(zenoh_config)),
        judged_as=autopilot, discovery_timeout_s=discovery_timeout,
    )  # fmt: skip
    raise typer.Exit(run_supervise(console, m, settings, zenoh_connect[0], agents_dir))


CTL_PORT = 7447  # zenoh's own default port: `gcs ctl` finds a flight here unless told otherwise


def _ctl_endpoint() -> str:
    """The flight's zenoh endpoint: 127.0.0.1:7447 when free, else any free port (logged)."""
    import socket

    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", CTL_PORT))
            return f"tcp/127.0.0.1:{CTL_PORT}"
        except OSError:
            s.bind(("127.0.0.1", 0))
            return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@app.command("ctl")
def ctl_command(
    command: Annotated[str, typer.Argument(help="hold, resume, land or abort.")],
    mission: Annotated[str, typer.Option(help="The flying mission's name.")] = "triangle",
    zenoh_connect: Annotated[
        list[str] | None, typer.Option(help="The flight's zenoh endpoint (gcs fly logs it).")
    ] = None,
    timeout: Annotated[float, typer.Option(help="Seconds to wait for the flight's answer.")] = 10.0,
    zenoh_config: ZenohConfigOpt = None,
) -> None:
    """Send an operator command to a flight over the zenoh bus; print its acknowledgement."""
    from gcs.bus.operator_channel import send_command
    from gcs.bus.zenoh_bus import BusConfig
    from gcs.flight.operator import Command

    if command not in {c.value for c in Command}:
        _fail(f"unknown command {command!r}: hold, resume, land or abort")
    endpoints = tuple(zenoh_connect or [f"tcp/127.0.0.1:{CTL_PORT}"])
    config = BusConfig(listen=(), connect=endpoints, config_file=_zenoh_config_file(zenoh_config))
    try:
        ack = send_command(config, mission, command, timeout)
    except ValueError as exc:
        _fail(str(exc))
    if ack is None:
        err_console.print(f"no flight of mission {mission!r} answered on {', '.join(endpoints)}")
        raise typer.Exit(3)
    tau = "" if ack.get("tau_s") is None else f" (mission time {ack['tau_s']:.2f} s)"
    if not ack["accepted"]:
        err_console.print(f"refused: {ack['detail']}{tau}")
        raise typer.Exit(1)
    console.print(f"{command}: {ack['detail']}{tau}")


LINK_OPTIONS = {
    "loss_prob": "--link-loss", "burst_len": "--link-burst-len", "latency_ms": "--link-latency-ms",
    "jitter_ms": "--link-jitter-ms", "duplicate_prob": "--link-duplicate",
    "reorder_prob": "--link-reorder", "direction": "--link-direction",
}  # fmt: skip


def _link_impairment(direction: str | None, **values: float | None):  # type: ignore[no-untyped-def]
    """The --link-* options as one typed LinkImpairment (None: none given); bad values exit 2."""
    from firmware_sim.impairment_config import ImpairmentError, link_impairment

    try:
        return link_impairment(direction, **values)
    except ImpairmentError as exc:
        _fail(f"{LINK_OPTIONS[exc.key]}: expected {exc.expected}, got {exc.value!r}")


@app.command("keygen")
def keygen_command(
    path: Annotated[Path, typer.Argument(help="The key file to write (it must not exist).")],
) -> None:
    """Write a new MAVLink 2 signing key: 32 random bytes as 64 hex characters, mode 600.

    Give the same file to `gcs fly --signing-key` and to each vehicle (docs/security.md)."""
    from mavframe.signing import write_new_key

    try:
        write_new_key(path)
    except FileExistsError:
        _fail(f"{path} exists: not overwriting a key (vehicles may hold it)")
    except OSError as exc:
        _fail(f"{path}: {exc.strerror or exc}")
    typer.echo(f"signing key written to {path} (mode 600)")


@app.command("bus-config")
def bus_config_command(
    ca: Annotated[Path, typer.Option(help="The CA certificate every session's certificate is signed by.")],
    certs: Annotated[Path, typer.Option(help="NAME.pem and NAME.key for router, supervisor, each aircraft.")],
    out: Annotated[Path, typer.Option(help="Where to write router.json5, supervisor.json5, NAME.json5.")],
    mission: MissionOpt = "triangle",
    acl: Annotated[bool, typer.Option(help="The router's access control (off: TLS only).")] = True,
    users: Annotated[
        Path | None, typer.Option(help="Passwords too: a user:password file (user = role), mode 600.")
    ] = None,
) -> None:
    """Write a mission's secured-bus configurations: mutual TLS and access control (docs/security.md)."""
    from gcs.bus.secure_config import write_configs
    from gcs.bus.zenoh_bus import BusConfig

    m = _mission(mission)
    try:
        written = write_configs(BusConfig().prefix, m.agent_names, ca, certs, out, acl, users)
    except (OSError, ValueError) as exc:
        _fail(str(exc))
    for path in written:
        typer.echo(f"wrote {path}")


@app.command("router")
def router_command(
    listen: Annotated[
        list[str] | None,
        typer.Option(
            help="zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447; repeat for more. "
            "Default: tcp/127.0.0.1:7447 (this machine only)."
        ),
    ] = None,
    zenoh_config: ZenohConfigOpt = None,
    verbose: bool = False,
) -> None:
    """Run a zenoh router for agents on other machines to connect to, until Ctrl-C or SIGTERM."""
    from gcs.bus.router import DEFAULT_ROUTER_ENDPOINT, RouterError, run_router

    _setup_logging(verbose)
    logging.getLogger("gcs.bus.router").setLevel(logging.INFO)  # its zid and endpoints, always
    try:
        run_router(listen or [DEFAULT_ROUTER_ENDPOINT], _zenoh_config_file(zenoh_config))
    except RouterError as exc:
        _fail(str(exc))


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
        _fail(str(exc))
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
            _fail(f"--gain {item!r}: expected NAME=NUMBER, e.g. k1=3.0")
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
        _fail(str(exc))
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
        _fail(str(exc))
    for path in written:
        console.print(f"wrote {path}")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
