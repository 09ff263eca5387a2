import math

import pymap3d
from hypothesis import given, settings
from hypothesis import strategies as st

from flightmath.geodesy import EARTH_RADIUS_M, FrameTransform, GeoPoint, MapProjection

SPHERE = pymap3d.Ellipsoid(EARTH_RADIUS_M, EARTH_RADIUS_M, name="PX4 sphere")
ZURICH = GeoPoint(47.397742, 8.545594, 488.0)
within_1km = st.tuples(st.floats(-1000, 1000), st.floats(-1000, 1000), st.floats(-100, 100))
latitudes = st.floats(-70, 70)


@given(latitudes, st.floats(-179, 179), within_1km)
def test_projection_matches_pymap3d_on_the_same_sphere_to_1mm_over_1km(lat0, lon0, ned):
    proj = MapProjection(GeoPoint(lat0, lon0, 0.0))
    point = proj.reproject(ned)
    # pymap3d's NED is the tangent plane: on the sphere's surface it differs horizontally from
    # the azimuthal equidistant projection by d^3 / (6 R^2), 4 um at 1 km; its down also holds
    # the curvature, which PX4's altitude-based down does not. PX4's north/east do not depend
    # on altitude, so the comparison is on the surface.
    n, e, _ = pymap3d.geodetic2ned(point.lat_deg, point.lon_deg, 0.0, lat0, lon0, 0.0, ell=SPHERE)
    assert math.hypot(n - ned[0], e - ned[1]) < 1e-3
    assert point.alt_m == -ned[2]


@given(latitudes, st.floats(-179, 179), within_1km)
def test_projected_distance_is_the_great_circle_distance(lat0, lon0, ned):
    ref = GeoPoint(lat0, lon0, 0.0)
    point = MapProjection(ref).reproject(ned)
    # haversine on PX4's sphere: the azimuthal equidistant projection keeps distances from the centre
    p1, p2 = math.radians(lat0), math.radians(point.lat_deg)
    dl = math.radians(point.lon_deg - lon0)
    h = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    assert abs(2 * EARTH_RADIUS_M * math.asin(math.sqrt(h)) - math.hypot(ned[0], ned[1])) < 1e-6


@given(latitudes, st.floats(-179, 179), within_1km)
def test_reproject_inverts_project(lat0, lon0, ned):
    proj = MapProjection(GeoPoint(lat0, lon0, 400.0))
    back = proj.project(proj.reproject(ned))
    assert all(abs(a - b) < 1e-6 for a, b in zip(back, ned, strict=True))


@settings(max_examples=200)
@given(latitudes, st.floats(-179, 179), within_1km, within_1km)
def test_linear_transform_matches_the_exact_map_to_1mm_over_1km(lat0, lon0, origin_offset, ned):
    src = GeoPoint(lat0, lon0, 300.0)
    dst = MapProjection(src).reproject(origin_offset)  # another vehicle's origin within 1 km
    exact = MapProjection(dst).project(MapProjection(src).reproject(ned))
    linear = FrameTransform.between(src, dst).position(ned)
    assert all(abs(a - b) < 1e-3 for a, b in zip(exact, linear, strict=True))


def test_a_second_origin_1km_east_sees_the_first_1km_west_and_turned_by_meridian_convergence():
    east = MapProjection(ZURICH).reproject((0.0, 1000.0, 2.0))
    t = FrameTransform.between(ZURICH, east)
    n, e, d = t.position((0.0, 0.0, 0.0))
    assert abs(math.hypot(n, e) - 1000.0) < 1e-3 and abs(d + 2.0) < 1e-9
    # convergence of meridians, delta_lon sin(lat): the way back west is turned by it
    d_lon = math.radians(east.lon_deg - ZURICH.lon_deg)
    convergence = d_lon * math.sin(math.radians(ZURICH.lat_deg))
    assert abs(t.rotation_rad - convergence) < 1e-6
    assert abs(n - 1000.0 * math.sin(convergence)) < 1e-3


@given(within_1km, within_1km)
def test_inverse_undoes_the_transform(origin_offset, ned):
    dst = MapProjection(ZURICH).reproject(origin_offset)
    t = FrameTransform.between(ZURICH, dst)
    back = t.inverse().position(t.position(ned))
    assert all(abs(a - b) < 1e-9 for a, b in zip(back, ned, strict=True))


def test_velocities_rotate_with_the_positions():
    dst = MapProjection(ZURICH).reproject((300.0, -800.0, 0.0))
    t = FrameTransform.between(ZURICH, dst)
    p0, p1 = t.position((1.0, 2.0, 3.0)), t.position((1.5, 1.0, 2.0))
    v = t.vector((0.5, -1.0, -1.0))
    assert all(abs((b - a) - dv) < 1e-9 for a, b, dv in zip(p0, p1, v, strict=True))


def test_mavlink_units_round_trip():
    p = GeoPoint.from_mavlink(473977459, 85455930, 489056)
    assert p.to_mavlink() == (473977459, 85455930, 489056)
    assert abs(p.alt_m - 489.056) < 1e-9
