"""A frozen picture of one vehicle at one simulated instant: what telemetry is built from."""

from __future__ import annotations

from typing import NamedTuple

from firmware_sim.autopilot.commander import LandedState
from firmware_sim.autopilot.modes import FlightMode
from flightmath.geodesy import GeoPoint


class VehicleSnapshot(NamedTuple):
    """Immutable like a frozen dataclass, but built in half the time: a vehicle takes one at
    every physics step at which one of its streams is due."""

    sysid: int
    time_us: int
    pos_ned_m: tuple[float, float, float]  # the vehicle's own EKF frame (around `origin`)
    vel_ned_m_s: tuple[float, float, float]
    q_body_to_ned: tuple[float, float, float, float]
    rate_body_rad_s: tuple[float, float, float]
    euler_rad: tuple[float, float, float]  # roll, pitch, yaw
    armed: bool
    mode: FlightMode
    landed_state: LandedState
    prearm_ok: bool
    origin: GeoPoint  # the EKF origin: GPS_GLOBAL_ORIGIN
    origin_set_us: int  # when it was set (GPS_GLOBAL_ORIGIN.time_usec)
    home_ned_m: tuple[float, float, float] | None  # home, own frame (set at boot and on arming)
    thrust: float = 0.0  # the last normalised thrust commanded to the motors
    hover_thrust: float = 0.5
    battery_remaining: float = 1.0  # 0..1 (firmware_sim.autopilot.battery)
    battery_cell_v: float = 4.05
    battery_cells: int = 4
    battery_level: int = 1  # MAV_BATTERY_CHARGE_STATE
    estimator_settled: bool = True  # ESTIMATOR_STATUS: 0x3ff once settled, 0xa4 before
    gps_glitch: bool = False  # the mock's SIM_GPS_GLITCH: ESTIMATOR_STATUS without absolute position

    @property
    def time_boot_ms(self) -> int:
        return self.time_us // 1000
