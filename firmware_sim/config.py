"""Typed, frozen configuration of a simulated fleet.

Everything deeper than this module and `config_toml` reads these dataclasses, never raw dicts.
Frames: every position here is NED in the fleet's world frame, a PX4-style local frame around the
site (`HomeConfig`); ground is at down = 0. What a vehicle reports is in its own EKF frame
(`firmware_sim.geo.VehicleFrame`), as on PX4.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

# Re-exported, so that every config type is importable from here; they live in their own module.
from firmware_sim.impairment_config import ImpairmentConfig, LinkImpairment  # noqa: F401

AttitudeModel = Literal["px4", "first_order"]
ClockMode = Literal["realtime", "lockstep"]
# "compiled": the rigid-body step as one numba loop (firmware_sim/physics/compiled.py);
# "numpy": the vectorised reference it is held to
PhysicsBackend = Literal["numpy", "compiled"]
PHYSICS_BACKENDS: tuple[PhysicsBackend, ...] = ("numpy", "compiled")


@dataclass(frozen=True)
class VehicleConfig:
    """One vehicle's physical properties and spawn point; defaults are the paper's quadrotor."""

    spawn_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    spawn_yaw_rad: float = 0.0
    mass_kg: float = 0.468
    drag_n_s_m: float = 0.1
    hover_thrust: float = 0.5
    attitude_model: AttitudeModel = "px4"
    attitude_tau_s: float = 0.08
    paper_disturbance: bool = False
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    prearm_ok: bool = True
    prearm_delay_s: float = 4.3  # PX4 SIH: 4-6 s after boot, 3.3-5.3 s after its first HEARTBEAT
    # Measured on PX4 SIH (docs/px4-conformance.md): attitude commands act this late, thrust
    # follows its command with this first-order lag (SIH_T_TAU). 0 and 0: the ideal airframe.
    att_delay_s: float = 0.065
    motor_tau_s: float = 0.05
    # PX4 SIH's reported velocity is off by 0.1-0.4 m/s rms, slowly (autopilot/estimator_errors).
    velocity_error_m_s: float = 0.2
    # ...and its vehicles hold an attitude a little off the one asked: 0.2-0.5 m/s² of trim error.
    tilt_error_deg: float = 1.75
    impairment: ImpairmentConfig = field(default_factory=ImpairmentConfig)  # what it sends
    uplink_impairment: ImpairmentConfig = field(default_factory=ImpairmentConfig)  # what it receives
    # Parameter overrides applied at boot, as if stored in the autopilot's flash.
    params: tuple[tuple[str, float], ...] = ()
    # Where its EKF origin (GPS_GLOBAL_ORIGIN) lies from its spawn point, world NED; None: the
    # fleet's seeded GPS noise (`FleetConfig.origin_noise_m`). Its home starts at the spawn point.
    origin_offset_ned_m: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class HomeConfig:
    """The site: origin of the fleet's world frame (PX4 SIH's SIH_LOC_LAT0/LON0/H0 defaults)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 489.4


@dataclass(frozen=True)
class NetworkConfig:
    """UDP endpoints, PX4 SITL style: vehicle i uses the base ports plus i."""

    host: str = "127.0.0.1"
    bind_host: str = "127.0.0.1"
    api_remote_base_port: int = 14540
    api_local_base_port: int = 14580
    gcs_enabled: bool = True
    gcs_remote_port: int = 14550
    gcs_local_base_port: int = 18570


@dataclass(frozen=True)
class ClockConfig:
    mode: ClockMode = "realtime"
    speed: float = 1.0
    physics_step_us: int = 2500
    lockstep_period_ms: int = 20
    lockstep_timeout_ms: int = 500
    # Lockstep: simulate nothing until every vehicle's client has answered a request at t = 0,
    # instead of pacing until one joins, so a run does not depend on how fast its client starts.
    lockstep_hold_at_start: bool = False


@dataclass(frozen=True)
class FleetConfig:
    vehicles: tuple[VehicleConfig, ...] = (VehicleConfig(),)
    home: HomeConfig = field(default_factory=HomeConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    clock: ClockConfig = field(default_factory=ClockConfig)
    seed: int = 0
    # Standard deviation of each vehicle's EKF origin from its spawn point, (horizontal per
    # axis, vertical), metres: PX4 SIH's boot-time GPS sets its origins up to ~2 m apart.
    origin_noise_m: tuple[float, float] = (0.5, 0.3)
    # MAVLink 2 signing on every link of every vehicle (mavframe.signing): the 32-byte secret;
    # None: no signing, as PX4 out of the box
    signing_key: bytes | None = field(default=None, repr=False)
    physics: PhysicsBackend = "compiled"

    def __post_init__(self) -> None:
        if not self.vehicles:
            raise ValueError("a fleet needs at least one vehicle")
        if self.physics not in PHYSICS_BACKENDS:
            raise ValueError(f"physics must be one of {', '.join(PHYSICS_BACKENDS)}, not {self.physics!r}")
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError("a signing key is 32 bytes")
        period_us = self.clock.lockstep_period_ms * 1000
        if period_us % self.clock.physics_step_us:
            raise ValueError("lockstep_period_ms must be a whole number of physics steps")
        if self.clock.physics_step_us > 4000:
            raise ValueError("physics_step_us above 4000 makes the attitude loop unstable")
        if self.clock.speed <= 0:
            raise ValueError("speed must be positive")
        if min(self.origin_noise_m) < 0:
            raise ValueError("origin_noise_m must not be negative")


def default_spawn_ned_m(index: int) -> tuple[float, float, float]:
    """Vehicles not given a spawn point stand 2 m apart along east, on the ground."""
    return (0.0, 2.0 * index, 0.0)


def fleet_of(n_vehicles: int, **kwargs: object) -> FleetConfig:
    """Convenience: n default vehicles at the default spawn points."""
    vehicles = tuple(VehicleConfig(spawn_ned_m=default_spawn_ned_m(i)) for i in range(n_vehicles))
    return FleetConfig(vehicles=vehicles, **kwargs)  # type: ignore[arg-type]
