"""The flight: links, vehicles, agents and the period loop, from take-off to disarm."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from flightmath.geodesy import GeoPoint
from gcs.agents.controllers import build_agents
from gcs.autopilot import (
    AutopilotKind,
    Autopilots,
    ConnectedVehicles,
    check_connect_urls,
    spawn_world,
    takeoff_wander_m,
)  # fmt: skip
from gcs.bus.zenoh_bus import BusConfig
from gcs.clock import SimClock, WallClock
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.formation_step import StateExchange
from gcs.flight.free_ports import free_port_run
from gcs.flight.loop import FlightLoop
from gcs.flight.operator import OperatorInbox
from gcs.flight.plan import AircraftPlan, flight_plan
from gcs.flight.result import FlightResult, ProgressFn, lockstep_timeouts_note
from gcs.flight.timing import TickTiming, compose_taps
from gcs.flight.truth_watch import TruthWatch
from gcs.mavlink import ids
from gcs.mavlink.channel import MavlinkChannel
from gcs.mavlink.codec import Encoder
from gcs.mavlink.links import open_link
from gcs.mavlink.signed_link import SignedLink
from gcs.mavlink.transport import Link
from gcs.mission.model import LeaderLaw, Mission
from gcs.vehicle.commands import CommandPolicy
from gcs.vehicle.config import VehicleConfig
from gcs.vehicle.driver import LockstepDriver, RealtimeDriver, VehicleLink
from gcs.vehicle.frames import SiteReference, VehicleFrame
from gcs.vehicle.state_machine import Vehicle

if TYPE_CHECKING:
    from firmware_sim.config import LinkImpairment

log = logging.getLogger(__name__)

# The formation reads LOCAL_POSITION_NED (set to the control rate by the vehicle layer) and
# EXTENDED_SYS_STATE; PX4's 100 Hz ATTITUDE, 50 Hz GLOBAL_POSITION_INT and HIGHRES_IMU, 30 Hz
# ODOMETRY and its 10 Hz housekeeping would triple the link load for nothing, so they are
# stopped. ATTITUDE_QUATERNION only feeds the recording and its pose display, so 10 Hz does; at
# the control rate it was 40 % of the inbound frames, each decoded in Python (docs/benchmarks.md).
UNUSED_STREAMS_OFF = {
    ids.MSG_ID_EXTENDED_SYS_STATE: 5.0,
    ids.MSG_ID_ATTITUDE_QUATERNION: 10.0,
    **dict.fromkeys(ids.PX4_STREAMS_NOT_READ, 0.0),
}


@dataclass(frozen=True)
class FlyOptions:
    mission: Mission
    law: LeaderLaw = "finite-time"
    lockstep: bool = True
    prediction: bool = True  # False: the mission's prediction stage off (measure its benefit)
    disturbance_observer: bool = True  # False: its disturbance-compensation stage off
    operator: OperatorInbox | None = None  # operator commands (gcs ctl); None: the loop's own
    operator_at_s: tuple[tuple[float, str], ...] = ()  # tests: (mission time, command) to submit
    preflight_gate: bool = True  # False: each aircraft arms when its own autopilot lets it
    separation_guard: bool = True  # False: the mission's [safety] guard off (the paper's law untouched)
    latency_compensation: bool | None = None  # None: the mission's [prediction] latency
    duration_s: float | None = None
    connect: tuple[str, ...] = ()  # empty: start the vehicles of `autopilot`
    autopilot: AutopilotKind = "mock"  # the in-process mock fleet, or PX4 SIH processes
    px4_sih_dir: Path | None = None  # None: $PX4_SIH_DIR, then ../shared/px4-sih
    autopilot_log_dir: Path | None = None  # where PX4 SIH instances keep their folders
    positioning: Literal["gps", "mocap"] = "gps"  # PX4 SIH: its GPS, or mocap from its truth
    ideal_mock: bool = False  # the mock as the paper's model, not as PX4 SIH measures
    api_base_port: int = 14540  # PX4 SITL: vehicle i talks to 14540 + i
    fleet_base_port: int = 14580  # the mock fleet's own ports (PX4 SITL: 14580 + i)
    gcs_link: bool = True  # the mock fleet's QGroundControl link to 14550
    gcs_sysid: int = 255  # the ground station's own MAVLink identity (HEARTBEAT, commands)
    gcs_compid: int = 190
    bus: BusConfig | None = None  # zenoh endpoints; None: loopback peer, scouting off
    seed: int = 0
    refuse_arm: tuple[str, ...] = ()  # mock fleet: these aircraft fail pre-arm checks
    # per aircraft, PX4 parameters at boot: the mock's flash, PX4 SIH's PX4_PARAM_<NAME> (a low battery, say)
    autopilot_params: dict[str, dict[str, float]] = field(default_factory=dict)
    kill_at_s: dict[str, float] = field(default_factory=dict)  # mock fleet: power loss
    # tests: these aircraft spawn here (common NED frame, on the ground), not where the plan says
    spawn_ned_m: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    discovery_timeout_s: float = 30.0  # an aircraft never heard from this long: UNSEEN, flight over
    link_impairment: LinkImpairment | None = None  # mock fleet: its links impaired (firmware_sim)
    recorder: Any = None  # gcs.record.recorder.FlightRecorder, or None
    timing: TickTiming | None = None  # wall-clock stamps of the loop, for benchmarks
    exchange: StateExchange | None = None  # None: the zenoh bus of the mission
    stop: asyncio.Event | None = None  # set (e.g. on Ctrl-C): land everyone, then return
    signing_key: bytes | None = field(default=None, repr=False)  # MAVLink 2 signing on every link


def fleet_plan(opts: FlyOptions) -> tuple[AircraftPlan, ...]:
    """The mission's plan with spawn points spaced for these autopilots' take-off wander (or
    where the options put them)."""
    plan = flight_plan(opts.mission, takeoff_wander_m(opts.autopilot, bool(opts.connect), opts.ideal_mock))
    unknown = set(opts.spawn_ned_m) - {p.name for p in plan}
    if unknown:
        raise ValueError(f"spawn points for aircraft not in the mission: {', '.join(sorted(unknown))}")
    spawns = opts.spawn_ned_m
    return tuple(dataclasses.replace(p, spawn_ned_m=spawns.get(p.name, p.spawn_ned_m)) for p in plan)


SLOW_AUTOPILOT_CLOCK = 0.9  # an autopilot clock below this rate of ours is worth a warning


async def fly(opts: FlyOptions, progress: ProgressFn | None = None) -> FlightResult:
    mission = opts.mission
    plan = fleet_plan(opts)
    hierarchy = build_hierarchy(mission)
    duration = mission.duration_s if opts.duration_s is None else opts.duration_s
    clock: SimClock | WallClock = SimClock() if opts.lockstep else WallClock()
    async with contextlib.AsyncExitStack() as stack:
        autopilots = autopilots_for(opts, plan, IN_PROCESS_LOCKSTEP_TIMEOUT_MS)
        urls = autopilots.urls
        links: list[VehicleLink] = []
        site = mission_site(mission)
        for p, url in zip(plan, urls, strict=True):
            links.append(await open_vehicle_link(stack, opts, p, url, clock, site))
        # Started once our links listen: none of the vehicles' first datagrams is lost, so a
        # lockstep flight sees the same ones every run.
        fleet = await stack.enter_async_context(autopilots)
        vehicles = {lk.vehicle.name: lk.vehicle for lk in links}
        driver = (
            LockstepDriver(links, clock, first_period_timeout_s=opts.discovery_timeout_s)  # type: ignore[arg-type]
            if opts.lockstep
            else RealtimeDriver(links, clock, mission.control_rate_hz, follow_telemetry=True)
        )
        agents = build_agents(mission, hierarchy, opts.law)
        if opts.exchange is not None:
            exchange = opts.exchange
        else:
            from gcs.flight.zenoh_exchange import open_zenoh_exchange

            neighbours = {n: a.neighbours for n, a in agents.items()}
            exchange = await open_zenoh_exchange(stack, neighbours, opts.lockstep, opts.bus)
            from gcs.bus.operator_channel import CommandServer

            inbox = opts.operator or OperatorInbox()
            opts = dataclasses.replace(opts, operator=inbox)
            stack.callback(CommandServer(exchange.session, mission.name, inbox).close)
        sih_truth = getattr(fleet, "truth", None)  # PX4 SIH's ground truth links, when it has them
        truth = None if sih_truth is None else TruthWatch(list(vehicles), sih_truth, site)
        flight = FlightLoop(
            opts, hierarchy, agents, duration, driver, vehicles, exchange, fleet, progress, truth
        )
        result = await flight.run()
        for lk in links:  # the fleet still talks until it stops: what is counted is what is recorded
            lk.channel.close()
        result.messages = {lk.vehicle.name: message_counts(lk) for lk in links}
        result.signing = signing_counts(links)
        rates = {lk.vehicle.name: lk.vehicle.clock_rate for lk in links}
        result.autopilot_clock_rate = rates
        slow = {n: r for n, r in rates.items() if r is not None and r < SLOW_AUTOPILOT_CLOCK}
        if slow:
            log.warning("autopilot clocks ran slow against ours (short of CPU?): %s",
                        ", ".join(f"{n} {r:.2f}" for n, r in slow.items()))  # fmt: skip
        result.lockstep_timeouts = getattr(fleet, "lockstep_timeouts", None)
        if note := lockstep_timeouts_note(result.lockstep_timeouts):
            log.warning("%s", note)
        return result


async def open_vehicle_link(
    stack: contextlib.AsyncExitStack, opts: FlyOptions, p: AircraftPlan, url: str,
    clock: SimClock | WallClock, site: SiteReference,
) -> VehicleLink:  # fmt: skip
    """One aircraft's MAVLink link and state machine, closed with `stack`."""
    mission = opts.mission
    udp = await open_link(url)
    stack.callback(udp.close)
    link: Link = udp if opts.signing_key is None else SignedLink(udp, opts.signing_key, p.name)
    tap = compose_taps(_tap(opts.recorder, p.name), opts.timing.tap(p.name) if opts.timing else None)
    channel = MavlinkChannel(link, clock, tap=tap, vehicle_sysid=p.sysid)
    config = VehicleConfig(
        name=p.name, start_ned_m=p.start_ned_m, sysid=p.sysid,
        start_yaw_ned_rad=mission.yaw_ned_rad, control_rate_hz=mission.control_rate_hz,
        lockstep=opts.lockstep, lost_after_s=mission.link.lost_after_s,
        command=CommandPolicy(mission.link.command_tries, mission.link.command_timeout_s),
        discover_timeout_s=opts.discovery_timeout_s, extra_streams_hz=UNUSED_STREAMS_OFF,
        velocity_bias_tau_s=mission.telemetry.velocity_bias_tau_s,
    )  # fmt: skip
    encoder = Encoder(opts.gcs_sysid, opts.gcs_compid)
    vehicle = Vehicle(config, clock, encoder, VehicleFrame(p.name, site))
    return VehicleLink(vehicle, channel, link.gate if isinstance(link, SignedLink) else None)


