"""An agent process's transit guard and the aircraft other processes fly
(gcs.flight.transit_peers): their states cross the transit keys outside the mission, and the
guard keeps clear of them. Two processes on one in-memory stand-in for those keys; the vehicles
are stand-ins with telemetry. The zenoh channel itself: tests/gcs/bus/test_transit_channel.py."""

import asyncio
from types import SimpleNamespace

import numpy as np

from gcs.agents.kinematics import MissionFrame
from gcs.bus.memory import MemoryTransit
from gcs.flight.transit_peers import TransitPeers
from gcs.flight.transit_stage import TransitGuard
from gcs.mission import load_mission

FRAME = MissionFrame(origin_alt_m=2.0)


class _Log:
    def __init__(self):
        self.events = []

    def event(self, *args, **fields):
        self.events.append((args, fields))


def _process(keys: MemoryTransit, others: tuple[str, ...]) -> TransitPeers:
    return TransitPeers(keys, FRAME, others, stale_s=0.1)


def _run(peers: TransitPeers, t_s, vehicles):
    return asyncio.run(peers.exchange(t_s, vehicles))


def _vehicle(pos, vel, target=None):
    telemetry = SimpleNamespace(pos_ned_m=tuple(pos), vel_ned_m_s=tuple(vel))
    return SimpleNamespace(telemetry=telemetry, transit_target_ned_m=target, transit_velocity_ned_m_s=None)


def test_each_process_reads_the_others_states_in_the_common_frame_while_they_are_fresh():
    keys = MemoryTransit()
    a, b = _process(keys, ("b",)), _process(keys, ("a",))
    assert _run(a, 1.0, {"a": _vehicle((1.0, 2.0, -3.0), (0.5, 0.0, -0.1))}) == {}  # b said nothing yet
    seen = _run(b, 1.0, {"b": _vehicle((0.0, 0.0, -3.0), (0.0, 0.0, 0.0))})
    assert set(seen) == {"a"}
    assert np.allclose(seen["a"][0], (1.0, 2.0, -3.0)) and np.allclose(seen["a"][1], (0.5, 0.0, -0.1))
    assert set(_run(a, 1.02, {"a": _vehicle((1.0, 2.0, -3.0), (0.0, 0.0, 0.0))})) == {"b"}
    assert _run(b, 1.5, {"b": _vehicle((0.0, 0.0, -3.0), (0.0, 0.0, 0.0))}) == {}  # a's is 0.48 s old


def test_the_guard_keeps_clear_of_an_aircraft_another_process_flies_at_it():
    """Aircraft a flies north to its point; b, flown elsewhere, comes south at it, 1.5 m off. Told
    of b, a's guard changes its velocity; not told (as before: nobody), it flies its point."""
    safety = load_mission("triangle").safety
    keys = MemoryTransit()
    a, b = _process(keys, ("b",)), _process(keys, ("a",))
    _run(b, 5.0, {"b": _vehicle((1.5, 0.0, -3.0), (-1.0, 0.0, 0.0))})
    ours = {"a": _vehicle((0.0, 0.0, -3.0), (1.0, 0.0, 0.0), target=(3.0, 0.0, -3.0))}
    guard = TransitGuard(safety, _Log())  # type: ignore[arg-type]
    guard.apply(5.0, ours, _run(a, 5.0, ours))  # type: ignore[arg-type]
    told = ours["a"].transit_velocity_ned_m_s
    assert told is not None and told[0] < 0.5, told  # slowed (and turned aside)
    guard.apply(5.02, ours)  # type: ignore[arg-type]
    assert ours["a"].transit_velocity_ned_m_s is None
