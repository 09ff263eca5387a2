"""Flat-earth conversion between the fleet's local NED frame and WGS84, around the shared home.

Good to centimetres over the few hundred metres a formation spans (PX4's map_projection uses an
azimuthal equidistant projection; the difference is far below float32 resolution here).
"""

from __future__ import annotations

import math

from firmware_sim.config import HomeConfig

EARTH_RADIUS_M = 6_371_000.0


def ned_to_global(home: HomeConfig, pos_ned_m: tuple[float, float, float]) -> tuple[float, ...]:
    """(lat_deg, lon_deg, alt_amsl_m) of a local NED position."""
    north, east, down = pos_ned_m
    lat = home.lat_deg + math.degrees(north / EARTH_RADIUS_M)
    lon = home.lon_deg + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))))
    return lat, lon, home.alt_m - down


def global_to_ned(home: HomeConfig, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, ...]:
    north = math.radians(lat_deg - home.lat_deg) * EARTH_RADIUS_M
    east = math.radians(lon_deg - home.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))
    return north, east, home.alt_m - alt_m
