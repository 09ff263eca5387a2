"""The motion-capture relay made of SIH's truth answers each truth sample with the vision
estimate PX4's EKF fuses: the sample's position in the mocap frame, its attitude as ZYX angles."""

from __future__ import annotations

import asyncio
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink

from flightmath import quaternion
from flightmath.geodesy import GeoPoint, MapProjection
from gcs.autopilot.sih_truth import SihTruthLinks
from gcs.flight.free_ports import free_port_run

SITE = GeoPoint(47.397742, 8.545594, 488.0)


def _truth(ned_m: tuple[float, float, float], euler_rad: tuple[float, float, float]) -> bytes:
    lat, lon, alt = MapProjection(SITE).reproject(ned_m).to_mavlink()
    q = quaternion.from_euler(*euler_rad).tolist()
    msg = mavlink.MAVLink_hil_state_quaternion_message(0, q, 0, 0, 0, lat, lon, alt, 0, 0, 0, 0, 0, 0, 0, 0)
    return bytes(msg.pack(mavlink.MAVLink(None, srcSystem=3, srcComponent=1)))


@pytest.mark.timeout(20)
def test_each_truth_sample_is_answered_with_its_vision_position_estimate():
    async def run() -> list[object]:
        port = free_port_run(1)
        links = await SihTruthLinks([port], mocap_site=SITE).open()
        vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        vehicle.bind(("127.0.0.1", 0))
        vehicle.settimeout(2.0)
        try:
            vehicle.sendto(_truth((1.5, -2.0, -5.0), (0.1, -0.2, 0.5)), ("127.0.0.1", port))
            data = await asyncio.to_thread(vehicle.recv, 512)
            return mavlink.MAVLink(None).parse_buffer(data) or []
        finally:
            vehicle.close()
            links.close()

    (answer,) = asyncio.run(run())
    assert answer.get_type() == "VISION_POSITION_ESTIMATE"  # type: ignore[attr-defined]
    assert (answer.get_srcSystem(), answer.get_srcComponent()) == (200, 197)  # type: ignore[attr-defined]
    got = (answer.x, answer.y, answer.z, answer.roll, answer.pitch, answer.yaw)  # type: ignore[attr-defined]
    assert got == pytest.approx((1.5, -2.0, -5.0, 0.1, -0.2, 0.5), abs=0.01)
