"""Property fuzz of every decoder untrusted bytes reach: nothing raises, and what is refused is
counted (the live flight under fire is test_flight_under_fire.py)."""

from __future__ import annotations

import logging
import random

from fuzz_frames import hostile_datagram, valid_frames
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.bus.payload import AgentState, BusPayloadError, decode, encode
from gcs.mavlink.codec import Decoder
from mavframe.signing import Signing, SigningGate

KEY, WRONG_KEY = bytes(range(32)), bytes(range(32, 64))


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), sysid=st.integers(1, 255))
def test_the_mavlink_decoder_never_raises_on_hostile_datagrams(seed, sysid):
    rng = random.Random(seed)
    decoder = Decoder()
    for _ in range(50):
        for frame in decoder.decode(hostile_datagram(rng, sysid, WRONG_KEY)):
            assert frame.raw  # whatever it returns is a frame with its bytes
    for raw in valid_frames(sysid):  # and it still decodes what is valid afterwards
        (frame,) = decoder.decode(raw)
        assert frame.sysid == sysid


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_signing_gate_passes_nothing_hostile_and_never_raises(seed):
    rng = random.Random(seed)
    gate = SigningGate(Signing(KEY, 0, lambda: 1.8e9), "v1", logging.getLogger("fuzz"))
    passed = [gate.inbound(hostile_datagram(rng, 1, WRONG_KEY)) for _ in range(50)]
    assert passed == [None] * 50
    assert gate.rejected == sum(gate.counts.values())


@settings(max_examples=500, deadline=None)
@given(data=st.binary(max_size=200), flips=st.lists(st.integers(0, 10**6), max_size=4))
def test_the_bus_payload_decoder_raises_only_its_own_error(data, flips):
    good = bytearray(encode(AgentState("l1", 1.0, (1, 2, 3), (4, 5, 6), (7, 8, 9))))
    for f in flips:
        good[f % len(good)] ^= 1 << (f % 8)
    for candidate in (data, bytes(good)):
        try:
            state = decode(candidate)
        except BusPayloadError:
            continue
        assert isinstance(state, AgentState)
