"""The seeded impairment queue alone, on simulated time, and its config."""

from __future__ import annotations

import math

import pytest

from firmware_sim.config import ImpairmentConfig, LinkImpairment, VehicleConfig
from firmware_sim.impairment_config import ImpairmentError, link_impairment
from firmware_sim.mavlink.impairments import REORDER_HOLD_MAX_US, ImpairedQueue


def _run(config: ImpairmentConfig, seed: tuple[int, ...], n: int = 2000) -> list[tuple[int, bytes]]:
    outbox: ImpairedQueue[bytes] = ImpairedQueue(config, seed)
    out = []
    for k in range(n):
        now = k * 1000
        out += [(now, d) for d in outbox.push(k.to_bytes(4, "little"), now)]
        out += [(now, d) for d in outbox.release(now)]
    return out


def test_clean_link_passes_everything_at_once() -> None:
    sent = _run(ImpairmentConfig(), (0, 0, 0), 100)
    assert [d for _, d in sent] == [k.to_bytes(4, "little") for k in range(100)]
    assert all(now == int.from_bytes(d, "little") * 1000 for now, d in sent)


def test_latency_and_jitter_bound_the_delay_and_may_reorder() -> None:
    sent = _run(ImpairmentConfig(latency_ms=20, jitter_ms=10), (1, 0, 0))
    delays = [now - int.from_bytes(d, "little") * 1000 for now, d in sent]
    assert min(delays) >= 20_000 and max(delays) <= 30_000
    order = [int.from_bytes(d, "little") for _, d in sent]
    assert order != sorted(order)  # jitter larger than the send interval reorders


def test_loss_and_duplication_follow_their_probabilities_and_the_seed() -> None:
    config = ImpairmentConfig(loss_prob=0.2, duplicate_prob=0.1)
    first, again, other = (_run(config, seed) for seed in ((3, 1, 0), (3, 1, 0), (3, 2, 0)))
    assert first == again and first != other
    received = [int.from_bytes(d, "little") for _, d in first]
    unique = set(received)
    assert abs(len(unique) / 2000 - 0.8) < 0.04
    assert abs((len(received) - len(unique)) / len(unique) - 0.1) < 0.03


def _numbers(sent: list[tuple[int, bytes]]) -> list[int]:
    return [int.from_bytes(d, "little") for _, d in sent]


def test_reordering_swaps_a_datagram_with_the_next_and_loses_nothing() -> None:
    order = _numbers(_run(ImpairmentConfig(reorder_prob=0.2), (4, 0, 0)))
    assert sorted(order) == list(range(2000))
    moved = [k for k, n in enumerate(order) if n != k]
    assert all(order[k] == k + 1 and order[k + 1] == k for k in moved[::2])  # adjacent swaps only
    assert abs(len(moved) / 2 / 2000 - 0.2 / 1.2) < 0.03  # one held back per 1/p + 1 datagrams


def test_a_held_back_datagram_with_nothing_after_it_goes_at_its_deadline() -> None:
    queue: ImpairedQueue[bytes] = ImpairedQueue(ImpairmentConfig(reorder_prob=1.0), (0, 0, 0))
    assert queue.push(b"a", 0) == []
    assert queue.next_release_us == REORDER_HOLD_MAX_US and queue.pending_count == 1
    assert queue.release(REORDER_HOLD_MAX_US - 1) == []
    assert queue.release(REORDER_HOLD_MAX_US) == [b"a"]
    assert queue.push(b"b", 200_000) == [] and queue.push(b"c", 200_010) == [b"c", b"b"]
    assert not queue.pending


def test_an_outage_loses_everything_in_its_window_and_nothing_outside() -> None:
    sent = _run(ImpairmentConfig(outages_s=((0.5, 1.2),)), (0, 0, 0))
    assert _numbers(sent) == [*range(500), *range(1200, 2000)]


def test_burst_loss_through_the_queue_keeps_its_rate_and_run_length() -> None:
    numbers = set(_numbers(_run(ImpairmentConfig(loss_prob=0.1, burst_len=5.0), (9, 0, 0, 1), 50_000)))
    lost = [k not in numbers for k in range(50_000)]
    runs = "".join("x" if x else "." for x in lost).split(".")
    bursts = [len(r) for r in runs if r]
    assert abs(sum(lost) / 50_000 - 0.1) < 0.015
    assert abs(sum(bursts) / len(bursts) - 5.0) < 0.5


def test_each_kind_of_draw_has_its_own_stream() -> None:
    """Adding jitter, duplication and reordering to a lossy link loses the same datagrams."""

    def delivered(config: ImpairmentConfig, seed: tuple[int, ...]) -> set[int]:
        return {k for k in _numbers(_run(config, seed)) if k < 1900}  # the last may still wait

    plain = delivered(ImpairmentConfig(loss_prob=0.2), (3, 1, 0, 0))
    busy = ImpairmentConfig(loss_prob=0.2, jitter_ms=5, duplicate_prob=0.3, reorder_prob=0.1)
    assert delivered(busy, (3, 1, 0, 0)) == plain
    assert delivered(ImpairmentConfig(loss_prob=0.2), (3, 1, 0, 1)) != plain  # the direction


@pytest.mark.parametrize(
    ("fields", "key"),
    [
        ({"loss_prob": 1.0}, "loss_prob"),
        ({"loss_prob": -0.1}, "loss_prob"),
        ({"loss_prob": math.nan}, "loss_prob"),
        ({"latency_ms": -1.0}, "latency_ms"),
        ({"jitter_ms": math.inf}, "jitter_ms"),
        ({"duplicate_prob": 1.5}, "duplicate_prob"),
        ({"reorder_prob": -1.0}, "reorder_prob"),
        ({"burst_len": 0.5}, "burst_len"),
        ({"loss_prob": 0.9, "burst_len": 2.0}, "burst_len"),  # bursts of 2 cannot make 90 %
        ({"outages_s": ((2.0, 1.0),)}, "outages_s"),
    ],
)
def test_bad_values_are_refused_naming_the_field(fields: dict[str, object], key: str) -> None:
    with pytest.raises(ImpairmentError) as err:
        ImpairmentConfig(**fields)  # type: ignore[arg-type]
    assert err.value.key == key and str(err.value).startswith(f"{key}: expected")


def test_a_link_impairment_goes_where_its_direction_says() -> None:
    lossy = ImpairmentConfig(loss_prob=0.1)
    vehicle = VehicleConfig()
    down, up, both = (LinkImpairment(lossy, d).applied_to(vehicle) for d in ("down", "up", "both"))
    assert (down.impairment, down.uplink_impairment) == (lossy, ImpairmentConfig())
    assert (up.impairment, up.uplink_impairment) == (ImpairmentConfig(), lossy)
    assert (both.impairment, both.uplink_impairment) == (lossy, lossy)
    assert link_impairment("up", latency_ms=5.0) == LinkImpairment(ImpairmentConfig(latency_ms=5.0), "up")
    assert link_impairment(None) is None and link_impairment("up") is None
    with pytest.raises(ImpairmentError, match="direction"):
        link_impairment("sideways", loss=0.1)
    assert LinkImpairment(lossy, "up").describe() == "up: loss_prob=0.1"
