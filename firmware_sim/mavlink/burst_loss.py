"""Which datagrams a link loses: independently, or in bursts (Gilbert–Elliott).

Real links lose datagrams in runs (a fade, a full queue), which hurts a 50 Hz setpoint stream far
more than the same loss rate spread out: PX4's offboard failsafe only fires when a second of them
goes missing in a row. Each model draws from its own seeded generator, once per datagram.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from firmware_sim.impairment_config import ImpairmentConfig


class LossModel(Protocol):
    def lost(self) -> bool:
        """Whether the next datagram is lost (advances the model by one datagram)."""
        ...


class IndependentLoss:
    def __init__(self, loss_prob: float, rng: np.random.Generator) -> None:
        self.loss_prob = loss_prob
        self._rng = rng

    def lost(self) -> bool:
        return self._rng.random() < self.loss_prob


class GilbertElliott:
    """A two-state Markov chain stepped once per datagram.

    In the good state a datagram is lost with `loss_good`, in the bad state with `loss_bad`; after
    each datagram the chain moves good → bad with `p_good_to_bad` and bad → good with
    `p_bad_to_good`. A bad spell lasts 1 / p_bad_to_good datagrams on average, and the long-run
    loss rate is (p_gb·loss_bad + p_bg·loss_good) / (p_gb + p_bg). The chain starts in its
    stationary distribution, so the first datagrams are no different from the later ones.
    """

    def __init__(
        self,
        p_good_to_bad: float,
        p_bad_to_good: float,
        loss_good: float,
        loss_bad: float,
        rng: np.random.Generator,
    ) -> None:
        if not (0.0 < p_good_to_bad <= 1.0 and 0.0 < p_bad_to_good <= 1.0):
            raise ValueError("Gilbert-Elliott transition probabilities must be in (0, 1]")
        self.p_good_to_bad, self.p_bad_to_good = p_good_to_bad, p_bad_to_good
        self.loss_good, self.loss_bad = loss_good, loss_bad
        self._rng = rng
        self.bad = rng.random() < p_good_to_bad / (p_good_to_bad + p_bad_to_good)

    @classmethod
    def of_rate(cls, loss_prob: float, burst_len: float, rng: np.random.Generator) -> GilbertElliott:
        """Gilbert's special case, which users can reason about: every datagram is lost in the
        bad state and none in the good one, so bursts are the bad spells (mean `burst_len`) and
        the bad state's share of time is `loss_prob`."""
        p_bad_to_good = 1.0 / burst_len
        p_good_to_bad = loss_prob * p_bad_to_good / (1.0 - loss_prob)
        return cls(p_good_to_bad, p_bad_to_good, 0.0, 1.0, rng)

    def lost(self) -> bool:
        loss = self.loss_bad if self.bad else self.loss_good
        # Gilbert's case (0 and 1) needs no draw for the loss itself.
        lost = loss >= 1.0 or (loss > 0.0 and self._rng.random() < loss)
        if self._rng.random() < (self.p_bad_to_good if self.bad else self.p_good_to_bad):
            self.bad = not self.bad
        return lost


def loss_model(config: ImpairmentConfig, rng: np.random.Generator) -> LossModel | None:
    """The model `config` asks for; None when it loses nothing."""
    if not config.loss_prob:
        return None
    if config.burst_len == 1.0:
        return IndependentLoss(config.loss_prob, rng)
    return GilbertElliott.of_rate(config.loss_prob, config.burst_len, rng)
