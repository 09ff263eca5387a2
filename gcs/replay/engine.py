"""Re-run the recorded ticks through freshly built agents and compare the setpoints.

The agents are rebuilt from the file's own mission and law (or an override) and fed, tick by
tick in recorded order, exactly the inputs they had in flight: their own kinematics and the
neighbour states they received. The attitude mapping is called on the same rows in the same
order as in flight, so a lockstep recording replays bit for bit.
"""

from __future__ import annotations

import contextlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flightmath.thrust_attitude import ThrustLimits
from gcs.agents.controllers import agent_commands, build_agents
from gcs.control.hierarchy import build_hierarchy
from gcs.control.reference import OPERATOR_HOLD
from gcs.control.separation import GuardParams
from gcs.control.setpoint import attitude_setpoint, thrust_limits
from gcs.flight.fence_watch import mission_fence
from gcs.flight.separation_stage import SeparationGuard, guard_tick
from gcs.record.reader import RecordingTruncated, read_topic
from gcs.replay.recorded import RecordedFlight, ReplayError, open_recording, with_gains
from gcs.replay.ticks import RecordedTick, read_ticks

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VehicleDiff:
    """The largest difference between recomputed and recorded commands of one vehicle."""

    ticks: int = 0
    q: float = 0.0  # max |Δq| over components (q and −q are the same attitude)
    thrust: float = 0.0
    u_m_s2: float = 0.0  # max |Δu| over axes, the law's output before the attitude mapping
    first_diverged_tau_s: float | None = None

    @property
    def largest(self) -> float:
        return max(self.q, self.thrust, self.u_m_s2)

    def add(self, tau_s: float, dq: float, dthrust: float, du: float) -> VehicleDiff:
        """With one more tick's differences."""
        first = self.first_diverged_tau_s
        if first is None and (dq or dthrust or du):
            first = tau_s
        return VehicleDiff(
            self.ticks + 1, max(self.q, dq), max(self.thrust, dthrust), max(self.u_m_s2, du), first
        )


@dataclass(frozen=True)
class ReplayResult:
    flight: RecordedFlight
    law: str
    gains: dict[str, float]
    ticks: int
    vehicles: dict[str, VehicleDiff]
    truncated: str | None = None  # the reader's message when the file was cut
    last_tau_s: float | None = None

    @property
    def largest(self) -> float:
        return max((d.largest for d in self.vehicles.values()), default=0.0)

    @property
    def changed(self) -> bool:
        return self.law != self.flight.law or bool(self.gains)


def replay(path: Path, law: str | None = None, gains: dict[str, float] | None = None) -> ReplayResult:
    flight = open_recording(path)
    law = law or flight.law
    if law not in ("finite-time", "pd"):
        raise ReplayError(f"law '{law}': expected finite-time or pd")
    gains = dict(gains or {})
    mission = with_gains(flight.mission, gains)
    agents = build_agents(mission, build_hierarchy(mission), law)  # type: ignore[arg-type]
    limits = thrust_limits(mission.vehicle)
    drag, upsilon = mission.vehicle.drag_per_mass_1_s, mission.follower_gains.upsilon
    # the pairs' rows as flown (metadata; older files: the mission's), the fence's if it bent
    pairs = flight.metadata.get("separation_guard", "on" if mission.safety.separation_guard else "off")
    fence = mission_fence(mission) if mission.geofence.bend else None
    guard = SeparationGuard(mission.safety, drag, upsilon, fence, separation=pairs == "on").params
    diffs: dict[str, VehicleDiff] = {name: VehicleDiff() for name in agents}
    count, last_tau, truncated = 0, None, None
    holds = _reference_holds(path)
    reference = agents[mission.exogenous.name].reference
    try:
        for tick in read_ticks(path):
            while holds and holds[0][0] <= tick.tau_s:  # applied before the tick, as in flight
                tau, command, reason = holds.pop(0)
                getattr(reference, command)(tau, reason)  # hold or resume
            for one in tick.split():
                _replay_tick(one, agents, mission.yaw_ned_rad, limits, guard, diffs)
            count, last_tau = count + 1, tick.tau_s
    except RecordingTruncated as exc:
        truncated = str(exc)
        log.warning("%s; replayed the %d ticks before the cut", exc, count)
    if count == 0 and truncated is None:
        raise ReplayError(
            f"{path}: no complete control ticks recorded (the mission never started, or the file "
            "predates the per-tick /agent/<name>/bus and /setpoint channels)"
        )
    vehicles = {n: d for n, d in diffs.items() if d.ticks}
    return ReplayResult(flight, law, gains, count, vehicles, truncated, last_tau)


def _reference_holds(path: Path) -> list[tuple[float, str, str]]:
    """The reference's holds and resumes by mission time, with their reasons: the operator's
    accepted ones (`gcs.flight.operator`) and stale telemetry's (`gcs.flight.stale_watch`)."""
    out = []
    with contextlib.suppress(RecordingTruncated):
        for msg in read_topic(path, "/events"):
            e = json.loads(msg.data)
            d = e.get("data", {})
            if d.get("command") not in ("hold", "resume"):
                continue
            if e["kind"] == "operator" and d.get("accepted"):
                out.append((float(d["tau_s"]), d["command"], OPERATOR_HOLD))
            elif e["kind"] == "reference":
                out.append((float(d["tau_s"]), d["command"], d["reason"]))
    return out


def _replay_tick(
    tick: RecordedTick, agents: dict[str, Any], yaw_ned_rad: float, limits: ThrustLimits,
    guard: GuardParams, diffs: dict[str, VehicleDiff],
) -> None:  # fmt: skip
    own = {a.name: a.own for a in tick.agents}
    seen = {a.name: a.seen for a in tick.agents}
    # Through the flight's own path (leaders, then followers, each in one call), so the same
    # inputs give the same bits.
    outputs = agent_commands([agents[a.name] for a in tick.agents], tick.tau_s, own, seen)
    u = np.stack([outputs[a.name].u_m_s2 for a in tick.agents])
    u_sent = u
    if all(a.guard_m_s2 is not None for a in tick.agents):  # the flight flew u + Δu
        nominal = {a.name: u[i] for i, a in enumerate(tick.agents)}
        # an agent process guarded its aircraft against the others' states it recorded (one
        # tick's record for all it flew)
        peers = tick.agents[0].guard_peers
        u_sent = u + guard_tick(guard, own, nominal, peers).delta_m_s2
    if all(a.disturbance_m_s2 is not None for a in tick.agents):  # the flight sent u − d̂
        u_sent = u_sent - np.stack([a.disturbance_m_s2 for a in tick.agents])  # type: ignore[misc]
    q, thrust, _ = attitude_setpoint(u_sent, yaw_ned_rad, limits)
    for i, a in enumerate(tick.agents):
        dq = float(min(np.abs(q[i] - a.q_wxyz).max(), np.abs(q[i] + a.q_wxyz).max()))
        du = float(np.abs(u[i] - a.u_m_s2).max())
        diffs[a.name] = diffs[a.name].add(tick.tau_s, dq, abs(float(thrust[i]) - a.thrust), du)
