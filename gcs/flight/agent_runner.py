"""One aircraft's whole stack as a process of its own: `gcs agent`.

Its MAVLink link, state machine, controller and recording, as `gcs fly` runs them for every
aircraft, with two differences. The fleet's decisions (everyone may arm, the mission starts)
are the supervisor's, ordered over the bus (`gcs.flight.fleet_orders.Supervised`); and the
others are known only from the bus: their states of each tick for the separation guard and the
landing spots, as every agent sees them, so all agents land on the same spots.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
from typing import Any

import numpy as np

from gcs.agents.controllers import build_agents
from gcs.bus.supervision import OrderServer, who_flies
from gcs.bus.wire_time import wire_time_for
from gcs.bus.zenoh_bus import BusConfig, ZenohSession
from gcs.clock import SimClock, WallClock
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.fleet_orders import Supervised
from gcs.flight.loop import FlightLoop
from gcs.flight.operator import OperatorInbox
from gcs.flight.plan import flight_plan
from gcs.flight.result import FlightResult, ProgressFn
from gcs.flight.runner import FlyOptions, message_counts, mission_site, open_vehicle_link, signing_counts
from gcs.flight.silent_peers import SilentPeerWatch
from gcs.flight.zenoh_exchange import ZenohExchange
from gcs.vehicle.driver import LockstepDriver, RealtimeDriver

log = logging.getLogger(__name__)
LOCKSTEP_WAIT_S = 0.5  # as one process's exchange: long enough for any loaded machine


class AgentRefused(Exception):
    """This agent may not fly (another runs for the aircraft, a bad option)."""


async def fly_agent(opts: FlyOptions, aircraft: str, progress: ProgressFn | None = None) -> FlightResult:
    """`opts.connect`: the one link to this aircraft's autopilot; `opts.bus`: the router to meet
    the supervisor and the other agents through."""
    mission = opts.mission
    if aircraft not in mission.agent_names:
        known = ", ".join(mission.agent_names)
        raise AgentRefused(f"mission {mission.name} has no aircraft {aircraft!r} (its aircraft: {known})")
    if len(opts.connect) != 1:
        raise AgentRefused(
            f"an agent flies one aircraft: give one link to {aircraft}'s autopilot (--connect)"
        )
    plan = next(p for p in flight_plan(mission) if p.name == aircraft)
    hierarchy = build_hierarchy(mission)
    duration = mission.duration_s if opts.duration_s is None else opts.duration_s
    clock: SimClock | WallClock = SimClock() if opts.lockstep else WallClock()
    async with contextlib.AsyncExitStack() as stack:
        session = ZenohSession(opts.bus or BusConfig(), wire_time=wire_time_for(opts.lockstep, clock))
        stack.callback(session.close)
        _refuse_if_flown(session.config, session, aircraft)
        inbox = OperatorInbox()
        decisions = Supervised(aircraft, opts.lockstep, inbox)
        server = OrderServer(session, aircraft, decisions.handle)
        stack.callback(server.close)
        decisions.publish = server.publish
        opts = dataclasses.replace(opts, operator=inbox)

        link = await open_vehicle_link(stack, opts, plan, opts.connect[0], clock, mission_site(mission))
        vehicles = {aircraft: link.vehicle}
        driver = (
            LockstepDriver([link], clock, first_period_timeout_s=opts.discovery_timeout_s)  # type: ignore[arg-type]
            if opts.lockstep
            else RealtimeDriver([link], clock, mission.control_rate_hz, follow_telemetry=True)
        )
        agent = build_agents(mission, hierarchy, opts.law)[aircraft]
        peers = tuple(n for n in mission.agent_names if n != aircraft)
        guarded = (mission.safety.separation_guard and opts.separation_guard) or mission.geofence.bend
        silent = SilentPeerWatch(
            aircraft, mission.agent_names, mission.exogenous.name, hierarchy,
            lambda n: exchange.latest(aircraft, n), mission.link.lost_after_s,
        )  # fmt: skip
        listens = tuple(
            dict.fromkeys((*agent.neighbours, *silent.steers_by, *peers))
        )  # the guard, spots: all
        exchange = ZenohExchange(session, {aircraft: listens}, LOCKSTEP_WAIT_S if opts.lockstep else 0.005)
        flight = FlightLoop(
            opts, hierarchy, {aircraft: agent}, duration, driver, vehicles, exchange, None, progress,
            decisions=decisions, guard_peers=peers if guarded else (), silent_peers=silent,
        )  # fmt: skip
        flight.spot_inputs = _spots_from_the_bus(flight, exchange, aircraft, mission.agent_names)
        log.info("agent for %s on %s, bus %s", aircraft, opts.connect[0], session.config.connect)
        result = await flight.run()
        if opts.lockstep:
            log.info("%s: periods held for the supervisor's word: %d", aircraft, decisions.word_waits)
        link.channel.close()
        result.messages = {aircraft: message_counts(link)}
        result.signing = signing_counts([link])
        return result


def _refuse_if_flown(config: BusConfig, session: ZenohSession, aircraft: str) -> None:
    """A second agent for one aircraft would fly it against the first: it stops, naming it."""
    first = who_flies(session.zenoh, config.prefix, aircraft, timeout_s=1.0)
    if first is not None:
        raise AgentRefused(f"{aircraft} is already flown by another agent ({first}): not starting a second")


def _spots_from_the_bus(
    flight: FlightLoop, exchange: ZenohExchange, aircraft: str, names: tuple[str, ...]
) -> Any:
    """Every agent places the landing spots from the same states: the ones published at the
    last tick (its own included; on the wall clock, each one's latest within the bus's stale
    bound), in mission order, so all agents find the same spots (in lockstep exactly; on the
    wall clock from states up to a period apart)."""
    frame = flight.frame
    stale_s = exchange.session.config.stale_after_s

    def inputs(landing: list[str]) -> tuple[list[str], np.ndarray, np.ndarray]:
        tick = flight.last_tick
        if tick is None or aircraft not in tick.own:  # before the mission: where it stands
            tel = flight.vehicles[aircraft].telemetry
            pos = [] if tel.pos_ned_m is None else [tel.pos_ned_m]
            return [aircraft][: len(pos)], np.array(pos).reshape(-1, 3), np.ones(len(pos), dtype=bool)
        stamp = flight.last_tick_s
        found, rows = [], []
        for n in names:
            if n == aircraft:
                found.append(n)
                rows.append(frame.to_ned(tick.own[n].pos_m))
            elif (state := exchange.latest(aircraft, n)) is not None and stamp - state.stamp_s <= stale_s:
                found.append(n)
                rows.append(frame.to_ned(np.array(state.pos_m)))
        return found, np.array(rows).reshape(-1, 3), np.ones(len(found), dtype=bool)

    return inputs
