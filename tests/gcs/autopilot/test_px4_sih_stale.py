"""Telemetry too old to fly on, on real PX4 (gcs.flight.stale_watch; the mock's lockstep twin,
with and without the stage, is tests/gcs/flight/test_stale_telemetry_flight.py): two PX4 SIH
instances (l0, l1) fly the generated one-cluster mission in real time, and at mission time
10 s the ground station stops reading its sockets for 2.5 s while it goes on sending, as it
did on this machine under load (docs/safety.md). The kernel buffers what PX4 sends; when
reading resumes the backlog comes in a burst, oldest first. The ground station must brake both
aircraft on PX4's own estimate (velocity zero in OFFBOARD) while its samples are too old, hold
the reference, and fly on once they are fresh."""

from __future__ import annotations

import asyncio
import json
from typing import Any

import numpy as np
import pytest
from px4_flight_kit import fly_recorded_on_px4, generated_mission
from pymavlink.dialects.v20 import common

from gcs.mavlink.transport import UdpLink
from gcs.record.reader import read_messages
from gcs.replay.engine import replay

pytestmark = pytest.mark.timeout(240)

# Mission time, and how long nothing is read: under the 3 s after which a silent link is lost,
# and long enough for PX4 to stop (from 0.5-1.1 m/s it took 1-1.5 s after the first braked period)
DEAF_AT_S, DEAF_FOR_S = 10.0, 2.5


class StopsReading:
    """A progress callback: at mission time `DEAF_AT_S` it stops every vehicle link's socket
    being read (`UdpLink.pause_reading`) and starts it again `DEAF_FOR_S` later."""

    def __init__(self, links: list[UdpLink]) -> None:
        self.links = links
        self.started = False

    def __call__(self, shown: str, t: float, tau: float | None) -> None:
        if self.started or tau is None or tau < DEAF_AT_S:
            return
        self.started = True
        for link in self.links:
            link.pause_reading()
        asyncio.get_running_loop().call_later(DEAF_FOR_S, self._resume)

    def _resume(self) -> None:
        for link in self.links:
            link.resume_reading()


@pytest.fixture(scope="module")
def flown(px4_sih_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("px4-stale")
    mission, text = generated_mission(folder, clusters=1, followers=0)
    links: list[UdpLink] = []
    opened = UdpLink.open.__func__  # type: ignore[attr-defined]

    async def open_and_keep(cls: type[UdpLink], url: str) -> UdpLink:
        link = await opened(cls, url)
        links.append(link)
        return link

    deaf = StopsReading(links)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(UdpLink, "open", classmethod(open_and_keep))
        result, summary, path = fly_recorded_on_px4(mission, text, folder, px4_sih_dir, deaf, duration_s=20.0)
    assert deaf.started and len(links) == len(mission.agent_names)
    return mission, result, summary, path


def test_on_px4_every_aircraft_is_braked_while_its_telemetry_is_stale_and_all_land(flown):
    mission, result, summary, _ = flown
    stale = summary["stale_telemetry"]
    assert set(stale) == set(mission.agent_names), stale
    for name, figures in stale.items():  # stale from 0.5 s into the 2.5 s to its end: ~100 periods
        assert figures["periods"] >= 75 and figures["oldest_age_s"] >= 2.0, (name, figures)
    assert set(result.phases.values()) == {"done"}, result.phases


def test_on_px4_the_velocity_zero_setpoints_went_out_and_px4_stopped_on_them(flown):
    mission, _, _, path = flown
    events = [(m.log_time_ns, json.loads(m.data)) for m in read_messages(path) if m.topic == "/events"]
    for name in mission.agent_names:
        spells = ("stale_telemetry", "fresh_telemetry")
        spell = [t for t, e in events if e.get("vehicle") == name and e["kind"] in spells]
        began_ns, ended_ns = spell[0], spell[1]
        tx = [m for t, m in _decoded(path, name, "tx") if began_ns <= t <= ended_ns]
        braking = [m for m in tx if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
                   and m.type_mask & 0b111 == 0b111 and (m.vx, m.vy, m.vz) == (0.0, 0.0, 0.0)]  # fmt: skip
        attitude = [m for m in tx if m.get_type() == "SET_ATTITUDE_TARGET"]
        assert len(braking) >= 20 and len(attitude) <= 1, (name, len(braking), len(attitude))
        # PX4's own samples (by its clock): the fastest it flew in the stall's first second (the
        # law flies on frozen samples for its first 0.5 s, and PX4 answers braking ~0.2 s later),
        # against its last half second, by when PX4 had slowed to a crawl on its own estimate
        rx = [(m.time_boot_ms / 1e3, float(np.linalg.norm((m.vx, m.vy, m.vz))), t)
              for t, m in _decoded(path, name, "rx") if m.get_type() == "LOCAL_POSITION_NED"]  # fmt: skip
        deaf_s = [px4_s for px4_s, _, t in rx if t < began_ns][-1]  # the last sample read before it
        early = [v for px4_s, v, _ in rx if deaf_s <= px4_s <= deaf_s + 1.0]
        late = [v for px4_s, v, _ in rx if deaf_s + DEAF_FOR_S - 0.5 <= px4_s <= deaf_s + DEAF_FOR_S]
        assert early and late, (name, len(early), len(late))
        # measured (2026-12-17, l0 and l1 in three flights): peaks 0.87-1.81 m/s, the last half
        # second at most 0.10-0.32 m/s, 0.115-0.244 of the peak (PX4's velocity hold drifts);
        # flown on, not braked, it would be at the peak or above
        assert max(late) < 0.5 * max(early), (name, max(early), late)


def test_on_px4_the_reference_held_while_stale_and_the_flight_replays_exactly(flown):
    _, _, _, path = flown
    events = [json.loads(m.data) for m in read_messages(path) if m.topic == "/events"]
    holds = [(e["data"]["command"], e["data"]["reason"]) for e in events if e["kind"] == "reference"]
    assert holds[:2] == [("hold", "stale telemetry"), ("resume", "stale telemetry")], holds
    assert replay(path).largest == 0.0


def _decoded(path, name: str, direction: str) -> list[tuple[int, Any]]:  # type: ignore[no-untyped-def]
    parser = common.MAVLink(None)
    return [(m.log_time_ns, parser.parse_char(m.data)) for m in read_messages(path)
            if m.topic == f"/mavlink/{name}/{direction}"]  # fmt: skip
