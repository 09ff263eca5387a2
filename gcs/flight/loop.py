"""The period loop of a flight: start the mission, tick the formation, land, until all are done.

Each period: the driver releases it (telemetry up to `t` applied), the formation computes and
hands out its setpoints, the driver sends them (and, in lockstep, the period's release), and
only then is the tick booked (trace, recording): bookkeeping never delays a setpoint.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from gcs.agents.kinematics import MissionFrame
from gcs.control.hierarchy import Hierarchy
from gcs.control.reference import OPERATOR_HOLD
from gcs.control.setpoint import thrust_limits
from gcs.flight.battery_watch import BatteryWatch
from gcs.flight.discovery import DiscoveryWatch
from gcs.flight.disturbance_stage import DisturbanceCompensator
from gcs.flight.fence_watch import FenceWatch, mission_fence
from gcs.flight.fleet_orders import FleetDecisions, WholeFleet
from gcs.flight.formation_step import StateExchange, TickResult, formation_tick
from gcs.flight.landing_spots import landing_spots
from gcs.flight.link_watch import LinkWatch
from gcs.flight.live_error import LiveError, live_error
from gcs.flight.lost_leaders import dependents
from gcs.flight.operator import Ack, Command, OperatorInbox, parse
from gcs.flight.plan import flight_plan
from gcs.flight.prediction_stage import StatePredictor
from gcs.flight.preflight_gate import PreflightGate, Verdict, plan_failures
from gcs.flight.result import FlightResult, ProgressFn
from gcs.flight.separation_stage import SeparationGuard
from gcs.flight.separation_watch import SeparationWatch
from gcs.flight.silent_peers import SilentPeerWatch
from gcs.flight.stale_watch import STALE_HOLD, StaleTelemetryWatch
from gcs.flight.trace_builder import TraceBuilder
from gcs.flight.transit_peers import TransitPeers
from gcs.flight.transit_stage import TransitGuard
from gcs.flight.truth_watch import TruthWatch
from gcs.mission.model import Mission, Prediction
from gcs.record.flight_log import FlightLog
from gcs.vehicle.config import LANDING_OR_DOWN, Phase
from gcs.vehicle.driver import LockstepStalled
from gcs.vehicle.state_machine import Vehicle

if TYPE_CHECKING:
    from gcs.flight.runner import FlyOptions

log = logging.getLogger(__name__)


# (who is landing) -> (names, (N, 3) NED positions, (N,) which of them are free to move)
SpotInputs = Callable[[list[str]], tuple[list[str], np.ndarray, np.ndarray]]


@dataclass
class _FlightState:
    mission_start_s: float | None = None
    landing: bool = False
    killed: set[str] = field(default_factory=set)
    saturated_ticks: int = 0
    limited_ticks: int = 0


class FlightLoop:
    def __init__(
        self, opts: FlyOptions, hierarchy: Hierarchy, agents: dict[str, Any], duration_s: float,
        driver: Any, vehicles: dict[str, Vehicle], exchange: StateExchange, fleet: Any,
        progress: ProgressFn | None, truth: TruthWatch | None = None,
        decisions: FleetDecisions | None = None, guard_peers: tuple[str, ...] = (),
        spot_inputs: SpotInputs | None = None, silent_peers: SilentPeerWatch | None = None,
    ) -> None:  # fmt: skip
        """`decisions`: who arms and starts the fleet (`gcs.flight.fleet_orders`; default: this
        loop, which flies it all); `guard_peers`: aircraft flown by other processes that the
        separation guard keeps clear of; `spot_inputs`: where everyone is for the landing spots,
        when other processes fly some (default: this loop's vehicles); `silent_peers`: the
        aircraft flown elsewhere that this loop's steer by, landed on when silent."""
        mission: Mission = opts.mission
        self.opts, self.mission, self.agents = opts, mission, agents
        self.duration_s, self.driver, self.vehicles = duration_s, driver, vehicles
        self.exchange, self.fleet, self.progress = exchange, fleet, progress
        self.frame = MissionFrame(mission.formation_origin_alt_m)
        self.limits = thrust_limits(mission.vehicle)
        self.trace = TraceBuilder(mission.exogenous.name, hierarchy)
        self.flog = FlightLog(opts.recorder, mission, hierarchy)
        self.last_u: dict[str, np.ndarray] = {}
        p = mission.prediction
        if opts.latency_compensation is not None:  # the command line's, over the mission's
            p = dataclasses.replace(p, latency=opts.latency_compensation)
        use = p.enabled and opts.prediction and (max(p.horizon_paper_s) > 0 or p.latency)
        drag = mission.vehicle.drag_per_mass_1_s
        self.predictor = StatePredictor(mission.agent_names, p, drag) if use else None
        dob = mission.disturbance_observer
        self.compensator = (
            DisturbanceCompensator(mission.agent_names, dob, p if use else Prediction(enabled=False), drag)
            if dob.enabled and opts.disturbance_observer
            else None
        )
        use_guard = mission.safety.separation_guard and opts.separation_guard
        upsilon = mission.follower_gains.upsilon
        fence = mission_fence(mission)
        bend = fence if fence is not None and mission.geofence.bend else None
        self.guard = (
            SeparationGuard(mission.safety, drag, upsilon, bend, separation=use_guard)
            if use_guard or bend is not None
            else None
        )
        self.fence_watch = None if fence is None else FenceWatch(fence, self.frame)
        self.transit_guard = TransitGuard(mission.safety, self.flog) if use_guard else None
        self.gate = None
        self._cleared = False  # the gate let everyone arm
        if opts.preflight_gate:
            plan_checks = plan_failures(flight_plan(mission), mission.safety, fence, self.frame)
            self.gate = PreflightGate(plan_checks, mission.safety)
            for v in vehicles.values():
                v.cleared_to_arm = False
        low = mission.safety.land_below_battery
        self.battery_watch = BatteryWatch(low) if low > 0 else None
        stale_s = mission.safety.stale_telemetry_s
        self.stale_watch = StaleTelemetryWatch(stale_s) if stale_s > 0 else None
        self.separation = SeparationWatch()
        self.truth = truth  # the simulator's ground truth (PX4 SIH), measured only
        self.operator = opts.operator or OperatorInbox()
        self._scripted = sorted(opts.operator_at_s)  # tests: submitted when their mission time comes
        self.state = _FlightState()
        self._names = list(vehicles)
        self.link_watch = LinkWatch(driver.links, mission.link, self.flog)
        self._hierarchy = hierarchy
        self._losses_seen: set[str] = set()
        links = dict(zip(self._names, fleet.urls, strict=True)) if fleet is not None else {}
        self.discovery = DiscoveryWatch(links, opts.discovery_timeout_s)
        self.decisions = decisions or WholeFleet()
        self.guard_peers = guard_peers
        self.spot_inputs = spot_inputs
        self.silent_peers = silent_peers
        self.transit_peers: TransitPeers | None = None  # `gcs agent`: the others, outside the mission
        self.last_tick: TickResult | None = None  # the mission's latest, and its time
        self.last_tick_s = 0.0

    async def run(self) -> FlightResult:
        timing, s = self.opts.timing, self.state
        t = 0.0
        t_first: float | None = None  # the flight clock's first period (wall clock: arbitrary origin)
        wall_first = 0.0
        while True:
            try:
                t = await self.driver.next_period()
            except LockstepStalled:
                if t_first is not None:
                    raise
                self._never_a_period(t)
                break
            if s.mission_start_s is None and not s.landing:
                await self.decisions.settle(t)  # lockstep, distributed: the fleet's word for t
            started = timing.now_s() if timing else 0.0
            if t_first is None:
                t_first, wall_first = t, time.perf_counter()
            self.flog.period(t, self.vehicles)
            phases = {n: v.phase for n, v in self.vehicles.items()}
            if s.mission_start_s is None and not s.landing:
                self._through_the_gate(t)
            if s.mission_start_s is None and not s.landing:
                self._start_or_abort(t, phases)
            self._stop_if_asked(t)
            self._operator_commands(t)
            tick = await self._mission_tick(t) if s.mission_start_s is not None and not s.landing else None
            if self.transit_guard is not None:
                self.transit_guard.apply(t, self.vehicles, await self._transit_peers(t))
            self.driver.finish_period(t)
            self.link_watch.check(t)
            self.separation.check(t, self.vehicles)
            if self.truth is not None:
                self.truth.check(t, self.vehicles)
            if self.fence_watch is not None:
                for name in self.fence_watch.check(t, self.vehicles):
                    self._breached(t, name)
            if self.battery_watch is not None:
                for name in self.battery_watch.check(t, self.vehicles):
                    self._low_battery(t, name)
            self.discovery.check(t, self.vehicles)  # after the ticks: they give up on the silent
            self._report(t)
            if timing:
                timing.period(started, timing.now_s(), tick is not None)
            if tick is not None:
                self._book(t, tick)
            if self.progress is not None:
                flying = s.mission_start_s is not None and not s.landing
                tau = None if s.mission_start_s is None else t - s.mission_start_s
                degraded = self.link_watch.degraded
                shown = "mission" + (f" (link degraded: {', '.join(degraded)})" if degraded else "")
                self.progress(shown if flying else _phase_summary(phases), t, tau)
            if all(v.phase.terminal for v in self.vehicles.values()):
                self.flog.period(t, self.vehicles)  # the final phases
                break
        return FlightResult(
            law=self.opts.law,
            phases={n: v.phase.value for n, v in self.vehicles.items()},
            errors={n: str(v.error) for n, v in self.vehicles.items() if v.error is not None},
            trace=self.trace.build() if len(self.trace) > 1 else None,
            mission_start_s=s.mission_start_s,
            sim_time_s=t - (t_first or 0.0),
            end_clock_s=t,
            wall_time_s=time.perf_counter() - wall_first if t_first is not None else 0.0,
            messages={},
            link=self.link_watch.summary(),
            saturated_ticks=s.saturated_ticks,
            limited_ticks=s.limited_ticks,
            closest_pair=None if self.separation.closest is None else self.separation.closest.as_summary(),
            closest_pair_truth=None if self.truth is None else self.truth.summary(),
            separation_guard=None
            if self.guard is None
            else self.guard.counts.as_summary(
                self.guard.config, self.guard.params.separation, self.guard.params.fence is not None
            ),
            geofence_breaches=None if self.fence_watch is None else dict(self.fence_watch.breached),
            preflight_failures=[] if self.gate is None else [str(f) for f in self.gate.failures],
            battery_landed=None if self.battery_watch is None else dict(self.battery_watch.landed),
            stale_telemetry=None if self.stale_watch is None else self.stale_watch.summary(),
            transit_guard=None if self.transit_guard is None else self.transit_guard.summary(),
        )

    def _start_or_abort(self, t: float, phases: dict[str, Phase]) -> None:
        failed = [n for n, p in phases.items() if p in (Phase.FAILED, Phase.LOST, Phase.UNSEEN)]
        # landed before the mission (its battery, the fence): the mission is flown by the whole
        # fleet or by none, as the pre-flight gate arms all or none (else the others hover at
        # their start points for ever, waiting for it to be ready)
        landed = [n for n, p in phases.items() if p in LANDING_OR_DOWN]
        if failed:
            # The aircraft never heard from are named, with their links, by the discovery watch.
            heard = [n for n in failed if phases[n] is not Phase.UNSEEN]
            if heard:
                log.error("before the mission: %s", "; ".join(_why(self.vehicles[n]) for n in heard))
            self.flog.event(t, "land", None, "a vehicle failed before the mission", failed=failed)
            self._land_all()
        elif landed:
            log.error("before the mission: %s landed; the mission needs every aircraft: landing the fleet",
                      ", ".join(landed))  # fmt: skip
            self.flog.event(t, "land", None, "an aircraft landed before the mission", landed=landed)
            self._land_all()
        elif all(p is Phase.READY for p in phases.values()):
            start = self.decisions.mission_start_s(t)
            if start is None:
                return
            for v in self.vehicles.values():
                v.start_mission()
            self.state.mission_start_s = start
            n = len(self.vehicles)
            self.flog.event(t, "mission_start", None, f"{n} aircraft at their start points", start_s=start)
            log.info("all %d aircraft at their start points: mission starts", n)

    def _report(self, t: float) -> None:
        gate = "off" if self.gate is None else self.gate.verdict.value
        failures = [] if self.gate is None else [str(f) for f in self.gate.failures]
        guarded = 0 if self.guard is None else self.guard.counts.ticks
        self.decisions.report(
            t, self.vehicles, gate, failures, self.state.mission_start_s, self.link_watch.quality, guarded,
            self._error_of,
        )

    def _error_of(self, name: str) -> LiveError:
        """`gcs.flight.live_error` while the aircraft flies its part; not known otherwise."""
        if self.vehicles[name].phase is not Phase.MISSION:
            return LiveError()
        return live_error(name, self.last_tick, self._hierarchy, self.mission.exogenous.name)

    def _through_the_gate(self, t: float) -> None:
        """`gcs.flight.preflight_gate`: all arm together once every check passed; a failed
        check lands (ends) the flight before anyone arms, one line per aircraft and check."""
        gate = self.gate
        if gate is None or self._cleared:
            return
        verdict = gate.check(t, self.vehicles)
        if verdict is Verdict.OPEN:
            if not self.decisions.cleared_to_arm(t):
                return  # the others' checks are not all known to have passed
            self._cleared = True
            for v in self.vehicles.values():
                v.cleared_to_arm = True
            log.info("pre-flight checks passed for all %d aircraft: arming", len(self.vehicles))
            self.flog.event(t, "preflight_passed", None, "every pre-flight check passed")
        elif verdict is Verdict.CLOSED:
            for failure in gate.failures:
                log.error("%s", failure)
                self.flog.event(t, "preflight_failed", failure.aircraft, str(failure), check=failure.check)
            self.flog.event(t, "land", None, "a pre-flight check failed: nobody arms")
            self._land_all()

    def _never_a_period(self, t: float) -> None:
        """Lockstep: no vehicle ever reported a period, so no simulated time passed in which
        they could time out; the driver waited the discovery timeout in wall time instead."""
        heard = [n for n, v in self.vehicles.items() if v.telemetry.last_heartbeat_s is not None]
        if heard:
            log.error(
                "lockstep: %s sent heartbeats but no period: is the fleet in lockstep? (else fly with"
                " --clock realtime)", ", ".join(heard),
            )  # fmt: skip
        self.flog.event(t, "land", None, "no vehicle reported a lockstep period")
        self._land_all()
        self.discovery.report_unseen(self.vehicles, self.opts.discovery_timeout_s)
        self.flog.period(t, self.vehicles)  # the final phases

    def _stop_if_asked(self, t: float) -> None:
        if self.opts.stop is not None and self.opts.stop.is_set() and not self.state.landing:
            log.warning("stop requested: landing the fleet")
            self.flog.event(t, "land", None, "stop requested")
            self._land_all()

    def _operator_commands(self, t: float) -> None:
        """`gcs.flight.operator`: each command applied, answered and recorded, before the tick."""
        s = self.state
        tau = None if s.mission_start_s is None else t - s.mission_start_s
        while self._scripted and tau is not None and tau >= self._scripted[0][0]:
            self.operator.submit(self._scripted.pop(0)[1])
        for pending in self.operator.take():
            ack = self._apply(pending.text, t, tau)
            (log.warning if ack.accepted else log.error)("operator %s: %s", pending.text, ack.detail)
            pending.answer(ack)
            self.flog.event(t, "operator", None, f"{pending.text}: {ack.detail}", command=ack.command,
                            accepted=ack.accepted, tau_s=tau)  # fmt: skip

    def _apply(self, text: str, t: float, tau: float | None) -> Ack:
        command = parse(text)
        if command is None:
            names = ", ".join(c.value for c in Command)
            return Ack(text, False, f"unknown command (one of {names})", t, tau)
        s = self.state
        if command in (Command.HOLD, Command.RESUME):
            if tau is None or s.landing:
                return Ack(text, False, "no mission flying", t, tau)
            reference = self.agents[self.mission.exogenous.name].reference
            if command is Command.HOLD:
                detail = "already held" if reference.held_for(OPERATOR_HOLD) else "reference held"
                reference.hold(tau)
            else:
                detail = "reference resumed" if reference.held_for(OPERATOR_HOLD) else "not held"
                reference.resume(tau)
                if reference.held:  # by another reason: the operator's resume does not end it
                    detail += f" by the operator; still held: {STALE_HOLD}"
            return Ack(text, True, detail, t, tau)
        if command is Command.LAND:
            if s.landing:
                return Ack(text, True, "already landing", t, tau)
            self.flog.event(t, "land", None, "operator: land")
            self._land_all()
            return Ack(text, True, "every aircraft lands where it is", t, tau)
        self.flog.event(t, "land", None, "operator: abort")
        for v in self.vehicles.values():
            v.abort()
        s.landing = True
        return Ack(text, True, "every aircraft lands now and disarms on the ground", t, tau)

    async def _mission_tick(self, t: float) -> TickResult:
        s = self.state
        assert s.mission_start_s is not None
        tau = t - s.mission_start_s
        for name, at in self.opts.kill_at_s.items():
            if tau >= at and name not in s.killed and self.fleet is not None:
                self.fleet.kill(self._names.index(name))
                s.killed.add(name)
                log.warning("killed %s at mission time %.2f s (test)", name, tau)
                self.flog.event(t, "kill", name, "simulated power loss (test)")
        flying = {n for n, v in self.vehicles.items() if v.phase is Phase.MISSION}
        stale = self._judge_the_telemetry(t, tau, flying)
        tick = await formation_tick(
            tau, t, self.agents, self.vehicles, flying, self.frame, self.exchange, self.limits,
            self.mission.yaw_ned_rad, self.last_u, self.predictor, self.compensator,
            self.guard, self.guard_peers, self.mission.link.lost_after_s,
        )  # fmt: skip
        for name in stale:  # after the tick: the law ran (and is recorded), its setpoint is not sent
            self.vehicles[name].brake()
        self.last_tick, self.last_tick_s = tick, t
        self._land_who_steers_by_the_lost(t)
        self._land_if_a_peer_fell_silent(t)
        if tau >= self.duration_s or not flying:
            self._land_all()
            log.info("mission time %.1f s reached: landing", tau)
            self.flog.event(t, "land", None, "mission time reached" if flying else "no aircraft flying")
        return tick

    def _judge_the_telemetry(self, t: float, tau: float, flying: set[str]) -> tuple[str, ...]:
        """`gcs.flight.stale_watch`: who is braked this period instead of flown on old samples.
        The reference holds while anyone is (before the tick, as the operator's hold, so `gcs
        replay` applies it where the flight did), when this loop flies the whole fleet; an agent
        process flying part of it only brakes (one process's hold would set its reference apart
        from the others')."""
        watch = self.stale_watch
        if watch is None:
            return ()
        change = watch.check(t, {n: self.vehicles[n].sample_age_s(t) for n in flying})
        for name, age in change.became_stale.items():
            text = f"its newest position is {age:.2f} s old: braking on its autopilot's estimate"
            log.warning("%s: %s", name, text)
            self.flog.event(t, "stale_telemetry", name, text, age_s=round(age, 4), tau_s=tau)
        for name, spell in change.fresh_again.items():
            text = f"telemetry fresh again after {spell:.2f} s: flown on it"
            log.info("%s: %s", name, text)
            self.flog.event(t, "fresh_telemetry", name, text, stale_for_s=round(spell, 4), tau_s=tau)
        if not isinstance(self.decisions, WholeFleet):
            return watch.stale
        reference = self.agents[self.mission.exogenous.name].reference
        if bool(watch.stale) != reference.held_for(STALE_HOLD):
            command = "hold" if watch.stale else "resume"
            getattr(reference, command)(tau, STALE_HOLD)
            text = "reference held: stale telemetry" if watch.stale else "reference resumed: telemetry fresh"
            self.flog.event(t, "reference", None, text, command=command, reason=STALE_HOLD, tau_s=tau)
        return watch.stale

    def _book(self, t: float, tick: TickResult) -> None:
        assert self.state.mission_start_s is not None
        tau = t - self.state.mission_start_s
        self.trace.add(tau, tick)
        self.state.saturated_ticks += sum(bool(o.internals.get("saturated")) for o in tick.outputs.values())
        self.state.limited_ticks += sum(tick.limited.values())
        self.flog.tick(t, tau, tick)

    def _low_battery(self, t: float, name: str) -> None:
        """`gcs.flight.battery_watch`: it lands with whoever steers by it; the others fly on."""
        charge = self.battery_watch.landed[name][1]  # type: ignore[union-attr]
        self.flog.event(t, "battery_low", name, f"battery at {charge:.0%}", remaining=charge)
        self._land_with_dependents(t, name, f"{name}'s battery is low")

    def _land_with_dependents(self, t: float, name: str, why: str) -> None:
        if name == self.mission.exogenous.name:
            log.warning("%s: landing the fleet", why)
            self.flog.event(t, "land", None, why)
            self._land_all()
            return
        # those flown here (an agent process flies one; the others hear of it by its silence)
        landing = [name, *(n for n in dependents(name, self.mission.exogenous.name, self._hierarchy)
                           if n in self.vehicles and not self.vehicles[n].phase.terminal)]  # fmt: skip
        log.warning("%s: landing %s", why, ", ".join(landing))
        self.flog.event(t, "land", None, why, vehicles=landing)
        spots = self._spots(landing)
        for n in landing:
            self.vehicles[n].request_land(spots.get(n))

    def _breached(self, t: float, name: str) -> None:
        """`gcs.flight.fence_watch`: land the aircraft beyond the fence and who steers by it, or all."""
        self.flog.event(t, "geofence_breach", name, "crossed the geofence",
                        position_paper_m=self.fence_watch.breached[name][1])  # type: ignore[union-attr]  # fmt: skip
        if self.mission.geofence.breach_action == "land_all":
            log.error("%s crossed the geofence: landing the fleet", name)
            self.flog.event(t, "land", None, f"{name} crossed the geofence")
            self._land_all()
            return
        self._land_with_dependents(t, name, f"{name} crossed the geofence")

    def _land_who_steers_by_the_lost(self, t: float) -> None:
        """`gcs.flight.lost_leaders`: an aircraft lost in the mission lands those that steer by it."""
        for name, v in self.vehicles.items():
            if name in self._losses_seen or v.phase not in (Phase.LOST, Phase.FAILED):
                continue
            self._losses_seen.add(name)
            steer_by = [n for n in dependents(name, self.mission.exogenous.name, self._hierarchy)
                        if n in self.vehicles and not self.vehicles[n].phase.terminal]  # fmt: skip
            if steer_by:
                log.warning("%s lost: landing %s, which steer by it", name, ", ".join(steer_by))
                self.flog.event(t, "land", None, f"{name} lost: its dependents land", vehicles=steer_by)
                spots = self._spots(steer_by)
                for n in steer_by:
                    self.vehicles[n].request_land(spots.get(n))

    async def _transit_peers(self, t: float) -> dict[str, Any] | None:
        """Outside the mission's ticks, the states of the aircraft other processes fly (and ours
        to them)."""
        s = self.state
        if self.transit_peers is None or (s.mission_start_s is not None and not s.landing):
            return None
        return await self.transit_peers.exchange(t, self.vehicles)

    def _land_if_a_peer_fell_silent(self, t: float) -> None:
        """`gcs.flight.silent_peers`: an agent process lands if an aircraft it steers by is silent."""
        watch, s = self.silent_peers, self.state
        if watch is None or s.landing or s.mission_start_s is None:
            return
        found = watch.silent(t, s.mission_start_s)
        if found is None:
            return
        why = f"{found.name} silent on the bus for {found.silent_s:.1f} s"
        log.warning("%s: %s land%s", why, ", ".join(found.landing), "s" * (len(found.landing) == 1))
        for name in found.landing:
            self.flog.event(t, "land", name, why, silent=found.name)
        flying_on = [n for n, v in self.vehicles.items() if not v.phase.terminal and n not in found.landing]
        if not flying_on:
            self._land_all()
            return
        spots = self._spots(list(found.landing))
        for name in found.landing:
            self.vehicles[name].request_land(spots.get(name))

    def _land_all(self) -> None:
        spots = self._spots(list(self.vehicles))
        for name, v in self.vehicles.items():
            v.request_land(spots.get(name))
        self.state.landing = True

    def _spots(self, landing: list[str]) -> dict[str, tuple[float, float, float]]:
        """`gcs.flight.landing_spots` for those of `landing` that fly in OFFBOARD (common frame,
        at their height): each flies to its spot and stops there (CLEARING) before NAV_LAND,
        the one above another sideways, the others back to where the tick found them. At rest
        because PX4's AUTO_LAND taken at the formation's 0.6-1.2 m/s overshot by 0.6-1.7 m
        before it came back (PX4 SIH, mocap, 2026-12-18; docs/safety.md); the transit guard
        keeps the stops apart (without it, two leaders braking back came 0.37 m apart)."""
        up = {n: v for n, v in self.vehicles.items()
              if v.telemetry.pos_ned_m is not None and not v.phase.terminal}  # fmt: skip
        if self.spot_inputs is not None:  # other processes fly the others: as every agent sees them
            names, pos, moving = self.spot_inputs(landing)
        else:
            names = list(up)
            pos = np.array([up[n].telemetry.pos_ned_m for n in names]).reshape(-1, 3)
            moving = np.array([n in landing and up[n].phase in (Phase.READY, Phase.MISSION) for n in names])
        if not names or not up:
            return {}
        # a spot counts as reached within the clearing tolerance, by each of two neighbours: the
        # spots are twice that further apart
        tolerance = max(v.config.clearing_tolerance_m for v in self.vehicles.values())
        spots = landing_spots(pos, self.mission.safety.barrier_m + 2 * tolerance, fixed=~moving)
        return {n: (float(spots[i, 0]), float(spots[i, 1]), float(pos[i, 2]))
                for i, n in enumerate(names) if moving[i] and n in up}  # fmt: skip


def _why(vehicle: Vehicle) -> str:
    return str(vehicle.error) if vehicle.error else f"{vehicle.name} is {vehicle.phase.value}"


def _phase_summary(phases: dict[str, Phase]) -> str:
    counts: dict[str, int] = {}
    for p in phases.values():
        counts[p.value] = counts.get(p.value, 0) + 1
    return ", ".join(f"{k} {n}" for k, n in sorted(counts.items()))
