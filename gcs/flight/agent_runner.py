"""One aircraft's whole stack as a process of its own: `gcs agent`.

Its MAVLink link, state machine, controller and recording, as `gcs fly` runs them for every
aircraft, with two differences. The fleet's decisions (everyone may arm, the mission starts)
are the supervisor's, ordered over the bus (`gcs.flight.fleet_orders.Supervised`); and the
others are known only from the bus: their states of each tick for the separation guard and the
landing spots, as every agent sees them, so all agents land on the same spots.

An agent may fly a group (`--aircraft` given several times, one `--connect` each): one process,
one formation tick for the group as `gcs fly` ticks the whole fleet, one recording; towards the
supervisor and the others it is still one agent per aircraft (orders, reports and states on
each aircraft's own keys). A companion computer flies one aircraft; a group is for a ground
station that flies several over their radios, or a machine too small for a process each
(docs/deployment.md).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
from typing import Any

import numpy as np

from gcs.agents.controllers import build_agents
from gcs.bus.supervision import OrderServer, who_flies
from gcs.bus.transit_channel import TransitChannel
from gcs.bus.wire_time import wire_time_for
from gcs.bus.zenoh_bus import BusConfig, ZenohSession
from gcs.clock import SimClock, WallClock
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.agent_files import SEPARATOR
from gcs.flight.fleet_orders import OnceForTheGroup, Supervised, SupervisedGroup
from gcs.flight.loop import FlightLoop
from gcs.flight.operator import OperatorInbox
from gcs.flight.plan import flight_plan
from gcs.flight.result import FlightResult, ProgressFn
from gcs.flight.runner import FlyOptions, message_counts, mission_site, open_vehicle_link, signing_counts
from gcs.flight.silent_peers import SilentPeerWatch
from gcs.flight.transit_peers import TransitPeers
from gcs.flight.zenoh_exchange import ZenohExchange
from gcs.mission.model import Mission
from gcs.vehicle.driver import LockstepDriver, RealtimeDriver

log = logging.getLogger(__name__)
LOCKSTEP_WAIT_S = 0.5  # as one process's exchange: long enough for any loaded machine


class AgentRefused(Exception):
    """This agent may not fly (another runs for the aircraft, a bad option)."""


async def fly_agent(
    opts: FlyOptions, aircraft: str | tuple[str, ...], progress: ProgressFn | None = None
) -> FlightResult:
    """`aircraft`: the one this agent flies, or a group flown together in this process (one
    formation tick for all of them, as `gcs fly` flies the whole fleet); `opts.connect`: one
    link to each one's autopilot, in that order; `opts.bus`: the router to meet the supervisor
    and the other agents through."""
    mission = opts.mission
    names = (aircraft,) if isinstance(aircraft, str) else tuple(aircraft)
    _check_group(mission, names, opts.connect)
    plans = {p.name: p for p in flight_plan(mission)}
    hierarchy = build_hierarchy(mission)
    duration = mission.duration_s if opts.duration_s is None else opts.duration_s
    clock: SimClock | WallClock = SimClock() if opts.lockstep else WallClock()
    async with contextlib.AsyncExitStack() as stack:
        session = ZenohSession(opts.bus or BusConfig(), wire_time=wire_time_for(opts.lockstep, clock))
        stack.callback(session.close)
        for name in names:
            _refuse_if_flown(session.config, session, name)
        inbox = OperatorInbox()
        orders = inbox if len(names) == 1 else OnceForTheGroup(inbox)
        members = [Supervised(name, opts.lockstep, orders) for name in names]
        for member in members:
            server = OrderServer(session, member.aircraft, member.handle)
            stack.callback(server.close)
            member.publish = server.publish
        decisions = members[0] if len(members) == 1 else SupervisedGroup(members)
        opts = dataclasses.replace(opts, operator=inbox)

        site = mission_site(mission)
        links = [
            await open_vehicle_link(stack, opts, plans[n], url, clock, site)
            for n, url in zip(names, opts.connect, strict=True)
        ]
        vehicles = {name: link.vehicle for name, link in zip(names, links, strict=True)}
        driver = (
            LockstepDriver(links, clock, first_period_timeout_s=opts.discovery_timeout_s)  # type: ignore[arg-type]
            if opts.lockstep
            else RealtimeDriver(links, clock, mission.control_rate_hz, follow_telemetry=True)
        )
        everyone = build_agents(mission, hierarchy, opts.law)
        agents = {name: everyone[name] for name in names}
        peers = tuple(n for n in mission.agent_names if n not in names)
        guarded = (mission.safety.separation_guard and opts.separation_guard) or mission.geofence.bend
        silent = SilentPeerWatch(
            names, mission.agent_names, mission.exogenous.name, hierarchy,
            lambda n: exchange.latest(names[0], n), mission.link.lost_after_s,
        )  # fmt: skip
        listens = {  # the guard and the landing spots: everyone flown elsewhere
            n: tuple(dict.fromkeys((*agents[n].neighbours, *silent.steers_by, *peers))) for n in names
        }
        exchange = ZenohExchange(session, listens, LOCKSTEP_WAIT_S if opts.lockstep else 0.005)
        flight = FlightLoop(
            opts, hierarchy, agents, duration, driver, vehicles, exchange, None, progress,
            decisions=decisions, guard_peers=peers if guarded else (), silent_peers=silent,
        )  # fmt: skip
        flight.spot_inputs = _spots_from_the_bus(flight, exchange, names, mission.agent_names)
        channel = None
        if peers:
            wait_s = LOCKSTEP_WAIT_S if opts.lockstep else 0.0
            channel = TransitChannel(session, names, peers, 1.0 / mission.control_rate_hz, wait_s)
            stack.callback(channel.close)
            flight.transit_peers = TransitPeers(channel, flight.frame, peers, session.config.stale_after_s)
        connect = session.config.connect
        log.info("agent for %s on %s, bus %s", ", ".join(names), ", ".join(opts.connect), connect)
        result = await flight.run()
        if opts.lockstep:
            who = ", ".join(names)
            log.info("%s: periods held for the supervisor's word: %d", who, decisions.word_waits)
            if channel is not None:
                log.info("%s: transit periods that waited for a peer: %d of %d, %.2f s of wall time",
                         who, channel.waits, channel.reads, channel.waited_s)  # fmt: skip
        for link in links:
            link.channel.close()
        result.messages = {name: message_counts(link) for name, link in zip(names, links, strict=True)}
        result.signing = signing_counts(links)
        return result


def _check_group(mission: Mission, names: tuple[str, ...], connect: tuple[str, ...]) -> None:
    unknown = [n for n in names if n not in mission.agent_names]
    if unknown:
        known = ", ".join(mission.agent_names)
        missing = ", ".join(map(repr, unknown))
        raise AgentRefused(f"mission {mission.name} has no aircraft {missing} (its aircraft: {known})")
    if not names or len(set(names)) != len(names):
        raise AgentRefused(f"each aircraft once: {', '.join(names) or 'none given'}")
    if len(names) > 1 and any(SEPARATOR in n for n in names):
        raise AgentRefused(f"in a group no aircraft's name may hold {SEPARATOR!r}: it names the files")
    if len(connect) != len(names):
        raise AgentRefused(
            f"one link to each aircraft's autopilot (--connect), in --aircraft order: "
            f"{len(names)} aircraft ({', '.join(names)}), {len(connect)} links"
        )


def _refuse_if_flown(config: BusConfig, session: ZenohSession, aircraft: str) -> None:
    """A second agent for one aircraft would fly it against the first: it stops, naming it."""
    first = who_flies(session.zenoh, config.prefix, aircraft, timeout_s=1.0)
    if first is not None:
        raise AgentRefused(f"{aircraft} is already flown by another agent ({first}): not starting a second")


def _spots_from_the_bus(
    flight: FlightLoop, exchange: ZenohExchange, aircraft: tuple[str, ...], names: tuple[str, ...]
) -> Any:
    """Every agent places the landing spots from the same states: the ones published at the
    last tick (its own included; on the wall clock, each one's latest within the bus's stale
    bound), in mission order, so all agents find the same spots (in lockstep exactly; on the
    wall clock from states up to a period apart)."""
    frame = flight.frame
    stale_s = exchange.session.config.stale_after_s
    reader = aircraft[0]  # every aircraft of the group hears the same others

    def inputs(landing: list[str]) -> tuple[list[str], np.ndarray, np.ndarray]:
        tick = flight.last_tick
        if tick is None or not any(n in tick.own for n in aircraft):  # before the mission: where they stand
            found = [n for n in aircraft if flight.vehicles[n].telemetry.pos_ned_m is not None]
            pos = [flight.vehicles[n].telemetry.pos_ned_m for n in found]
            return found, np.array(pos).reshape(-1, 3), np.ones(len(found), dtype=bool)
        stamp = flight.last_tick_s
        found, rows = [], []
        for n in names:
            if n in tick.own:
                found.append(n)
                rows.append(frame.to_ned(tick.own[n].pos_m))
            elif n in aircraft:  # not flying the mission (landing, or never up): where it is
                if (pos := flight.vehicles[n].telemetry.pos_ned_m) is not None:
                    found.append(n)
                    rows.append(np.asarray(pos))
            elif (state := exchange.latest(reader, n)) is not None and stamp - state.stamp_s <= stale_s:
                found.append(n)
                rows.append(frame.to_ned(np.array(state.pos_m)))
        return found, np.array(rows).reshape(-1, 3), np.ones(len(found), dtype=bool)

    return inputs
