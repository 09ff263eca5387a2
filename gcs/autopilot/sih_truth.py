"""PX4 SIH's ground truth, and a motion-capture system made of it.

Each PX4 SIH instance can stream HIL_STATE_QUATERNION from its simulated airframe (not its
estimator) on a MAVLink link of its own (`px4_sih.mavlink_script(truth=...)`). `SihTruthLinks`
listens there and keeps each instance's latest true position, for measuring
(`gcs.flight.truth_watch`).

With `mocap_site` it is also the field's motion-capture system, as an indoor formation flies
(the ground truth stands in for the cameras): it answers every truth sample with an
external-vision ODOMETRY (position, attitude and velocity in the mocap frame, north-east-down
around `mocap_site`) on the same link, and sets each vehicle's EKF origin to `mocap_site`
(SET_GPS_GLOBAL_ORIGIN, once a second until the link's GPS_GLOBAL_ORIGIN stream reports it).
The origin goes once the EKF fuses the samples (its LOCAL_POSITION_NED, streamed on the same
link, within `FUSED_WITHIN_M` of the last sample for `FUSED_FOR_S`): an origin taken before that
left the EKF at 0 m AMSL, its local z 489 m below the site (measured, 2026-12-16). The
instances are started with EKF2 on external vision and without GPS (`MOCAP_PARAMS`), so every
vehicle's estimate and local frame is the one mocap frame, as on a real mocap field. The sample
goes out unstamped: PX4 stamps it on arrival (its timesync on this link is not converged), ~1 ms
after the truth was taken.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import Any

from flightmath.geodesy import GeoPoint, MapProjection
from gcs.mavlink.codec import Decoder, Encoder

log = logging.getLogger(__name__)

# EKF2 on external vision only: horizontal and vertical position, velocity and yaw from it
# (EKF2_EV_CTRL bits 0-3), height from it (EKF2_HGT_REF 3), neither GPS (EKF2_GPS_CTRL 0) nor the
# barometer (EKF2_BARO_CTRL 0) nor SIH's range finder (EKF2_RNG_CTRL 0), as a mocap field flies.
# Velocity too: fed position alone, the EKF's velocity was noisy enough to shake the cluster
# leaders' finite-time law (docs/safety.md). Heading from vision alone, the magnetometer off
# (EKF2_MAG_TYPE 5), as mocap set-ups of PX4 run: with it on, one instance in ~90 failed "heading
# estimate not stable" until the gate gave up (2026-12-17/18); that this cures it is not shown.
MOCAP_PARAMS = {
    "EKF2_GPS_CTRL": 0, "EKF2_BARO_CTRL": 0, "EKF2_RNG_CTRL": 0, "EKF2_EV_CTRL": 15, "EKF2_HGT_REF": 3,
    "EKF2_MAG_TYPE": 5,
}  # fmt: skip
_ORIGIN_EVERY_S = 1.0
FUSED_WITHIN_M = 0.05
FUSED_FOR_S = 1.0
_MOCAP_SYSID, _MOCAP_COMPID = 200, 197  # MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY


class _TruthLink(asyncio.DatagramProtocol):
    def __init__(self, mocap: MapProjection | None) -> None:
        self.decoder = Decoder()
        self.mocap = mocap
        self.encoder = Encoder(_MOCAP_SYSID, _MOCAP_COMPID)
        self.transport: asyncio.DatagramTransport | None = None
        self.latest: GeoPoint | None = None
        self.frames = 0
        self.origin_known = False  # the vehicle reported the mocap origin as its EKF origin
        self._origin_sent_s = -_ORIGIN_EVERY_S
        self._sent_ned: tuple[float, float, float] | None = None  # the last sample sent
        self._fused_since_s: float | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: Any) -> None:
        for frame in self.decoder.decode(data):  # a corrupt datagram is dropped: the next will do
            m = frame.msg
            if frame.msg_type == "HIL_STATE_QUATERNION":
                self.latest = GeoPoint.from_mavlink(m.lat, m.lon, m.alt)
                self.frames += 1
                if self.mocap is not None:
                    self._mocap_sample(m, frame.sysid, addr)
            elif frame.msg_type == "LOCAL_POSITION_NED" and self.mocap is not None:
                self._watch_fusion((m.x, m.y, m.z))
            elif frame.msg_type == "GPS_GLOBAL_ORIGIN" and self.mocap is not None:
                self.origin_known = (m.latitude, m.longitude, m.altitude) == self.mocap.ref.to_mavlink()

    def _watch_fusion(self, local_ned_m: tuple[float, float, float]) -> None:
        sent = self._sent_ned
        off = None if sent is None else max(abs(a - b) for a, b in zip(local_ned_m, sent, strict=True))
        close = off is not None and off < FUSED_WITHIN_M
        if not close:
            self._fused_since_s = None
        elif self._fused_since_s is None:
            self._fused_since_s = time.monotonic()

    @property
    def fused(self) -> bool:
        """The EKF has followed the samples for `FUSED_FOR_S`."""
        return self._fused_since_s is not None and time.monotonic() - self._fused_since_s >= FUSED_FOR_S

    def _mocap_sample(self, m: Any, sysid: int, addr: Any) -> None:
        assert self.mocap is not None and self.transport is not None and self.latest is not None
        now = time.monotonic()
        due = self.fused and now - self._origin_sent_s >= _ORIGIN_EVERY_S
        if due and not self.origin_known:
            origin = self.encoder.set_gps_global_origin(sysid, *self.mocap.ref.to_mavlink())
            self.transport.sendto(origin, addr)
            self._origin_sent_s = now
        north, east, down = self.mocap.project(self.latest)
        self._sent_ned = (north, east, down)
        vel_ned_m_s = (m.vx / 100.0, m.vy / 100.0, m.vz / 100.0)  # HIL_STATE_QUATERNION: cm/s
        sample = self.encoder.vision_odometry(0, self._sent_ned, m.attitude_quaternion, vel_ned_m_s)
        self.transport.sendto(sample, addr)


class SihTruthLinks:
    """One truth link per instance (our ports, in plan order)."""

    def __init__(self, ports: list[int], mocap_site: GeoPoint | None = None) -> None:
        self.ports = ports
        self.mocap = None if mocap_site is None else MapProjection(mocap_site)
        self.links: list[_TruthLink] = []
        self._transports: list[asyncio.BaseTransport] = []

    async def open(self) -> SihTruthLinks:
        loop = asyncio.get_running_loop()
        for port in self.ports:
            transport, link = await loop.create_datagram_endpoint(
                lambda: _TruthLink(self.mocap), local_addr=("127.0.0.1", port)
            )
            self._transports.append(transport)
            self.links.append(link)
        return self

    def close(self) -> None:
        for t in self._transports:
            t.close()
        self._transports.clear()

    def latest(self, index: int) -> GeoPoint | None:
        """Instance `index`'s last true position; None before its first sample."""
        return self.links[index].latest if index < len(self.links) else None

    @property
    def heard(self) -> bool:
        return any(link.frames for link in self.links)
