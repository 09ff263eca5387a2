"""The exogenous leader's reference p_d(t) with analytic derivatives, and its tracker."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs.mission.model import ExogenousLeader, Reference

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class ReferenceSample:
    pos_m: F64
    vel_m_s: F64
    accel_m_s2: F64


class ReferenceCurve:
    """p_d(t) = offset + rate t + Σ_k a_k cos(ω_k t + φ_k) e_axis(k), compiled to arrays."""

    def __init__(self, reference: Reference) -> None:
        self._offset = np.asarray(reference.offset_m, dtype=np.float64)
        self._rate = np.asarray(reference.rate_m_s, dtype=np.float64)
        terms = reference.cosines
        self._amp = np.array([c.amplitude_m for c in terms])
        self._omega = np.array([c.omega_rad_s for c in terms])
        self._phase = np.array([c.phase_rad for c in terms])
        self._axes = np.zeros((len(terms), 3))
        self._axes[np.arange(len(terms)), [c.axis for c in terms]] = 1.0

    def at(self, t_s: float | F64) -> ReferenceSample:
        """p_d, ṗ_d and p̈_d at time(s) t; rows follow t when t is an array."""
        t = np.asarray(t_s, dtype=np.float64)[..., None]
        phase = self._omega * t + self._phase
        cos, sin = self._amp * np.cos(phase), self._amp * np.sin(phase)
        pos = self._offset + self._rate * t + cos @ self._axes
        vel = self._rate + (-self._omega * sin) @ self._axes + 0 * t
        acc = (-(self._omega**2) * cos) @ self._axes
        return ReferenceSample(pos, vel, acc)


def reference_at(reference: Reference, t_s: float | F64) -> ReferenceSample:
    return ReferenceCurve(reference).at(t_s)


def tracking_input(
    pos_m: F64, vel_m_s: F64, ref: ReferenceSample, leader: ExogenousLeader, drag_per_mass_1_s: float
) -> F64:
    """l0's own controller: feedforward of p̈_d and drag plus PD on the tracking error.

    With ẍ = −(K/m) ẋ + u, the error obeys ë = −(K/m + kd) ė − kp e, so it flies onto the
    reference from wherever the vehicle starts.
    """
    return (
        ref.accel_m_s2
        + drag_per_mass_1_s * ref.vel_m_s
        - leader.tracker_kp_1_s2 * (pos_m - ref.pos_m)
        - leader.tracker_kd_1_s * (vel_m_s - ref.vel_m_s)
    )


OPERATOR_HOLD = "operator"  # `gcs ctl hold`'s reason (gcs.flight.operator)


class HoldableReference:
    """The reference with holds: held at mission time τ, it stays at p_d of that instant with
    ṗ_d = p̈_d = 0, so l0, and the formation with it, holds still; resumed, it goes on from there
    (its time lags τ by the time held). Never held, it is the curve, bit for bit.

    A hold has a reason (the operator's `gcs ctl hold`; telemetry too old to fly on), and the
    reference is held while any reason is: the operator's resume does not resume a reference
    that stale telemetry holds, nor fresh telemetry one the operator holds."""

    def __init__(self, curve: ReferenceCurve) -> None:
        self._curve = curve
        self._paused_s = 0.0
        self._held_since_tau_s: float | None = None
        self._held: ReferenceSample | None = None
        self._reasons: set[str] = set()

    @property
    def held(self) -> bool:
        return self._held is not None

    def held_for(self, reason: str) -> bool:
        return reason in self._reasons

    def hold(self, tau_s: float, reason: str = OPERATOR_HOLD) -> None:
        self._reasons.add(reason)
        if self._held is None:
            at = self._curve.at(tau_s - self._paused_s)
            self._held_since_tau_s = tau_s
            self._held = ReferenceSample(at.pos_m, np.zeros(3), np.zeros(3))

    def resume(self, tau_s: float, reason: str = OPERATOR_HOLD) -> None:
        self._reasons.discard(reason)
        if self._held is not None and not self._reasons:
            assert self._held_since_tau_s is not None
            self._paused_s += tau_s - self._held_since_tau_s
            self._held = self._held_since_tau_s = None

    def at(self, tau_s: float) -> ReferenceSample:
        if self._held is not None:
            return self._held
        return self._curve.at(tau_s - self._paused_s) if self._paused_s else self._curve.at(tau_s)
