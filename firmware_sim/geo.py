"""The fleet's world frame and each vehicle's own EKF frame, both as PX4 defines local frames.

The world (physics, `Fleet.truth`) is a PX4-style local NED frame around the fleet's site
(`HomeConfig`). Each vehicle reports LOCAL_POSITION_NED in its own frame around its EKF origin
(`VehicleFrame`), as every PX4 does: the origin is where its GPS put it at boot, near but not
at its spawn point. Both use `flightmath.geodesy`, which the ground station uses to undo it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_sim.config import FleetConfig, HomeConfig
from flightmath.geodesy import FrameTransform, GeoPoint, MapProjection

Vec3 = tuple[float, float, float]
ORIGIN_STREAM = 2  # the third seeded stream of a vehicle (after its two links' impairments)


def site_of(home: HomeConfig) -> GeoPoint:
    return GeoPoint(home.lat_deg, home.lon_deg, home.alt_m)


def ned_to_global(home: HomeConfig, pos_ned_m: Vec3) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_amsl_m) of a world-frame position."""
    p = MapProjection(site_of(home)).reproject(pos_ned_m)
    return p.lat_deg, p.lon_deg, p.alt_m


def global_to_ned(home: HomeConfig, lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    return MapProjection(site_of(home)).project(GeoPoint(lat_deg, lon_deg, alt_m))


def origin_offset_ned_m(fleet: FleetConfig, index: int) -> Vec3:
    """Where vehicle `index`'s EKF origin sits relative to its spawn point: configured, or
    seeded GPS noise (PX4 SIH: up to ~2 m horizontally, ~1.2 m vertically across instances)."""
    configured = fleet.vehicles[index].origin_offset_ned_m
    if configured is not None:
        return configured
    sigma_h, sigma_v = fleet.origin_noise_m
    rng = np.random.default_rng((fleet.seed, index, ORIGIN_STREAM))
    n, e, d = rng.normal(0.0, 1.0, 3) * (sigma_h, sigma_h, sigma_v)
    return float(n), float(e), float(d)


@dataclass(frozen=True)
class VehicleFrame:
    """One vehicle's EKF frame: its geodetic origin and the maps world <-> local."""

    origin: GeoPoint
    to_local: FrameTransform
    to_world: FrameTransform
    set_at_us: int  # GPS_GLOBAL_ORIGIN.time_usec: when the origin was (re)set

    @classmethod
    def at(cls, home: HomeConfig, origin_world_ned_m: Vec3, now_us: int) -> VehicleFrame:
        """The origin a GPS fix puts there: on the receiver's 1e-7 degree / mm grid, so
        GPS_GLOBAL_ORIGIN (the same units) states it exactly."""
        exact = MapProjection(site_of(home)).reproject(origin_world_ned_m)
        return cls.of_origin(home, GeoPoint.from_mavlink(*exact.to_mavlink()), now_us)

    @classmethod
    def of_origin(cls, home: HomeConfig, origin: GeoPoint, now_us: int) -> VehicleFrame:
        to_local = FrameTransform.between(site_of(home), origin)
        return cls(origin, to_local, to_local.inverse(), now_us)

    def setpoint_to_world(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> tuple[Vec3, Vec3]:
        """A local position/velocity setpoint in the world frame; an axis left NaN (not
        controlled) stays NaN. A partial horizontal vector is not rotated: the frames'
        rotation (~1e-5 rad over a field) cannot be applied to half a vector."""
        t = self.to_world
        n, e, d = pos_ned_m
        pos = (n + t.b_n, e + t.b_e, d + t.b_d) if math.isnan(n) or math.isnan(e) else t.position(pos_ned_m)
        vn, ve, _ = vel_ned_m_s
        vel = vel_ned_m_s if math.isnan(vn) or math.isnan(ve) else t.vector(vel_ned_m_s)
        return pos, vel
