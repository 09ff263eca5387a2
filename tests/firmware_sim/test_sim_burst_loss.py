"""The loss models alone: long-run loss rate and mean burst length over many seeded draws."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_sim.config import ImpairmentConfig
from firmware_sim.mavlink.burst_loss import GilbertElliott, IndependentLoss, loss_model

N = 200_000


def _losses(model: GilbertElliott | IndependentLoss, n: int = N) -> list[bool]:
    return [model.lost() for _ in range(n)]


def _burst_lengths(losses: list[bool]) -> list[int]:
    """Lengths of the runs of consecutive losses."""
    runs, run = [], 0
    for lost in losses:
        if lost:
            run += 1
        elif run:
            runs.append(run)
            run = 0
    return runs + ([run] if run else [])


@pytest.mark.parametrize(("loss", "burst_len"), [(0.05, 3.0), (0.2, 10.0), (0.6, 4.0)])
def test_gilbert_elliott_gives_the_asked_loss_rate_and_mean_burst_length(
    loss: float, burst_len: float
) -> None:
    model = GilbertElliott.of_rate(loss, burst_len, np.random.default_rng(11))
    losses = _losses(model)
    bursts = _burst_lengths(losses)
    assert sum(losses) / N == pytest.approx(loss, abs=0.1 * loss)
    assert np.mean(bursts) == pytest.approx(burst_len, rel=0.06)


def test_independent_losses_have_the_geometric_burst_length_of_their_rate() -> None:
    losses = _losses(IndependentLoss(0.3, np.random.default_rng(5)))
    assert sum(losses) / N == pytest.approx(0.3, abs=0.005)
    assert np.mean(_burst_lengths(losses)) == pytest.approx(1 / (1 - 0.3), rel=0.02)


def test_bursts_are_what_sets_the_two_models_apart_at_the_same_rate() -> None:
    """Same rate, bursts of 8: runs of 5 lost datagrams in a row (100 ms of a 50 Hz stream)
    are far commoner than independent losses would make them."""

    def long_runs(losses: list[bool]) -> int:
        return sum(1 for b in _burst_lengths(losses) if b >= 5)

    bursty = _losses(GilbertElliott.of_rate(0.1, 8.0, np.random.default_rng(2)))
    independent = _losses(IndependentLoss(0.1, np.random.default_rng(2)))
    assert long_runs(bursty) > 50 * max(long_runs(independent), 1)


def test_the_general_chain_follows_its_stationary_loss_rate() -> None:
    p_gb, p_bg, loss_good, loss_bad = 0.02, 0.25, 0.01, 0.7
    losses = _losses(GilbertElliott(p_gb, p_bg, loss_good, loss_bad, np.random.default_rng(3)))
    expected = (p_gb * loss_bad + p_bg * loss_good) / (p_gb + p_bg)
    assert sum(losses) / N == pytest.approx(expected, rel=0.05)


def test_the_config_picks_the_model_and_a_seed_replays_it() -> None:
    rng = np.random.default_rng
    assert loss_model(ImpairmentConfig(), rng(0)) is None
    assert isinstance(loss_model(ImpairmentConfig(loss_prob=0.1), rng(0)), IndependentLoss)
    bursty = ImpairmentConfig(loss_prob=0.1, burst_len=4.0)
    assert isinstance(loss_model(bursty, rng(0)), GilbertElliott)
    first, again, other = (_losses(loss_model(bursty, rng(s)), 5000) for s in (7, 7, 8))  # type: ignore[arg-type]
    assert first == again and first != other
