"""The Fleet as a library: each vehicle's own EKF frame, killing a vehicle, impairments."""

from __future__ import annotations

import asyncio
import dataclasses
import math
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink
from sim_mav_client import Client
from sim_testkit import FleetThread, fleet_config

from firmware_sim import geo
from firmware_sim.config import ClockConfig, FleetConfig, ImpairmentConfig, VehicleConfig
from firmware_sim.fleet import Fleet
from flightmath.geodesy import GeoPoint, MapProjection
from gcs.flight.free_ports import free_port_run

pytestmark = pytest.mark.timeout(60)
SPAWNS = ((0.0, 0.0, 0.0), (5.0, -3.0, 0.0), (-4.0, 8.0, 0.0))


def _spawned(config: FleetConfig) -> FleetConfig:
    vehicles = tuple(VehicleConfig(spawn_ned_m=p) for p in SPAWNS)
    return dataclasses.replace(config, vehicles=vehicles)


def test_each_vehicle_reports_in_its_own_frame_around_its_ekf_origin() -> None:
    """As on PX4: LOCAL_POSITION_NED is relative to GPS_GLOBAL_ORIGIN, which sits near (seeded
    noise), not at, the spawn point; origin + local position is where the vehicle truly is."""
    config = _spawned(fleet_config(3, ClockConfig(speed=4.0)))
    clients = [Client(config.network.api_remote_base_port + i, sysid=i + 1) for i in range(3)]
    try:
        with FleetThread(config):
            origins = []
            for client, spawn in zip(clients, SPAWNS, strict=True):
                client.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
                o = client.wait("GPS_GLOBAL_ORIGIN")
                origin = GeoPoint.from_mavlink(o.latitude, o.longitude, o.altitude)
                origins.append(origin)
                local = client.wait("LOCAL_POSITION_NED")
                where = MapProjection(origin).reproject((local.x, local.y, local.z))
                world = MapProjection(geo.site_of(config.home)).project(where)
                assert world == pytest.approx(spawn, abs=2e-3)
                assert 0.01 < math.hypot(local.x, local.y) < 5.0  # not at the origin: GPS noise
                gpi = client.wait("GLOBAL_POSITION_INT")
                lat, lon, alt = geo.ned_to_global(config.home, spawn)
                assert (gpi.lat, gpi.lon) == pytest.approx((lat * 1e7, lon * 1e7), abs=1)
                assert gpi.alt == pytest.approx(alt * 1000, abs=1)
                home = client.wait("HOME_POSITION")  # home is where it stands at boot
                assert (home.x, home.y, home.z) == pytest.approx((local.x, local.y, local.z), abs=1e-6)
            assert len(set(origins)) == 3
    finally:
        for client in clients:
            client.close()


def test_a_new_gps_global_origin_moves_the_local_frame_and_is_streamed() -> None:
    config = fleet_config(1, ClockConfig(speed=4.0))
    client = Client(config.network.api_remote_base_port, sysid=1)
    try:
        with FleetThread(config):
            origin_id = mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN
            client.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, origin_id, 200_000)
            first = client.wait("GPS_GLOBAL_ORIGIN")
            before = client.wait("LOCAL_POSITION_NED")
            new = MapProjection(GeoPoint.from_mavlink(first.latitude, first.longitude, first.altitude))
            moved = new.reproject((10.0, -5.0, 1.0))  # 10 m north, 5 m west, 1 m up
            client.mav.set_gps_global_origin_send(1, *moved.to_mavlink(), 0)
            second = client.wait("GPS_GLOBAL_ORIGIN", lambda m: m.latitude != first.latitude, timeout_s=3)
            assert second.time_usec > first.time_usec
            after = client.wait("LOCAL_POSITION_NED", lambda m: abs(m.x - before.x) > 1)
            assert (after.x - before.x, after.y - before.y, after.z - before.z) == pytest.approx(
                (-10.0, 5.0, -1.0), abs=0.01
            )
            with pytest.raises(AssertionError, match="no GPS_GLOBAL_ORIGIN"):  # streamed on change only
                client.wait("GPS_GLOBAL_ORIGIN", timeout_s=1.0)
    finally:
        client.close()


def _silent_for(sock: socket.socket, seconds: float) -> bool:
    sock.settimeout(0.05)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            sock.recv(65535)
            return False
        except TimeoutError:
            pass
    return True


def test_killed_vehicle_goes_silent_and_falls_while_the_others_fly_on() -> None:
    config = fleet_config(2, ClockConfig(speed=4.0))
    base = config.network.api_remote_base_port
    clients = [Client(base + i, sysid=i + 1) for i in range(2)]
    try:
        with FleetThread(config) as fleet:
            for client in clients:
                assert client.command(400, 1) == 0
                assert client.command(22, 0, 0, 0, float("nan"), float("nan"), float("nan"),
                                      float("nan")) == 0
            fleet.wait_sim(4.0)
            fleet.run(lambda: fleet.fleet.kill(1))
            sent = fleet.counters(1).tx_datagrams
            clients[1].close()
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
                sock.bind(("127.0.0.1", base + 1))
                assert _silent_for(sock, 0.5)
            fleet.wait_sim(3.0)
            assert fleet.counters(1).tx_datagrams == sent
            dead, alive = fleet.truth(1), fleet.truth(0)
            assert not dead.alive
            assert dead.pos_ned_m[2] == 0.0, dead  # fell to the ground
            assert alive.alive and alive.pos_ned_m[2] == pytest.approx(-2.5, abs=0.6), alive
            clients[0].drain()
            clients[0].wait("HEARTBEAT")
    finally:
        clients[0].close()


