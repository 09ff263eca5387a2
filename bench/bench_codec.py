"""Benchmark 3: MAVLink frames decoded and encoded per second, our codec against plain pymavlink.

Our path is what the loop runs: the ground station's `gcs.mavlink.codec.Decoder` (one datagram
in, typed `Frame`s out) and `Encoder.set_attitude_target`; the fleet's
`firmware_sim.mavlink.codec.encode` for the telemetry it sends. Plain pymavlink is
`MAVLink.parse_buffer` on the same datagram and `message.pack` on the same message. Both run in
the same process, interleaved, fastest of five runs each.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from bench.common import Figure, best_rate
from firmware_sim.mavlink import codec as fleet_codec
from gcs.mavlink.codec import Decoder, Encoder

Q = (0.99, 0.01, -0.02, 0.1)


def _messages() -> dict[str, mav.MAVLink_message]:
    return {
        "LOCAL_POSITION_NED": mav.MAVLink_local_position_ned_message(
            123456, 1.5, -2.25, -3.0, 0.1, 0.2, -0.3
        ),
        "ATTITUDE_QUATERNION": mav.MAVLink_attitude_quaternion_message(
            123456, 0.99, 0.01, -0.02, 0.1, 0.01, 0.02, 0.03, repr_offset_q=[0.0, 0.0, 0.0, 0.0]
        ),
        "SET_ATTITUDE_TARGET": mav.MAVLink_set_attitude_target_message(
            123456, 1, 1, 7, [0.99, 0.01, -0.02, 0.1], 0.0, 0.0, 0.0, 0.52
        ),
    }


def run(quick: bool = False) -> list[Figure]:
    calls = 2_000 if quick else 20_000
    figures: list[Figure] = []
    packer = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    for name, msg in _messages().items():
        raw = bytes(msg.pack(packer))
        ours_decoder = Decoder()
        plain = mav.MAVLink(None)
        plain.robust_parsing = True
        assert ours_decoder.decode(raw)[0].msg_type == name
        ours = best_rate(lambda d=ours_decoder, r=raw: d.decode(r), calls)
        base = best_rate(lambda p=plain, r=raw: p.parse_buffer(r), calls)
        figures.append(_ratio("decode", name, ours, base))
        if name == "SET_ATTITUDE_TARGET":
            enc = Encoder()
            ours = best_rate(lambda e=enc: e.set_attitude_target(123456, 1, Q, 0.52), calls)
            base = best_rate(
                lambda: mav.MAVLink_set_attitude_target_message(
                    123456, 1, 1, 7, list(Q), 0.0, 0.0, 0.0, 0.52
                ).pack(packer),
                calls,
            )
            figures.append(_ratio("encode (gcs Encoder)", name, ours, base))
        else:
            ours = best_rate(lambda m=msg: fleet_codec.encode(m, sysid=1, compid=1, seq=7), calls)
            base = best_rate(lambda m=msg: m.pack(packer), calls)
            figures.append(_ratio("encode (fleet codec)", name, ours, base))
    return figures


def _ratio(what: str, name: str, ours: float, base: float) -> Figure:
    return Figure(
        "3 codec", f"{what} {name}: ours / pymavlink", ours / base, "×",
        detail={"ours_msg_s": round(ours), "pymavlink_msg_s": round(base)},
    )  # fmt: skip
