"""The flight: links, vehicles, agents and the period loop, from take-off to disarm."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gcs.agents.controllers import build_agents
from gcs.agents.kinematics import MissionFrame
from gcs.bus.zenoh_bus import BusConfig
from gcs.clock import SimClock, WallClock
from gcs.control.hierarchy import build_hierarchy
from gcs.control.setpoint import thrust_limits
from gcs.flight.formation_step import StateExchange, formation_tick
from gcs.flight.plan import flight_plan
from gcs.flight.timing import TickTiming, compose_taps
from gcs.flight.trace_builder import TraceBuilder
from gcs.mavlink import ids
from gcs.mavlink.channel import MavlinkChannel
from gcs.mavlink.codec import Encoder
from gcs.mavlink.transport import UdpLink
from gcs.mission.model import LeaderLaw, Mission
from gcs.record.flight_log import FlightLog
from gcs.vehicle.config import Phase, VehicleConfig
from gcs.vehicle.driver import LockstepDriver, RealtimeDriver, VehicleLink
from gcs.vehicle.state_machine import Vehicle

log = logging.getLogger(__name__)

# The formation reads LOCAL_POSITION_NED (set to the control rate by the vehicle layer) and
# EXTENDED_SYS_STATE; PX4's 100 Hz ATTITUDE and 50 Hz GLOBAL_POSITION_INT would more than
# double the link load for nothing, so they are stopped. ATTITUDE_QUATERNION only feeds the
# recording and its pose display, so 10 Hz does; at the control rate it was 40 % of the
# inbound frames, each decoded in Python (docs/benchmarks.md).
UNUSED_STREAMS_OFF = {
    ids.MSG_ID_EXTENDED_SYS_STATE: 5.0,
    ids.MSG_ID_ATTITUDE: 0.0,
    ids.MSG_ID_GLOBAL_POSITION_INT: 0.0,
    ids.MSG_ID_ATTITUDE_QUATERNION: 10.0,
}


@dataclass(frozen=True)
class FlyOptions:
    mission: Mission
    law: LeaderLaw = "finite-time"
    lockstep: bool = True
    duration_s: float | None = None
    connect: tuple[str, ...] = ()  # empty: start the mission's mock fleet in-process
    api_base_port: int = 14540  # PX4 SITL: vehicle i talks to 14540 + i
    fleet_base_port: int = 14580  # the mock fleet's own ports (PX4 SITL: 14580 + i)
    gcs_link: bool = True  # the mock fleet's QGroundControl link to 14550
    gcs_sysid: int = 255  # the ground station's own MAVLink identity (HEARTBEAT, commands)
    gcs_compid: int = 190
    bus: BusConfig | None = None  # zenoh endpoints; None: loopback peer, scouting off
    seed: int = 0
    refuse_arm: tuple[str, ...] = ()  # mock fleet: these aircraft fail pre-arm checks
    kill_at_s: dict[str, float] = field(default_factory=dict)  # mock fleet: power loss
    heartbeat_timeout_s: float = 3.0
    recorder: Any = None  # gcs.record.recorder.FlightRecorder, or None
    timing: TickTiming | None = None  # wall-clock stamps of the loop, for benchmarks
    exchange: StateExchange | None = None  # None: the zenoh bus of the mission
    stop: asyncio.Event | None = None  # set (e.g. on Ctrl-C): land everyone, then return


@dataclass
class FlightResult:
    law: str
    phases: dict[str, str]
    errors: dict[str, str]
    trace: Any
    mission_start_s: float | None
    sim_time_s: float  # flight duration on the flight's clock
    wall_time_s: float
    messages: dict[str, dict[str, int]]
    saturated_ticks: int = 0
    end_clock_s: float = 0.0  # the flight clock at the end (what recordings are stamped with)
    limited_ticks: int = 0


ProgressFn = Callable[[str, float, float | None], None]


async def fly(opts: FlyOptions, progress: ProgressFn | None = None) -> FlightResult:
    mission = opts.mission
    plan = flight_plan(mission)
    hierarchy = build_hierarchy(mission)
    duration = mission.duration_s if opts.duration_s is None else opts.duration_s
    clock: SimClock | WallClock = SimClock() if opts.lockstep else WallClock()
    started_wall = time.perf_counter()
    async with contextlib.AsyncExitStack() as stack:
        fleet = None
        if not opts.connect:
            from gcs.flight.fleet_launcher import mission_fleet

            fleet = mission_fleet(
                mission, plan, opts.lockstep, opts.api_base_port, opts.fleet_base_port,
                _qgc_link_possible(opts, len(plan)), opts.seed, opts.refuse_arm,
            )  # fmt: skip
            await stack.enter_async_context(fleet)
        urls = opts.connect or tuple(f"udpin://127.0.0.1:{opts.api_base_port + i}" for i in range(len(plan)))
        if len(urls) != len(plan):
            raise ValueError(f"--connect gave {len(urls)} links for {len(plan)} aircraft")
        links: list[VehicleLink] = []
        for p, url in zip(plan, urls, strict=True):
            udp = await UdpLink.open(url)
            stack.callback(udp.close)
            tap = compose_taps(_tap(opts.recorder, p.name), opts.timing.tap(p.name) if opts.timing else None)
            channel = MavlinkChannel(udp, clock, tap=tap, vehicle_sysid=p.sysid)
            config = VehicleConfig(
                name=p.name, start_ned_m=p.start_ned_m, sysid=p.sysid,
                start_yaw_ned_rad=mission.yaw_ned_rad, control_rate_hz=mission.control_rate_hz,
                lockstep=opts.lockstep, heartbeat_timeout_s=opts.heartbeat_timeout_s,
                extra_streams_hz=UNUSED_STREAMS_OFF,
            )  # fmt: skip
            encoder = Encoder(opts.gcs_sysid, opts.gcs_compid)
            links.append(VehicleLink(Vehicle(config, clock, encoder), channel))
        vehicles = {lk.vehicle.name: lk.vehicle for lk in links}
        driver = (
            LockstepDriver(links, clock)  # type: ignore[arg-type]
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
        result = await _loop(
            opts, mission, hierarchy, agents, duration, driver, vehicles, exchange, fleet, progress
        )
        result.wall_time_s = time.perf_counter() - started_wall
        result.messages = {lk.vehicle.name: _message_counts(lk) for lk in links}
        return result


def _tap(recorder: Any, name: str):  # type: ignore[no-untyped-def]
    if recorder is None:
        return None
    return lambda direction, t_s, _sysid, raw: recorder.raw(name, direction, t_s, raw)


async def _loop(
    opts: FlyOptions, mission: Mission, hierarchy, agents, duration: float, driver,
    vehicles: dict[str, Vehicle],
    exchange: StateExchange, fleet, progress: ProgressFn | None,
) -> FlightResult:  # fmt: skip
    frame = MissionFrame(mission.formation_origin_alt_m)
    limits = thrust_limits(mission.vehicle)
    trace = TraceBuilder(mission.exogenous.name, hierarchy)
    flog = FlightLog(opts.recorder, mission, hierarchy)
    last_u: dict[str, np.ndarray] = {}
    mission_start: float | None = None
    landing = False
    killed: set[str] = set()
    saturated = limited = 0
    t = 0.0
    t_first: float | None = None  # the flight clock's first period (wall clock: arbitrary origin)
    names = list(vehicles)
    while True:
        t = await driver.next_period()
        started = opts.timing.now_s() if opts.timing else 0.0
        ticked = False
        if t_first is None:
            t_first = t
        flog.period(t, vehicles)
        phases = {n: v.phase for n, v in vehicles.items()}
        if mission_start is None and not landing:
            failed = [n for n, p in phases.items() if p in (Phase.FAILED, Phase.LOST)]
            if failed:
                log.error("before the mission: %s", "; ".join(_why(vehicles[n]) for n in failed))
                flog.event(t, "land", None, "a vehicle failed before the mission", failed=failed)
                _land_all(vehicles)
                landing = True
            elif all(p is Phase.READY for p in phases.values()):
                for v in vehicles.values():
                    v.start_mission()
                mission_start = t
                flog.event(t, "mission_start", None, f"{len(vehicles)} aircraft at their start points")
                log.info("all %d aircraft at their start points: mission starts", len(vehicles))
        if opts.stop is not None and opts.stop.is_set() and not landing:
            log.warning("stop requested: landing the fleet")
            flog.event(t, "land", None, "stop requested")
            _land_all(vehicles)
            landing = True
        if mission_start is not None and not landing:
            tau = t - mission_start
            for name, at in opts.kill_at_s.items():
                if tau >= at and name not in killed and fleet is not None:
                    fleet.kill(names.index(name))
                    killed.add(name)
                    log.warning("killed %s at mission time %.2f s (test)", name, tau)
                    flog.event(t, "kill", name, "simulated power loss (test)")
            flying = {n for n, v in vehicles.items() if v.phase is Phase.MISSION}
            ticked = True
            tick = await formation_tick(
                tau, t, agents, vehicles, flying, frame, exchange, limits, mission.yaw_ned_rad, last_u
            )
            trace.add(tau, tick)
            saturated += sum(bool(o.internals.get("saturated")) for o in tick.outputs.values())
            limited += sum(tick.limited.values())
            flog.tick(t, tau, tick)
            if tau >= duration or not flying:
                _land_all(vehicles)
                landing = True
                log.info("mission time %.1f s reached: landing", tau)
                flog.event(t, "land", None, "mission time reached" if flying else "no aircraft flying")
        driver.finish_period(t)
        if opts.timing:
            opts.timing.period(started, opts.timing.now_s(), ticked)
        if progress is not None:
            phase = "mission" if mission_start is not None and not landing else _phase_summary(phases)
            progress(phase, t, None if mission_start is None else t - mission_start)
        if all(v.phase.terminal for v in vehicles.values()):
            flog.period(t, vehicles)  # the final phases
            break
    return FlightResult(
        law=opts.law,
        phases={n: v.phase.value for n, v in vehicles.items()},
        errors={n: str(v.error) for n, v in vehicles.items() if v.error is not None},
        trace=trace.build() if len(trace) > 1 else None,
        mission_start_s=mission_start,
        sim_time_s=t - (t_first or 0.0),
        end_clock_s=t,
        wall_time_s=0.0,
        messages={},
        saturated_ticks=saturated,
        limited_ticks=limited,
    )


def _message_counts(link: VehicleLink) -> dict[str, int]:
    counters = link.channel.counters()
    sysid = link.vehicle.sysid or 0
    # Only the vehicle's own sequence gaps: frames from any other system are not its losses.
    return {
        "sent": counters.frames_sent,
        "received": counters.frames_received,
        "lost": counters.lost_by_sysid.get(sysid, 0),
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


def _why(vehicle: Vehicle) -> str:
    return str(vehicle.error) if vehicle.error else f"{vehicle.name} is {vehicle.phase.value}"


def _land_all(vehicles: dict[str, Vehicle]) -> None:
    for v in vehicles.values():
        v.request_land()


def _phase_summary(phases: dict[str, Phase]) -> str:
    counts: dict[str, int] = {}
    for p in phases.values():
        counts[p.value] = counts.get(p.value, 0) + 1
    return ", ".join(f"{k} {n}" for k, n in sorted(counts.items()))


def default_log_path(mission: str, law: str) -> Path:
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    return Path("logs") / f"{stamp}-{mission}-{law}.mcap"
