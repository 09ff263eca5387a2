"""The seeded impairment queue alone, on simulated time."""

from __future__ import annotations

from firmware_sim.config import ImpairmentConfig
from firmware_sim.mavlink.impairments import ImpairedOutbox


def _run(config: ImpairmentConfig, seed: tuple[int, ...], n: int = 2000) -> list[tuple[int, bytes]]:
    outbox = ImpairedOutbox(config, seed)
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
