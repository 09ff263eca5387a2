"""One control tick of every agent: read own telemetry, exchange states, run the laws."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from flightmath.thrust_attitude import ThrustLimits
from gcs.agents.controllers import AgentOutput, agent_commands
from gcs.agents.kinematics import Kinematics, MissionFrame, NeighbourState
from gcs.control.setpoint import attitude_setpoint
from gcs.flight.disturbance_stage import DisturbanceCompensator
from gcs.flight.prediction_stage import StatePredictor
from gcs.flight.separation_stage import SeparationGuard
from gcs.vehicle.state_machine import Vehicle

F64 = NDArray[np.float64]


class StateExchange(Protocol):
    """How agents see each other: `ZenohExchange` in a flight, or any object with this shape."""

    def publish(self, name: str, stamp_s: float, state: NeighbourState) -> None: ...

    async def gather_all(
        self, requests: dict[str, tuple[str, ...]], stamp_s: float
    ) -> dict[str, dict[str, NeighbourState]]: ...


@dataclass(frozen=True)
class TickResult:
    own: dict[str, Kinematics]  # what each agent's law acted on (predicted, with the stage on)
    seen: dict[str, dict[str, NeighbourState]]  # what each agent received from its neighbours
    outputs: dict[str, AgentOutput]
    q_wxyz: dict[str, F64]  # the attitude setpoint sent
    thrust: dict[str, float]
    limited: dict[str, bool]
    measured: dict[str, Kinematics] | None = None  # the vehicles' kinematics; None: same as own
    compensation: dict[str, F64] | None = None  # d̂ of the disturbance stage: u − d̂ was sent
    sample_age_s: dict[str, float] | None = None  # how old each measurement was (our clock)
    at_tick: dict[str, Kinematics] | None = None  # the measurements carried to this tick
    guard: dict[str, F64] | None = None  # Δu of the separation guard: u + Δu was flown
    guard_peers: dict[str, Kinematics] | None = None  # other processes' aircraft the guard kept clear of

    @property
    def kinematics(self) -> dict[str, Kinematics]:
        """Where the aircraft were at this tick, for the figures of merit: the measurements,
        carried from when each was taken when the prediction stage knows how."""
        if self.at_tick is not None:
            return self.at_tick
        return self.own if self.measured is None else self.measured


def _kinematics(vehicles: dict[str, Vehicle], flying: set[str], frame: MissionFrame) -> dict[str, Kinematics]:
    """Own kinematics of every flying vehicle that has a position, in fleet order."""
    names = [n for n, v in vehicles.items() if n in flying and v.telemetry.pos_ned_m is not None
             and v.telemetry.vel_ned_m_s is not None]  # fmt: skip
    if not names:
        return {}
    pos = np.array([vehicles[n].telemetry.pos_ned_m for n in names])
    vel = np.array([vehicles[n].telemetry.vel_ned_m_s for n in names])
    return dict(zip(names, frame.from_ned_rows(pos, vel), strict=True))


def _peers_of_this_tick(
    gathered: dict[str, dict[str, NeighbourState]], peers: tuple[str, ...], stamp_s: float, memory_s: float
) -> dict[str, Kinematics]:
    """The peers heard from within `memory_s`, in `peers`' order (the mission's), each carried
    at its last velocity from its state's stamp to this tick (in lockstep usually this very
    tick's state: nothing to carry). A peer is kept clear of while the bus is out (a router
    restarting) rather than dropped: blind, the guard let two aircraft come 0.17 m apart in a
    1.5 s outage (2026-12-16). The tick's record keeps them for `gcs replay`."""
    states = {n: s for got in gathered.values() for n, s in got.items() if n in peers}
    out = {}
    for n in peers:
        if n in states and (age := stamp_s - states[n].stamp_s) <= memory_s:
            s = states[n]
            out[n] = Kinematics(s.pos_m + s.vel_m_s * age if age > 0 else s.pos_m, s.vel_m_s)
    return out


