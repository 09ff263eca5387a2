"""The motion-capture relay made of SIH's truth answers each truth sample with the vision
odometry PX4's EKF fuses: the sample's position in the mocap frame, its attitude and its velocity
(north-east-down, m/s)."""

from __future__ import annotations

import asyncio
import socket
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from flightmath import quaternion
from flightmath.geodesy import GeoPoint, MapProjection
from gcs.autopilot.sih_truth import SihTruthLinks
from gcs.flight.free_ports import free_port_run

SITE = GeoPoint(47.397742, 8.545594, 488.0)
Q = quaternion.from_euler(0.1, -0.2, 0.5).tolist()


def _truth(ned_m: tuple[float, float, float], q: list[float], vel_cm_s: tuple[int, int, int]) -> bytes:
    lat, lon, alt = MapProjection(SITE).reproject(ned_m).to_mavlink()
    msg = mavlink.MAVLink_hil_state_quaternion_message(0, q, 0, 0, 0, lat, lon, alt, *vel_cm_s, 0, 0, 0, 0, 0)
    return bytes(msg.pack(mavlink.MAVLink(None, srcSystem=3, srcComponent=1)))


@pytest.mark.timeout(20)
def test_each_truth_sample_is_answered_with_its_vision_odometry():
    async def run() -> list[object]:
        port = free_port_run(1)
        links = await SihTruthLinks([port], mocap_site=SITE).open()
        vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        vehicle.bind(("127.0.0.1", 0))
        vehicle.settimeout(2.0)
        try:
            vehicle.sendto(_truth((1.5, -2.0, -5.0), Q, (120, -35, 7)), ("127.0.0.1", port))
            data = await asyncio.to_thread(vehicle.recv, 512)
            return mavlink.MAVLink(None).parse_buffer(data) or []
        finally:
            vehicle.close()
            links.close()

    (answer,) = asyncio.run(run())
    a: Any = answer
    assert a.get_type() == "ODOMETRY" and (a.get_srcSystem(), a.get_srcComponent()) == (200, 197)
    assert (a.frame_id, a.child_frame_id) == (mavlink.MAV_FRAME_LOCAL_NED,) * 2  # velocity in NED too
    assert a.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_VISION  # what PX4 hands to EKF2
    assert (a.x, a.y, a.z) == pytest.approx((1.5, -2.0, -5.0), abs=0.01)
    assert a.q == pytest.approx(Q, abs=1e-6)
    assert (a.vx, a.vy, a.vz) == pytest.approx((1.2, -0.35, 0.07), abs=1e-6)
