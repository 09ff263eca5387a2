"""What lies between the autopilot's commands and the airframe: PX4 SIH's measured delays.

The attitude loop's commands reach the airframe `att_delay_s` late (PX4 SIH: its attitude
starts moving 0.10-0.13 s after a setpoint where the mock's P loop alone starts in 0.04 s; the
difference is the mavlink-to-mixer pipeline and the motors' torque lag, docs/px4-conformance.md),
and the motors' thrust follows its command with first-order lag `motor_tau_s` (SIH_T_TAU).
A stage of its own in front of the physics, so the physics step (and its bit-for-bit oracle)
stays as it was; with both at zero (and no tilt error) the commands pass through untouched.
The estimator's tilt error (`autopilot/estimator_errors.TiltError`) is applied here too: the
airframe holds the commanded attitude turned by it, refreshed every `TILT_REFRESH_S`.
"""

from __future__ import annotations

import numpy as np

from firmware_sim.autopilot.estimator_errors import TiltError
from firmware_sim.physics.state import F64, ActuatorCommands
from flightmath import quaternion

TILT_REFRESH_S = 0.02


class ActuatorDynamics:
    """Per-vehicle delays on the attitude command and lag on the thrust, vectorised."""

    def __init__(
        self, n: int, dt_s: float, att_delay_s: F64, motor_tau_s: F64, tilt: TiltError | None = None
    ) -> None:
        self._dt = dt_s
        self._tilt = tilt if tilt is not None and tilt.enabled else None
        self._tilt_q: F64 | None = None
        self._tilt_at_s = -1.0
        self.set_delays(np.asarray(att_delay_s, float), np.asarray(motor_tau_s, float))
        self._rows = np.arange(n)
        self._at = 0
        self._thrust: F64 | None = None

    def set_delays(self, att_delay_s: F64, motor_tau_s: F64) -> None:
        self._lag_steps = np.rint(np.maximum(att_delay_s, 0.0) / self._dt).astype(int)
        self._alpha = np.where(motor_tau_s > 0, self._dt / np.maximum(motor_tau_s, self._dt), 1.0)
        size = int(self._lag_steps.max()) + 1
        self._q = np.zeros((size, len(att_delay_s), 4))
        self._q[:, :, 0] = 1.0
        self._rate = np.zeros((size, len(att_delay_s), 3))
        self._enabled = np.ones((size, len(att_delay_s)), bool)
        self._filled = False

    def tilt_of(self, index: int) -> tuple[float, float, float, float] | None:
        """The tilt error vehicle `index` flies with now (w, x, y, z), or None without one."""
        return None if self._tilt_q is None else tuple(self._tilt_q[index].tolist())  # type: ignore[return-value]

    def step(self, cmd: ActuatorCommands, t_s: float = 0.0) -> ActuatorCommands:
        """The commands the airframe feels this physics step."""
        size = len(self._q)
        if not self._filled:  # start from the first command, as if it had always been there
            self._q[:], self._rate[:] = cmd.q_sp, cmd.rate_ff_body_rad_s
            self._enabled[:] = cmd.attitude_enabled
            self._filled = True
        self._at = (self._at + 1) % size
        self._q[self._at], self._rate[self._at] = cmd.q_sp, cmd.rate_ff_body_rad_s
        self._enabled[self._at] = cmd.attitude_enabled
        read = (self._at - self._lag_steps) % size
        thrust = np.where(cmd.motors_on, cmd.thrust_sp, 0.0)
        if self._thrust is None:
            self._thrust = thrust.copy()
        self._thrust = self._thrust + (thrust - self._thrust) * self._alpha
        q = self._q[read, self._rows]
        if self._tilt is not None:
            if self._tilt_q is None or t_s - self._tilt_at_s >= TILT_REFRESH_S:
                self._tilt_q, self._tilt_at_s = self._tilt.quaternions(t_s), t_s
            q = quaternion.multiply(self._tilt_q, q)  # turned in the NED frame
        return ActuatorCommands(
            q, self._rate[read, self._rows], self._enabled[read, self._rows], self._thrust, cmd.motors_on
        )
