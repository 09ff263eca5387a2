"""A PX4-faithful mock autopilot fleet speaking MAVLink 2 over UDP (see docs/firmware_sim.md)."""

from firmware_sim.config import (
    ClockConfig,
    FleetConfig,
    HomeConfig,
    ImpairmentConfig,
    LinkImpairment,
    NetworkConfig,
    VehicleConfig,
    fleet_of,
)
from firmware_sim.fleet import Fleet, VehicleTruth

__all__ = [
    "ClockConfig",
    "Fleet",
    "FleetConfig",
    "HomeConfig",
    "ImpairmentConfig",
    "LinkImpairment",
    "NetworkConfig",
    "VehicleConfig",
    "VehicleTruth",
    "fleet_of",
]