# The in-process mock's lockstep waits this long for the ground station's answers: both live in
# one process, so a late answer is a loaded machine, not a client gone (at 500 ms, lockstep
# flights beside a busy test suite on a slow 2-core machine stepped on and were not repeatable).
IN_PROCESS_LOCKSTEP_TIMEOUT_MS = 5000


def autopilots_for(
    opts: FlyOptions, plan: tuple[AircraftPlan, ...], lockstep_timeout_ms: int | None = None
) -> Autopilots:
    """The vehicles of this flight: --connect's, PX4 SIH processes, or the in-process mock."""
    mission = opts.mission
    if opts.link_impairment is not None and (opts.connect or opts.autopilot != "mock"):
        raise ValueError("link impairments are the mock fleet's: not with --connect or PX4 SIH")
    if opts.positioning != "gps" and (opts.connect or opts.autopilot != "px4-sih"):
        raise ValueError("--positioning mocap is made of PX4 SIH's ground truth: with --autopilot px4-sih")
    if opts.connect:
        check_connect_urls(opts.connect, [p.name for p in plan])
        return ConnectedVehicles(opts.connect)
    qgc = _qgc_link_possible(opts, len(plan))
    if opts.autopilot == "px4-sih":
        from gcs.autopilot.px4_sih import Px4SihFleet, find_px4_sih

        if opts.lockstep:
            raise ValueError("PX4 SIH runs on the wall clock: fly it with --clock realtime")
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        work = opts.autopilot_log_dir or Path("logs") / f"{stamp}-{mission.name}-px4-sih"
        return Px4SihFleet(
            find_px4_sih(opts.px4_sih_dir), plan, spawn_world(mission), mission.vehicle, work,
            opts.api_base_port, opts.fleet_base_port, qgc,
            truth_ports=(free_port_run(len(plan)), free_port_run(len(plan))), positioning=opts.positioning,
            params=opts.autopilot_params,
        )  # fmt: skip
    from gcs.autopilot.mock import MockFleet, mission_fleet

    fleet = mission_fleet(
        mission, plan, opts.lockstep, opts.api_base_port, opts.fleet_base_port, qgc, opts.seed,
        opts.refuse_arm, opts.ideal_mock, opts.link_impairment, opts.autopilot_params,
        signing_key=opts.signing_key,
        lockstep_timeout_ms=lockstep_timeout_ms,
    )  # fmt: skip
    return MockFleet(fleet, opts.api_base_port)


