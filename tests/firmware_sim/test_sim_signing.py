"""The mock with MAVLink 2 signing on, against pymavlink's own signing as the client: it acts
only on frames signed with its key, fresh, and counts what it drops; its own frames are signed."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator

import pytest
from sim_mav_client import Client, mavlink
from sim_testkit import fleet_and_client, fleet_config

from firmware_sim.config import ClockConfig
from mavframe import SIGNED
from mavframe.signing import Signing, Verdict

KEY = bytes(range(32))
OTHER_KEY = bytes(range(100, 132))
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def signed_sim() -> Iterator[tuple[object, Client]]:
    config = dataclasses.replace(fleet_config(1, ClockConfig(speed=4.0)), signing_key=KEY)
    with fleet_and_client(config, 0) as pair:
        yield pair


def _counts(fleet) -> dict[Verdict, int]:  # type: ignore[no-untyped-def]
    return fleet.run(lambda: dict(fleet.fleet.vehicles[0].api_link.signing.counts))


def _armed(fleet) -> bool:  # type: ignore[no-untyped-def]
    return fleet.run(lambda: fleet.fleet.vehicles[0].commander.armed)


def _send_arm(client: Client) -> None:
    client.await_peer()
    client.mav.command_long_send(client.sysid, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)


def _no_ack(client: Client, wait_s: float = 1.0) -> bool:
    client.drain()
    try:
        client.wait("COMMAND_ACK", lambda m: m.command == ARM, wait_s)
    except AssertionError:
        return True
    return False


@pytest.mark.parametrize(("key", "verdict"), [(None, Verdict.UNSIGNED), (OTHER_KEY, Verdict.BAD_SIGNATURE)])
def test_an_arm_not_signed_with_the_key_is_dropped_and_counted(signed_sim, key, verdict):
    fleet, client = signed_sim
    if key is not None:
        client.conn.setup_signing(key, sign_outgoing=True)
    _send_arm(client)
    assert _no_ack(client)
    assert not _armed(fleet)
    assert _counts(fleet)[verdict] >= 1


def test_an_arm_signed_with_the_key_arms_and_the_mock_signs_what_it_sends(signed_sim):
    fleet, client = signed_sim
    # pymavlink with the key checks every frame it receives: the mock's heartbeats must verify.
    client.conn.setup_signing(KEY, sign_outgoing=True)
    client.drain()
    beat = client.heartbeat()
    assert beat.get_msgbuf()[2] & SIGNED
    assert client.command(ARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    assert _armed(fleet)
    assert _counts(fleet)[Verdict.ACCEPTED] >= 1


def test_a_captured_signed_arm_replayed_is_rejected(signed_sim):
    fleet, client = signed_sim
    attacker_view = Signing(KEY, 0, time.time)  # the frame an eavesdropper recorded
    frame = bytes(mavlink.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(client.mav))
    captured = attacker_view.sign(frame)
    client.await_peer()
    client.conn.write(captured)
    client.wait("COMMAND_ACK", lambda m: m.command == ARM, 5.0)
    assert _armed(fleet)
    client.conn.setup_signing(KEY, sign_outgoing=True)
    assert client.command(ARM, 0) == mavlink.MAV_RESULT_ACCEPTED  # disarmed, by a fresh frame
    assert not _armed(fleet)
    client.conn.write(captured)  # the captured arm again
    assert _no_ack(client)
    assert not _armed(fleet)
    assert _counts(fleet)[Verdict.REPLAYED] >= 1
