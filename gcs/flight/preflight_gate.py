"""The pre-flight gate: nobody arms unless every check passes for every aircraft.

Checks, each failure one line naming the aircraft and the check:
- the plan: start points at least `[safety] min_separation_m` apart and inside the geofence
  (known before any vehicle is heard; a failing plan flies nobody);
- per aircraft, once every aircraft is configured (discovered, streams set, EKF origin and a
  position known): PX4's pre-arm checks passed (SYS_STATUS health), a valid position estimate
  (ESTIMATOR_STATUS: attitude, horizontal velocity and absolute horizontal and vertical position,
  no GPS glitch or accelerometer error; PX4 SIH sets constant-position mode along with all of
  these, so that flag is not read), and at least
  `[safety] arm_above_battery` of charge (SYS_STATUS).
The per-aircraft checks may take a while to pass (PX4's heading estimate settles 4-6 s after
boot); they are given `[safety] preflight_timeout_s` from the moment all are configured.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from gcs.agents.kinematics import MissionFrame
from gcs.control.geofence import Fence
from gcs.flight.plan import AircraftPlan
from gcs.mission.model import SafetyConfig
from gcs.vehicle.config import Phase
from gcs.vehicle.state_machine import Vehicle

ESTIMATE_NEEDED = (mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ | mav.ESTIMATOR_POS_HORIZ_ABS
                   | mav.ESTIMATOR_POS_VERT_ABS)  # fmt: skip
# Not CONST_POS_MODE: PX4 SIH's EKF2 reports it along with an absolute position (flags 0x3ff)
ESTIMATE_BAD = mav.ESTIMATOR_GPS_GLITCH | mav.ESTIMATOR_ACCEL_ERROR


class Verdict(enum.Enum):
    WAITING = "waiting"
    OPEN = "open"  # every check passed: all may arm
    CLOSED = "closed"  # a check failed for good: nobody arms


@dataclass(frozen=True)
class Failure:
    aircraft: str
    check: str
    detail: str

    def __str__(self) -> str:
        return f"{self.aircraft}: pre-flight check '{self.check}' failed: {self.detail}"


def plan_failures(plan: tuple[AircraftPlan, ...], safety: SafetyConfig, fence: Fence | None,
                  frame: MissionFrame) -> list[Failure]:  # fmt: skip
    """The start points' checks: apart from each other, inside the fence."""
    out = []
    ned = np.array([p.start_ned_m for p in plan])
    i, j = np.triu_indices(len(plan), k=1)
    d = np.linalg.norm(ned[i] - ned[j], axis=1)
    for a, b, dist in zip(i, j, d, strict=True):
        if dist < safety.min_separation_m:
            out.append(Failure(plan[a].name, "start separation",
                               f"its start point is {dist:.2f} m from {plan[b].name}'s "
                               f"(min_separation_m {safety.min_separation_m:g})"))  # fmt: skip
    if fence is not None:
        paper = np.array([k.pos_m for k in frame.from_ned_rows(ned, np.zeros_like(ned))])
        for p, beyond in zip(plan, fence.outside(paper), strict=True):
            if beyond:
                out.append(Failure(p.name, "start inside the geofence", "its start point is beyond it"))
    return out


def vehicle_failures(name: str, v: Vehicle, safety: SafetyConfig) -> list[Failure]:
    tel, out = v.telemetry, []
    if tel.prearm_ok is not True:
        last = f" (last: {tel.preflight_text!r})" if tel.preflight_text else ""
        out.append(Failure(name, "pre-arm", f"PX4's pre-arm checks have not passed{last}"))
    flags = tel.estimator_flags
    if flags is None:
        out.append(Failure(name, "position estimate", "no ESTIMATOR_STATUS received"))
    elif flags & ESTIMATE_NEEDED != ESTIMATE_NEEDED or flags & ESTIMATE_BAD:
        out.append(Failure(name, "position estimate", f"ESTIMATOR_STATUS flags {flags:#x}"))
    charge = tel.battery_remaining
    if charge is None or charge < safety.arm_above_battery:
        shown = "not reported" if charge is None else f"{charge:.0%}"
        out.append(Failure(name, "battery", f"{shown}, below {safety.arm_above_battery:.0%}"))
    return out


class PreflightGate:
    def __init__(self, plan_checks: list[Failure], safety: SafetyConfig) -> None:
        """`plan_checks`: `plan_failures`' lines, reported once every aircraft is configured
        (so a failing plan names the check, not aircraft never flown)."""
        self._safety = safety
        self._plan = list(plan_checks)
        self.failures: list[Failure] = []
        self.verdict = Verdict.WAITING
        self._configured_at_s: float | None = None

    def check(self, t_s: float, vehicles: dict[str, Vehicle]) -> Verdict:
        if self.verdict is not Verdict.WAITING:
            return self.verdict
        if any(v.phase in (Phase.DISCOVER, Phase.CONFIGURE) for v in vehicles.values()):
            return self.verdict  # not everyone configured yet (or heard: the discovery watch's)
        if any(v.phase is not Phase.ARM for v in vehicles.values()):
            return self.verdict  # one failed or was lost: the loop aborts the start
        if self._configured_at_s is None:
            self._configured_at_s = t_s
        if self._plan:
            self.failures, self.verdict = self._plan, Verdict.CLOSED
            return self.verdict
        failing = [f for n, v in vehicles.items() for f in vehicle_failures(n, v, self._safety)]
        if not failing:
            self.verdict = Verdict.OPEN
        elif t_s - self._configured_at_s > self._safety.preflight_timeout_s:
            self.failures, self.verdict = failing, Verdict.CLOSED
        return self.verdict