def mission_site(mission: Mission) -> SiteReference:
    """The common frame's reference: the mission's [site], else the first aircraft's origin."""
    if mission.site is None:
        return SiteReference(adopt_from=mission.agent_names[0])
    s = mission.site
    return SiteReference(site=GeoPoint(s.lat_deg, s.lon_deg, s.alt_m))


def _tap(recorder: Any, name: str):  # type: ignore[no-untyped-def]
    if recorder is None:
        return None
    return lambda direction, t_s, _sysid, raw: recorder.raw(name, direction, t_s, raw)


def message_counts(link: VehicleLink) -> dict[str, int]:
    counters = link.channel.counters()
    # Only the vehicle's own sequence numbers: frames from any other system are not its losses.
    own = counters.of(link.vehicle.sysid or 0)
    return {
        "sent": counters.frames_sent,
        "received": counters.frames_received,
        "lost": own.lost,
        "reordered": own.reordered,
        "duplicated": own.duplicated,
        "stale": link.vehicle.stale_samples,
        "bad": counters.frames_bad,  # garbage and bad CRCs, counted by the decoder
    }


def signing_counts(links: list[VehicleLink]) -> dict[str, dict[str, int]] | None:
    """Per aircraft, its signing gate's frames by verdict (None: no signing on this flight)."""
    if not any(lk.signing is not None for lk in links):
        return None
    return {
        lk.vehicle.name: {v.value: n for v, n in lk.signing.counts.items()}
        for lk in links
        if lk.signing is not None
    }


QGC_PORT = 14550


def _qgc_link_possible(opts: FlyOptions, n_aircraft: int) -> bool:
    """PX4 SITL's layout puts vehicle 10's API port on 14550, the GCS port; then the mock
    fleet's QGroundControl link would flood that vehicle's link, so it is left off."""
    if opts.gcs_link and opts.api_base_port <= QGC_PORT < opts.api_base_port + n_aircraft:
        vehicle = QGC_PORT - opts.api_base_port
        log.warning(
            "aircraft %d's API port is %d, the ground-station port: the mock fleet's "
            "QGroundControl link is off (use --base-port elsewhere to keep it)", vehicle, QGC_PORT,
        )  # fmt: skip
        return False
    return opts.gcs_link


def default_log_path(mission: str, law: str) -> Path:
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    return Path("logs") / f"{stamp}-{mission}-{law}.mcap"
