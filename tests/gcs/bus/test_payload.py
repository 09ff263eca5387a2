import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.bus.payload import PAYLOAD_VERSION, AgentState, BusPayloadError, decode, encode

f64 = st.floats(allow_nan=False)
vec = st.tuples(f64, f64, f64)
names = st.text(min_size=1, max_size=40).filter(lambda s: not set(s) & set("/*$?#"))


@given(name=names, stamp=f64, pos=vec, vel=vec, u=vec)
def test_round_trip_is_exact(name, stamp, pos, vel, u):
    state = AgentState(name, stamp, pos, vel, u)
    assert decode(encode(state)) == state


def test_layout_is_the_documented_one():
    data = encode(AgentState("l0", 1.5, (1, 2, 3), (4, 5, 6), (7, 8, 9)))
    assert data[:6] == b"AS" + bytes([PAYLOAD_VERSION, 0]) + struct.pack("<H", 2)
    assert struct.unpack_from("<10d", data, 6) == (1.5, 1, 2, 3, 4, 5, 6, 7, 8, 9)
    assert data[86:] == b"l0" and len(data) == 88


def test_of_accepts_numpy():
    np = pytest.importorskip("numpy")
    s = AgentState.of("f1", np.float64(0.02), np.arange(3.0), np.zeros(3), np.ones(3))
    assert s.pos_m == (0.0, 1.0, 2.0) and type(s.pos_m[0]) is float


@pytest.mark.parametrize(
    ("mutate", "error"),
    [
        (lambda d: d[:20], "too short"),
        (lambda d: b"XX" + d[2:], "magic"),
        (lambda d: d[:2] + bytes([9]) + d[3:], "version 9"),
        (lambda d: d + b"!", "header says"),
    ],
)
def test_bad_payloads_raise_a_typed_error(mutate, error):
    data = encode(AgentState("l1", 0.0, (0, 0, 0), (0, 0, 0), (0, 0, 0)))
    with pytest.raises(BusPayloadError, match=error):
        decode(mutate(data))


def test_names_that_would_break_key_expressions_are_refused():
    with pytest.raises(ValueError, match="free of"):
        encode(AgentState("a/b", 0.0, (0, 0, 0), (0, 0, 0), (0, 0, 0)))
