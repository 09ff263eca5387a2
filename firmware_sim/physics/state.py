"""Fleet state and actuator commands as arrays, and the Physics protocol.

Rows are vehicles. Positions are NED in the fleet's common local frame (ground at down = 0);
attitudes are (w, x, y, z) body FRD -> NED quaternions as in flightmath.quaternion.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
BOOL = NDArray[np.bool_]


@dataclass
class FleetState:
    """Ground truth, mutated in place by the physics backend."""

    pos_ned_m: F64  # (n, 3)
    vel_ned_m_s: F64  # (n, 3)
    q_body_to_ned: F64  # (n, 4)
    rate_body_rad_s: F64  # (n, 3)
    thrust_n: F64  # (n,) thrust actually produced
    on_ground: BOOL  # (n,) resting on the ground this step

    @classmethod
    def at_rest(cls, pos_ned_m: F64, yaw_rad: F64) -> FleetState:
        n = len(pos_ned_m)
        half = np.asarray(yaw_rad, np.float64) / 2
        q = np.zeros((n, 4))
        q[:, 0], q[:, 3] = np.cos(half), np.sin(half)
        pos = np.array(pos_ned_m, dtype=np.float64)
        pos[:, 2] = np.minimum(pos[:, 2], 0.0)
        return cls(pos, np.zeros((n, 3)), q, np.zeros((n, 3)), np.zeros(n), pos[:, 2] >= 0.0)


@dataclass
class ActuatorCommands:
    """What the autopilot asks of the airframe, per vehicle."""

    q_sp: F64  # (n, 4) attitude setpoint, body -> NED
    rate_ff_body_rad_s: F64  # (n, 3) body-rate feed-forward (or the whole setpoint)
    attitude_enabled: BOOL  # (n,) False: track rate_ff only (attitude ignored)
    thrust_sp: F64  # (n,) normalised 0..1
    motors_on: BOOL  # (n,)

    @classmethod
    def idle(cls, n: int) -> ActuatorCommands:
        q = np.zeros((n, 4))
        q[:, 0] = 1.0
        return cls(q, np.zeros((n, 3)), np.ones(n, bool), np.zeros(n), np.zeros(n, bool))


@dataclass
class PhysicalParams:
    """Per-vehicle physical constants; the autopilot's PARAM_SET may change them live."""

    mass_kg: F64
    drag_n_s_m: F64
    hover_thrust: F64  # normalised thrust that balances gravity; thrust 1 = m g / hover
    attitude_tau_s: F64  # first-order model only
    att_p: F64  # (n, 3) attitude P gains, 1/s (MC_ROLL_P, MC_PITCH_P, MC_YAW_P)
    max_rate_rad_s: F64  # (n, 3)
    wind_ned_m_s: F64  # (n, 3)
    paper_disturbance: BOOL  # (n,)


class Physics(Protocol):
    """One fixed step of every vehicle; deterministic given the same inputs."""

    state: FleetState
    params: PhysicalParams

    def step(self, commands: ActuatorCommands, t_s: float, dt_s: float) -> None: ...
