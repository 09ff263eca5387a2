"""The truth watch measures the closest pair on the simulator's HIL_STATE_QUATERNION, not on the
estimates, and how far each estimate was off it."""

from __future__ import annotations

import asyncio
import socket
from dataclasses import dataclass

import pytest
from pymavlink.dialects.v20 import common as mavlink

from flightmath.geodesy import GeoPoint, MapProjection
from gcs.autopilot.sih_truth import SihTruthLinks
from gcs.flight.free_ports import free_port_run
from gcs.flight.truth_watch import TruthWatch
from gcs.mavlink import ids
from gcs.vehicle.config import Phase
from gcs.vehicle.frames import SiteReference
from gcs.vehicle.telemetry import VehicleTelemetry

SITE = GeoPoint(47.397742, 8.545594, 488.0)


@dataclass
class _Vehicle:
    phase: Phase
    telemetry: VehicleTelemetry


def _hil_state(ned_m: tuple[float, float, float]) -> bytes:
    lat, lon, alt = MapProjection(SITE).reproject(ned_m).to_mavlink()
    msg = mavlink.MAVLink_hil_state_quaternion_message(
        0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, lat, lon, alt, 0, 0, 0, 0, 0, 0, 0, 0
    )
    return msg.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))


def _flying(estimate_ned_m: tuple[float, float, float]) -> _Vehicle:
    tel = VehicleTelemetry(pos_ned_m=estimate_ned_m, landed_state=ids.MAV_LANDED_STATE_IN_AIR)
    return _Vehicle(Phase.MISSION, tel)


async def _watch(base: int) -> tuple[SihTruthLinks, TruthWatch]:
    links = await SihTruthLinks([base, base + 1]).open()
    return links, TruthWatch(["a", "b"], links, SiteReference(site=SITE))


@pytest.mark.timeout(20)
def test_the_closest_pair_is_the_truths_and_each_estimates_error_is_reported():
    async def run() -> dict[str, object] | None:
        base = free_port_run(2)
        links, watch = await _watch(base)
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            # the estimates say 1 m apart; in truth they are 0.2 m apart, b's estimate 0.8 m high
            sender.sendto(_hil_state((0.0, 0.0, -5.0)), ("127.0.0.1", base))
            sender.sendto(_hil_state((0.0, 0.0, -5.2)), ("127.0.0.1", base + 1))
            await asyncio.sleep(0.2)
            vehicles = {"a": _flying((0.0, 0.0, -5.0)), "b": _flying((0.0, 0.0, -6.0))}
            watch.check(1.0, vehicles)  # type: ignore[arg-type]
            return watch.summary()
        finally:
            sender.close()
            links.close()

    summary = asyncio.run(run())
    assert summary is not None
    assert summary["pair"] == ["a", "b"]
    assert summary["distance_m"] == pytest.approx(0.2, abs=0.01)
    errors = summary["estimate_error"]
    assert errors["a"]["down_mean_m"] == pytest.approx(0.0, abs=0.01)  # type: ignore[index]
    assert errors["b"]["down_mean_m"] == pytest.approx(-0.8, abs=0.01)  # type: ignore[index]


@pytest.mark.timeout(20)
def test_without_any_truth_there_is_no_closest_pair():
    async def run() -> dict[str, object] | None:
        base = free_port_run(2)
        links, watch = await _watch(base)
        try:
            watch.check(1.0, {"a": _flying((0.0, 0.0, -5.0)), "b": _flying((0.0, 0.0, -6.0))})  # type: ignore[dict-item]
            return watch.summary()
        finally:
            links.close()

    assert asyncio.run(run()) is None