async def formation_tick(
    t_mission_s: float,
    stamp_s: float,
    agents: dict[str, Any],
    vehicles: dict[str, Vehicle],
    flying: set[str],
    frame: MissionFrame,
    exchange: StateExchange,
    limits: ThrustLimits,
    yaw_ned_rad: float,
    last_u: dict[str, F64],
    predictor: StatePredictor | None = None,
    compensator: DisturbanceCompensator | None = None,
    guard: SeparationGuard | None = None,
    guard_peers: tuple[str, ...] = (),
    guard_peer_memory_s: float = 0.0,
) -> TickResult:
    """Publish, gather, compute and hand each flying vehicle its attitude setpoint.

    l0 needs no one, so it computes first and publishes its current input (the leaders'
    feedforward); every other agent publishes its kinematics, then waits for its neighbours'
    states of this same tick, so a lockstep flight is deterministic. `guard_peers`: aircraft
    flown by other processes (`gcs agent`) whose states the guard keeps clear of, for up to
    `guard_peer_memory_s` after the last one heard.
    """
    measured = _kinematics(vehicles, flying, frame)
    d_hat = None if compensator is None else compensator.update(measured, stamp_s)
    own, ages, at_tick = measured, None, None
    if predictor is not None:
        ages = {n: vehicles[n].sample_age_s(stamp_s) for n in measured}
        uplink = {n: vehicles[n].clock_sync.latency_s for n in measured}
        own = predictor.predict(measured, stamp_s, ages, uplink)
        at_tick = predictor.to_tick(measured, stamp_s, ages)
    outputs: dict[str, AgentOutput] = {}
    seen: dict[str, dict[str, NeighbourState]] = {}
    for name in own:
        agent = agents[name]
        if not agent.neighbours:
            seen[name] = {}
            outputs[name] = agent.command(t_mission_s, own[name], {})
            last_u[name] = outputs[name].u_m_s2
    for name, kin in own.items():
        u = last_u.get(name, np.zeros(3))
        exchange.publish(name, stamp_s, NeighbourState(kin.pos_m, kin.vel_m_s, u, stamp_s))
    others = [agents[n] for n in own if agents[n].neighbours]
    requests = {a.name: a.neighbours for a in others}
    peers: dict[str, Kinematics] = {}
    if guard is not None and guard_peers:
        requests = {n: tuple(dict.fromkeys((*requests.get(n, ()), *guard_peers))) for n in own}
        gathered = await exchange.gather_all(requests, stamp_s)
        seen.update(
            {a.name: {n: s for n, s in gathered[a.name].items() if n in a.neighbours} for a in others}
        )
        peers = _peers_of_this_tick(gathered, guard_peers, stamp_s, guard_peer_memory_s)
    else:
        seen.update(await exchange.gather_all(requests, stamp_s))
    outputs.update(agent_commands(others, t_mission_s, own, seen))  # leaders, followers: one call each
    outputs = {name: outputs[name] for name in own if name in outputs}  # fleet order, as before
    for name, out in outputs.items():
        last_u[name] = out.u_m_s2  # the law's: l0's is the leaders' feedforward
    flown = {name: out.u_m_s2 for name, out in outputs.items()}
    delta = None if guard is None else guard.apply(own, flown, peers)
    if delta:
        flown = {name: u + delta[name] for name, u in flown.items()}
    if predictor is not None:
        predictor.record(stamp_s, flown)
    thrust, limited, quats = {}, {}, {}
    if outputs:
        names = list(outputs)
        u_sent = np.stack([flown[n] for n in names])
        if d_hat is not None:
            u_sent = u_sent - np.stack([d_hat[n] for n in names])
            compensator.record(stamp_s, dict(zip(names, u_sent, strict=True)))  # type: ignore[union-attr]
        q, th, lim = attitude_setpoint(u_sent, yaw_ned_rad, limits)
        for i, name in enumerate(names):
            vehicles[name].set_attitude_target(q[i], float(th[i]))
            thrust[name], limited[name], quats[name] = float(th[i]), bool(lim[i]), q[i]
    compensation = None if d_hat is None else {n: d_hat[n] for n in outputs}
    return TickResult(
        own,
        seen,
        outputs,
        quats,
        thrust,
        limited,
        None if predictor is None else measured,
        compensation,
        ages,
        at_tick,
        delta,
        peers if guard is not None and guard_peers else None,
    )
