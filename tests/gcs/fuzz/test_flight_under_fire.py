"""A signed lockstep triangle under fire: 100,000 hostile datagrams (garbage, bit-flipped, cut and
glued frames, well-formed ones unsigned or signed with another key) sent at the ground station's
ports from a stranger's address while it flies. It must not stop, nor act on any of them: the
flight is the clean flight's to the bit, and every datagram is counted as refused.

It can fail: unsigned, the same fire (its forged positions, stamped newer than the vehicles' own)
left a steady formation error of 71.4 m against the clean flight's 0.105 m (2026-12-16)."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

MISSION = load_mission("triangle")
KEY, WRONG_KEY = bytes(range(40, 72)), bytes(range(72, 104))
DATAGRAMS, RATE_PER_S = 100_000, 20_000  # 5 s of wall time, within the 20 s mission's
DURATION_S = 20.0
FIGURES = ("steady_formation_error_m", "min_separation_m", "settle_time_s", "follower_velocity_error_m_s",
           "closest_pair", "phases", "flight_sim_time_s")  # fmt: skip
pytestmark = pytest.mark.timeout(240)


def _fly(api_base: int, signing_key: bytes | None, fire_at_mission_start: bool = False):
    """The flight's summary, and the fuzzer's process if it fired (started as the mission starts,
    so that its datagrams meet the formation computing, not only the take-off)."""
    opts = FlyOptions(MISSION, duration_s=DURATION_S, api_base_port=api_base,
                      fleet_base_port=free_port_run(11), gcs_link=False, signing_key=signing_key)  # fmt: skip
    fire: list[subprocess.Popen[str]] = []

    def progress(_phase: str, _t_s: float, tau: float | None) -> None:
        if fire_at_mission_start and tau is not None and not fire:
            here = Path(__file__).parent
            fire.append(subprocess.Popen(
                [sys.executable, str(here / "fire.py"), str(api_base), "11", str(DATAGRAMS), str(RATE_PER_S),
                 WRONG_KEY.hex(), "7"],
                cwd=here, stdout=subprocess.PIPE, text=True,
            ))  # fmt: skip

    try:
        result = asyncio.run(fly(opts, progress))
        sent = None
        if fire:
            out, _ = fire[0].communicate(timeout=60)
            sent = int(out) if fire[0].returncode == 0 else None
    finally:
        for proc in fire:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    return flight_summary(MISSION, result, None), sent


def test_the_flight_under_fire_is_the_clean_flight_and_refuses_everything():
    clean, _ = _fly(free_port_run(11), KEY)
    fired, sent = _fly(free_port_run(11), KEY, fire_at_mission_start=True)
    assert sent == DATAGRAMS
    assert set(fired["phases"].values()) == {"done"}
    for key in FIGURES:  # a lockstep timeout (the machine, not the fire) would break the bits too
        assert fired[key] == clean[key], (key, clean["lockstep_timeouts"], fired["lockstep_timeouts"])
    refused = sum(m["bad"] for m in fired["messages"].values()) + sum(
        n for counts in fired["signing"]["received"].values() for v, n in counts.items()
        if v not in ("accepted", "unsigned, allowed")
    )  # fmt: skip
    assert refused >= 0.9 * DATAGRAMS, refused  # each refused datagram counts at least once
    accepted = {n: c["accepted"] for n, c in fired["signing"]["received"].items()}
    assert accepted == {n: c["accepted"] for n, c in clean["signing"]["received"].items()}
