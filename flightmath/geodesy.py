"""Geodetic positions and PX4's local frames: one vehicle's LOCAL_POSITION_NED into another's.

PX4 reports LOCAL_POSITION_NED in a frame anchored at its own EKF origin (GPS_GLOBAL_ORIGIN):
north/east are the azimuthal equidistant projection of latitude/longitude around the origin on a
sphere of radius 6 371 000 m (PX4's `MapProjection`), down is the origin's altitude minus the
altitude. Two vehicles' frames are therefore related through latitude/longitude, not by a shift
of metres: combining them with WGS84 tangent planes instead would scale east by 0.3 % at 47°N
(3 cm over a 10 m displacement). The mission's common frame is defined the same way around the
mission site, so a point has one set of coordinates whichever vehicle saw it.

Altitudes are PX4's (AMSL). The projection's formulas are the standard spherical azimuthal
equidistant ones (Snyder, *Map Projections: A Working Manual*, USGS 1987, eqs. 25-2..25-5,
29-1, 29-2); tests/flightmath/test_geodesy.py checks them against pymap3d on the same sphere.
Between two frames, `FrameTransform.between` linearises the exact map at the source origin:
over a field of a kilometre the neglected terms are below a micrometre (tested to 1 mm over
1 km against the exact map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_371_000.0  # PX4's CONSTANTS_RADIUS_OF_EARTH, the sphere of its projection

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class GeoPoint:
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL, as PX4 reports it

    @classmethod
    def from_mavlink(cls, lat_e7: int, lon_e7: int, alt_mm: int) -> GeoPoint:
        """GPS_GLOBAL_ORIGIN / HOME_POSITION fields: degE7 and millimetres."""
        return cls(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3)

    def to_mavlink(self) -> tuple[int, int, int]:
        return round(self.lat_deg * 1e7), round(self.lon_deg * 1e7), round(self.alt_m * 1e3)


class MapProjection:
    """PX4's local NED frame around `ref`: azimuthal equidistant north/east, altitude down."""

    def __init__(self, ref: GeoPoint) -> None:
        self.ref = ref
        self._lat0 = math.radians(ref.lat_deg)
        self._lon0 = math.radians(ref.lon_deg)
        self._sin0, self._cos0 = math.sin(self._lat0), math.cos(self._lat0)

    def project(self, point: GeoPoint) -> Vec3:
        """(north, east, down) of a geodetic point, metres."""
        lat, lon = math.radians(point.lat_deg), math.radians(point.lon_deg)
        sin_lat, cos_lat = math.sin(lat), math.cos(lat)
        d_lon = lon - self._lon0
        cos_c = max(-1.0, min(1.0, self._sin0 * sin_lat + self._cos0 * cos_lat * math.cos(d_lon)))
        c = math.acos(cos_c)  # angular distance from the reference
        k = c / math.sin(c) if c > 0.0 else 1.0
        north = k * (self._cos0 * sin_lat - self._sin0 * cos_lat * math.cos(d_lon)) * EARTH_RADIUS_M
        east = k * cos_lat * math.sin(d_lon) * EARTH_RADIUS_M
        return north, east, self.ref.alt_m - point.alt_m

    def reproject(self, ned_m: Vec3) -> GeoPoint:
        """The geodetic point of local (north, east, down)."""
        north, east, down = ned_m
        x, y = north / EARTH_RADIUS_M, east / EARTH_RADIUS_M
        c = math.hypot(x, y)
        if c == 0.0:
            return GeoPoint(self.ref.lat_deg, self.ref.lon_deg, self.ref.alt_m - down)
        sin_c, cos_c = math.sin(c), math.cos(c)
        lat = math.asin(cos_c * self._sin0 + x * sin_c * self._cos0 / c)
        lon = self._lon0 + math.atan2(y * sin_c, c * self._cos0 * cos_c - x * self._sin0 * sin_c)
        return GeoPoint(math.degrees(lat), math.degrees(lon), self.ref.alt_m - down)


@dataclass(frozen=True)
class FrameTransform:
    """p_dst = A p_src + b between two local NED frames; A is horizontal only (down is altitude
    in both, so it only shifts). Velocities and accelerations map through A alone.

    Plain floats, not numpy: it runs once per position frame per vehicle, where a 3-vector
    numpy call costs more than the arithmetic.
    """

    a_nn: float = 1.0
    a_ne: float = 0.0
    a_en: float = 0.0
    a_ee: float = 1.0
    b_n: float = 0.0
    b_e: float = 0.0
    b_d: float = 0.0

    @classmethod
    def between(cls, src: GeoPoint, dst: GeoPoint, step_m: float = 10.0) -> FrameTransform:
        """From the frame of origin `src` to the frame of origin `dst`, exact at src's origin
        and linear around it (central differences of the exact map over `step_m`)."""
        to_geo, to_dst = MapProjection(src), MapProjection(dst)

        def exact(n: float, e: float) -> Vec3:
            return to_dst.project(to_geo.reproject((n, e, 0.0)))

        b = exact(0.0, 0.0)
        pn, mn = exact(step_m, 0.0), exact(-step_m, 0.0)
        pe, me = exact(0.0, step_m), exact(0.0, -step_m)
        h2 = 2.0 * step_m
        return cls(
            a_nn=(pn[0] - mn[0]) / h2, a_ne=(pe[0] - me[0]) / h2,
            a_en=(pn[1] - mn[1]) / h2, a_ee=(pe[1] - me[1]) / h2,
            b_n=b[0], b_e=b[1], b_d=b[2],
        )  # fmt: skip

    def position(self, p: Vec3) -> Vec3:
        n, e, d = p
        return (
            self.a_nn * n + self.a_ne * e + self.b_n,
            self.a_en * n + self.a_ee * e + self.b_e,
            d + self.b_d,
        )

    def vector(self, v: Vec3) -> Vec3:
        n, e, d = v
        return (self.a_nn * n + self.a_ne * e, self.a_en * n + self.a_ee * e, d)

    def inverse(self) -> FrameTransform:
        det = self.a_nn * self.a_ee - self.a_ne * self.a_en
        i_nn, i_ne = self.a_ee / det, -self.a_ne / det
        i_en, i_ee = -self.a_en / det, self.a_nn / det
        return FrameTransform(
            i_nn, i_ne, i_en, i_ee,
            -(i_nn * self.b_n + i_ne * self.b_e), -(i_en * self.b_n + i_ee * self.b_e), -self.b_d,
        )  # fmt: skip

    @property
    def rotation_rad(self) -> float:
        """The angle between the two frames' north axes (meridian convergence), dst from src."""
        return math.atan2(self.a_en, self.a_nn)
