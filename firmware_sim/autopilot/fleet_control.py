"""Turns every vehicle's ControlRequest into one set of actuator arrays (vectorised)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from firmware_sim.autopilot import position_control
from firmware_sim.autopilot.requests import ControlKind, ControlRequest
from firmware_sim.physics.state import ActuatorCommands, FleetState

F64 = NDArray[np.float64]


@dataclass
class ControllerGains:
    """Per-vehicle controller parameters, refreshed from the parameter stores."""

    hover_thrust: F64  # MPC_THR_HOVER
    xy_cruise_m_s: F64
    tilt_max_rad: F64


class FleetController:
    def __init__(self, n: int):
        self.integrator = np.zeros((n, 3))
        # PX4 filters its velocity's derivative every estimator update, in every mode
        self.last_vel = np.zeros((n, 3))
        self.vel_derivative = np.zeros((n, 3))
        self.commands = ActuatorCommands.idle(n)

    def update(
        self,
        requests: list[ControlRequest],
        state: FleetState,
        gains: ControllerGains,
        dt_s: float,
    ) -> ActuatorCommands:
        n = len(requests)
        self.vel_derivative = position_control.velocity_derivative(
            state.vel_ned_m_s, self.last_vel, self.vel_derivative, dt_s
        )
        self.last_vel = state.vel_ned_m_s.copy()
        kinds = [r.kind for r in requests]
        cmd = ActuatorCommands.idle(n)
        cmd.q_sp[:] = state.q_body_to_ned
        cmd.motors_on[:] = [k != ControlKind.MOTORS_OFF for k in kinds]
        pos_rows = np.array([k == ControlKind.POSITION for k in kinds])
        if pos_rows.any():
            self._position_rows(requests, state, gains, dt_s, pos_rows, cmd)
        self.integrator[~pos_rows] = 0.0
        for i, request in enumerate(requests):
            sp = request.attitude
            if request.kind != ControlKind.ATTITUDE or sp is None:
                continue
            cmd.attitude_enabled[i] = sp.q_ned_to_body is not None
            if sp.q_ned_to_body is not None:
                cmd.q_sp[i] = sp.q_ned_to_body
            cmd.rate_ff_body_rad_s[i] = sp.rates_body_rad_s
            cmd.thrust_sp[i] = sp.thrust or 0.0
        self.commands = cmd
        return cmd

    def _position_rows(
        self,
        requests: list[ControlRequest],
        state: FleetState,
        gains: ControllerGains,
        dt_s: float,
        rows: NDArray[np.bool_],
        cmd: ActuatorCommands,
    ) -> None:
        picked = [r for r, on in zip(requests, rows, strict=True) if on]
        targets = position_control.PositionTargets(
            np.array([r.pos_ned_m for r in picked]),
            np.array([r.vel_ned_m_s for r in picked]),
            np.array([r.yaw_rad for r in picked]),
        )
        limits = position_control.VelocityLimits(
            gains.xy_cruise_m_s[rows],
            np.array([r.up_limit_m_s for r in picked]),
            np.array([r.down_limit_m_s for r in picked]),
            gains.tilt_max_rad[rows],
        )
        q, thrust, integ = position_control.control(
            state.pos_ned_m[rows],
            state.vel_ned_m_s[rows],
            self.vel_derivative[rows],
            targets,
            limits,
            self.integrator[rows],
            gains.hover_thrust[rows],
            dt_s,
        )
        cmd.q_sp[rows], cmd.thrust_sp[rows], self.integrator[rows] = q, thrust, integ
