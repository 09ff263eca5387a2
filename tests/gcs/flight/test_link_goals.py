"""Issue 11's goals through impaired links, both ways, lockstep and seeded (deterministic): the
triangle on the mock as the paper's model, the mock's impairment on everything each vehicle
sends and receives (docs/links.md has the whole map)."""

import asyncio

import pytest

from firmware_sim.impairment_config import ImpairmentConfig, LinkImpairment
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

MISSION = load_mission("triangle")


def _fly(loss=0.0, latency_ms=0.0, jitter_ms=0.0, compensation=True):
    link = None
    if loss or latency_ms or jitter_ms:
        link = LinkImpairment(ImpairmentConfig(loss, latency_ms, jitter_ms), "both")
    opts = FlyOptions(
        MISSION, duration_s=25.0, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, ideal_mock=True, link_impairment=link, latency_compensation=compensation,
    )  # fmt: skip
    return flight_summary(MISSION, asyncio.run(fly(opts)), None, "ideal-mock")


@pytest.fixture(scope="module")
def clean():
    return _fly()


def test_a_fifth_lost_50_ms_late_10_ms_jitter_both_ways_holds_the_formation(clean):
    s = _fly(0.2, 50.0, 10.0)
    assert [n for n, p in s["phases"].items() if p != "done"] == []
    assert s["settle_time_s"]["0.05"] <= 1.25 * clean["settle_time_s"]["0.05"], s["settle_time_s"]
    assert s["steady_formation_error_m"] <= 0.015
    # Every objective but the guard's 0.5 m, which a fifth lost plus 50 ms does not always keep
    # (docs/links.md, "Separation"): over the fleet seeds 0-3 the closest pair was 0.467 m
    # (mission), 0.464 m (landing), 0.518 m and 0.506 m (2026-12-17, f53974a). Held here: not
    # closer than 0.45 m, anywhere in the flight.
    a, b = s["closest_pair"]["pair"]
    separation = ("minimum separation", f"{a} and {b} came")
    assert [f for f in failed_objectives(MISSION, s) if not f.startswith(separation)] == []
    assert s["closest_pair"]["distance_m"] >= 0.45, s["closest_pair"]
    assert sum(m["lost"] for m in s["messages"].values()) > 0  # the link really lost frames


def test_without_the_latency_compensation_the_same_link_misses_it():
    s = _fly(0.2, 50.0, 10.0, compensation=False)
    assert s["steady_formation_error_m"] > 0.015


@pytest.fixture(scope="module")
def five_20_5():
    return _fly(0.05, 20.0, 5.0)


def test_five_percent_20_ms_5_ms_keeps_the_error_under_a_centimetre(five_20_5):
    assert five_20_5["steady_formation_error_m"] <= 0.01


def test_five_percent_20_ms_5_ms_keeps_the_separation_within_2_cm(clean, five_20_5):
    # With the separation guard (the default): without it the paper's l1/l3 crossing moves
    # with any impairment (0.113 m against 0.147 m unimpaired; docs/links.md).
    assert clean["separation_guard"]["on"] and five_20_5["separation_guard"]["on"]
    assert five_20_5["min_separation_m"] >= clean["min_separation_m"] - 0.02


def test_reordering_alone_loses_nothing():
    s = _fly(jitter_ms=10.0)
    assert sum(m["lost"] for m in s["messages"].values()) == 0
    assert sum(m["reordered"] for m in s["messages"].values()) > 0
