"""Fuzz: garbage, truncated, bit-flipped and well-formed-but-hostile datagrams never stop a vehicle.
"""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink
from sim_mav_client import NAN, Client
from sim_testkit import FleetThread, fleet_config

from firmware_sim.config import ClockConfig
from firmware_sim.fleet import Fleet
from firmware_sim.mavlink import codec, inbound

M = mavlink
N_EACH = 1000


def _valid_frames(sysid: int) -> list[bytes]:
    msgs = [
        M.MAVLink_command_long_message(sysid, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0),
        M.MAVLink_param_request_read_message(sysid, 1, b"COM_OF_LOSS_T", -1),
        M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3),
        M.MAVLink_set_attitude_target_message(0, sysid, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5),
    ]
    return [codec.encode(m, sysid=245, compid=190, seq=k) for k, m in enumerate(msgs)]


def _hostile_datagrams(rng: np.random.Generator) -> tuple[list[bytes], int]:
    """Random bytes, truncated frames, bit-flipped frames; and how many must be dropped."""
    frames = _valid_frames(1)
    out: list[bytes] = []
    for _ in range(N_EACH):
        out.append(rng.bytes(int(rng.integers(1, 300))))
        whole = frames[int(rng.integers(len(frames)))]
        out.append(whole[: int(rng.integers(1, len(whole) - 1))])
        flipped = bytearray(whole)
        bit = int(rng.integers(8, 8 * len(whole)))  # any bit after the magic byte
        flipped[bit // 8] ^= 1 << (bit % 8)
        out.append(bytes(flipped))
    for _ in range(100):
        out.append(_valid_frames(7)[0])  # addressed to another vehicle
    return out, 2 * N_EACH + 100


@pytest.mark.timeout(60)
def test_vehicle_keeps_flying_and_answering_under_fuzz() -> None:
    config = fleet_config(1, ClockConfig(speed=4.0))
    client = Client(config.network.api_remote_base_port, sysid=1)
    rng = np.random.default_rng(1234)
    datagrams, must_drop = _hostile_datagrams(rng)
    try:
        with FleetThread(config) as fleet, socket.socket(socket.AF_INET,
                                                           socket.SOCK_DGRAM) as attacker:
            assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
            assert client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN) == 0
            fleet.wait_sim(7.0)
            target = fleet.fleet.api_address(0)
            start = fleet.counters(0).rx_datagrams
            for k in range(0, len(datagrams), 50):
                for datagram in datagrams[k : k + 50]:
                    attacker.sendto(datagram, target)
                # Flow control: a full socket buffer would drop datagrams uncounted.
                _wait_for(lambda k=k: fleet.counters(0).rx_datagrams - start >= k + 50)
            fleet.wait_sim(1.0)
            client.drain()
            assert client.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION) == 0
            truth = fleet.truth(0)
            assert truth.armed and truth.pos_ned_m[2] == pytest.approx(-2.5, abs=0.6)
            counters = fleet.counters(0)
    finally:
        client.close()
    assert counters.handler_errors == 0
    assert counters.rx_other_target == 100
    assert counters.rx_bad_crc + counters.rx_malformed >= must_drop - 100
    assert counters.rx_datagrams >= len(datagrams)


def _wait_for(condition, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "the vehicle stopped reading"
        time.sleep(0.001)


_FIELD_VALUES = st.one_of(
    st.floats(width=32), st.integers(-(2**31), 2**31 - 1), st.just(math.nan)
)
_TYPES = sorted(inbound.TABLE)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(_TYPES), st.lists(_FIELD_VALUES, min_size=20, max_size=20))
def test_any_well_formed_message_with_any_values_is_survived(msg_type: str, values) -> None:
    """Valid CRC, hostile content: NaNs, huge ints, out-of-range enums, in every handled type."""
    cls = M.mavlink_map[getattr(M, f"MAVLINK_MSG_ID_{msg_type}")]
    kwargs = {}
    for name, kind, value in zip(cls.fieldnames, cls.fieldtypes, values, strict=False):
        if name in ("target_system", "target_component"):
            kwargs[name] = 0
        elif kind == "char":
            kwargs[name] = b"COM_OF_LOSS_T"
        elif kind.startswith(("float", "double")):
            kwargs[name] = float(value)
        else:
            kwargs[name] = _clamp_int(value, kind)
    for name, length in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        if length and cls.fieldtypes[cls.fieldnames.index(name)] != "char":
            kwargs[name] = [kwargs[name]] * length
    try:
        frame = codec.encode(cls(**kwargs), sysid=245, compid=190, seq=0)
    except struct.error:  # a value the wire type cannot hold: not a datagram anyone can send
        return
    fleet = Fleet(fleet_config(1))
    vehicle = fleet.vehicles[0]
    vehicle._on_datagram(vehicle.api_link, frame)  # the transport is closed: replies go nowhere
    assert fleet.counters(0).handler_errors == 0


def _clamp_int(value: float | int, kind: str) -> int:
    as_int = int(value) if isinstance(value, int) or math.isfinite(value) else 0
    bits = int("".join(ch for ch in kind if ch.isdigit()) or 8)
    lo, hi = (0, 2**bits - 1) if kind.startswith("uint") else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    return min(max(as_int, lo), hi)