def test_seeded_loss_drops_about_the_configured_share() -> None:
    config = fleet_config(1, ClockConfig(speed=4.0), impairment=ImpairmentConfig(loss_prob=0.3))
    with FleetThread(config) as fleet:
        fleet.wait_sim(3.0)
        counters = fleet.counters(0)
    share = counters.tx_impairment_dropped / counters.tx_messages
    assert share == pytest.approx(0.3, abs=0.03)
    assert counters.tx_datagrams == counters.tx_messages - counters.tx_impairment_dropped


def test_fleet_is_an_async_context_manager_on_any_free_ports() -> None:
    async def scenario() -> tuple[float, float]:
        config = fleet_config(2, ClockConfig(speed=8.0))
        async with Fleet(config) as fleet:
            await fleet.wait_sim_time(1.0)
            first = fleet.sim_time_s
            assert fleet.api_address(1)[1] == config.network.api_local_base_port + 1
        return first, fleet.sim_time_s

    first, after = asyncio.run(asyncio.wait_for(scenario(), 10))
    assert 1.0 <= first < 1.1 and after == first


def test_fleet_reports_busy_ports() -> None:
    base = free_port_run(1)
    config = fleet_config(1)
    net = dataclasses.replace(config.network, api_local_base_port=base)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as squatter:
        squatter.bind(("127.0.0.1", base))
        with pytest.raises(OSError):
            asyncio.run(Fleet(dataclasses.replace(config, network=net)).start())


@pytest.mark.parametrize(("step_us", "period_us", "steps"),
                         [(2500, 20000, 8), (2500, 10000, 4), (2500, 30000, 6), (4000, 20000, 5),
                          (2500, 100000, 8)])
def test_control_tick_divides_the_lockstep_period(step_us: int, period_us: int,
                                                  steps: int) -> None:
    from firmware_sim.fleet import control_steps

    assert control_steps(step_us, period_us) == steps


def test_a_crashed_simulation_loop_fails_waiters_and_stop() -> None:
    async def scenario() -> None:
        fleet = Fleet(fleet_config(1, ClockConfig(speed=8.0)))
        await fleet.start()
        await fleet.wait_sim_time(0.1)

        def broken(*args: object) -> None:
            raise ZeroDivisionError("physics bug")

        fleet.physics.step = broken  # type: ignore[method-assign]
        with pytest.raises(RuntimeError, match="crashed"):
            await fleet.wait_sim_time(10.0)
        with pytest.raises(ZeroDivisionError):
            await fleet.stop()

    asyncio.run(asyncio.wait_for(scenario(), 10))


def test_one_gcs_port_sees_the_whole_fleet_and_can_command_it() -> None:
    """QGroundControl's view: every vehicle's GCS link sends to one port."""
    config = fleet_config(3, ClockConfig(speed=4.0))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs, FleetThread(config) as fleet:
        gcs.bind(("127.0.0.1", config.network.gcs_remote_port))
        gcs.settimeout(5.0)
        parser = mavlink.MAVLink(None, 255, 190)
        senders: dict[int, tuple[str, int]] = {}
        deadline = time.monotonic() + 10
        while len(senders) < 3:
            assert time.monotonic() < deadline, senders
            data, addr = gcs.recvfrom(65535)
            for msg in parser.parse_buffer(data) or []:
                if msg.get_type() == "HEARTBEAT":
                    senders[msg.get_srcSystem()] = addr
        assert sorted(senders) == [1, 2, 3]
        arm = mavlink.MAVLink_command_long_message(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        gcs.sendto(arm.pack(parser), senders[2])
        deadline = time.monotonic() + 5
        while not fleet.truth(1).armed:
            assert time.monotonic() < deadline, "arming over the GCS link failed"
            time.sleep(0.01)
        assert not fleet.truth(0).armed and not fleet.truth(2).armed


class _Transport:
    """Stands in for the socket: the frames a link hands over, in order."""

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def sendto(self, data: bytes, addr: object) -> None:
        self.sent.append(data)

    def close(self) -> None:
        pass


def test_only_a_delayed_frame_wakes_the_emission_loop() -> None:
    """A reply sent outside the emission loop (an ACK, a STATUSTEXT) must pull the next
    emission forward only when the impairments hold it back; otherwise the loop keeps its
    one-comparison skip."""
    clean = VehicleConfig()
    slow = VehicleConfig(impairment=ImpairmentConfig(latency_ms=3.0))
    fleet = Fleet(FleetConfig(vehicles=(clean, slow)))
    transports = []
    for vehicle in fleet.vehicles:
        for link in vehicle.links:
            transports.append(_Transport())
            link._transport = transports[-1]  # type: ignore[assignment]
    fleet._emit_due()
    assert fleet._next_emission_us > 0
    statustext = mavlink.MAVLink_statustext_message(6, b"hello")
    fleet.vehicles[0].send(fleet.vehicles[0].api_link, statustext)
    assert fleet._next_emission_us > 0 and transports[0].sent  # sent at once, no wake
    fleet.vehicles[1].send(fleet.vehicles[1].api_link, statustext)
    api = fleet.vehicles[1].api_link
    assert api.outbox.next_release_us == fleet.sim_time_us + 3000
    # Held 3 ms, as the first streams are: the loop looks then (a wake only when it would be late).
    assert fleet._next_emission_us <= api.outbox.next_release_us
