"""Velocity that agrees with the vehicle's own positions.

PX4 SIH's EKF reports LOCAL_POSITION_NED velocities that disagree with the derivative of its own
positions by 0.1-0.4 m/s rms, for seconds at a time, while its positions track SIH's ground
truth far better (measured: docs/px4-conformance.md). The formation law's velocity terms would
turn that error into a standing formation error of decimetres. This observer keeps the
autopilot's velocity (smooth, no lag) and adds the low-passed difference between the position's
derivative and it, time constant `tau_s`, so the sum follows the positions in the long run.
On a vehicle whose estimates agree (the ideal mock) the correction stays at zero.
"""

from __future__ import annotations

Vec3 = tuple[float, float, float]
JUMP_M_S = 5.0  # a position step this much faster than the velocity: a reset, not motion


class VelocityBiasObserver:
    """Per vehicle; scalar arithmetic, once per position sample."""

    def __init__(self, tau_s: float) -> None:
        self.tau_s = tau_s
        self.bias: list[float] = [0.0, 0.0, 0.0]
        self._last: tuple[float, Vec3, Vec3] | None = None

    def correct(self, t_s: float, pos: Vec3, vel: Vec3) -> Vec3:
        """The velocity to use for the sample (t_s, pos, vel), in the sample's own frame."""
        last, self._last = self._last, (t_s, pos, vel)
        if last is not None and self.tau_s > 0.0:
            t0, p0, v0 = last
            dt = t_s - t0
            if dt > 0.0:
                gain = min(1.0, dt / self.tau_s)
                for i in range(3):
                    seen = (pos[i] - p0[i]) / dt - 0.5 * (vel[i] + v0[i])
                    if abs(seen) > JUMP_M_S:  # an origin reset or a glitch: start over
                        self.bias = [0.0, 0.0, 0.0]
                        break
                    self.bias[i] += (seen - self.bias[i]) * gain
        b = self.bias
        return (vel[0] + b[0], vel[1] + b[1], vel[2] + b[2])
