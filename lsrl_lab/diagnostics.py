"""The Fig. 2 diagnostic: how much one gradient update changes the policy vs the features (Sec. 5.3).

Under "None" the deployed network is synced with the online one after every update, so right before
each deployment the two differ by exactly one training update. `update_differences(config)` runs the
ordinary loop (Alg. 1) under None with a probe criterion that, before deploying, measures on a batch of
recent states (i) the action difference delta (the policy criterion's statistic: the fraction of
mismatched greedy actions, or the KL for SAC) and (ii) the feature similarity sim(B) (Eq. 4, the
feature criterion's statistic). The paper's observation on Pong: delta fluctuates strongly while
sim(B) stays smooth and close to 1. `plots.plot_update_differences` draws it.
Taught in notebooks/03_atari.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .criteria.base import Criterion, Decision, StepInfo
from .criteria.feature import feature_similarity
from .criteria.policy import policy_difference
from .errors import LsrlError, is_count, require


@dataclass
class UpdateDifferences:
    """One measurement per probed update: env step, action difference, feature similarity."""

    steps: np.ndarray
    action_difference: np.ndarray
    feature_similarity: np.ndarray
    run: object = None
    """The `RunResult` of the None run that was probed."""


@dataclass
class SuccessiveNetworkProbe(Criterion):
    """None (deploy after every update) that first measures the update's effect every `every` updates."""

    name = "none"
    every: int = 1
    """Measure at every `every`-th update (1: all of them)."""
    batch_size: int = 512
    """States per measurement, drawn from the most recent `recent` transitions (as the criteria do)."""
    recent: int = 10_000
    layer: str = "encoder"
    """The feature layer (the feature criterion's default: the encoder output)."""
    records: list = field(default_factory=list, init=False, repr=False)
    _probed: int = field(default=0, init=False, repr=False)

    def __post_init__(self):
        for name in ("every", "batch_size", "recent"):
            require(is_count(getattr(self, name)), f"{name} must be a positive integer, got {getattr(self, name)!r}")

    def decide(self, t: StepInfo) -> Decision:
        if t.updates_since_deploy > 0:
            self._probed += 1
            if self._probed % self.every == 0:
                states = self.view.recent_states(self.batch_size, self.recent, self.rng)
                self.records.append((t.step, policy_difference(self.view, states),
                                     feature_similarity(self.view, states, self.layer)))
        return Decision(True)


def update_differences(config, every: int = 1, batch_size: int = 512, recent: int = 10_000,
                       layer: str = "encoder", progress: bool = True) -> UpdateDifferences:
    """Train `config` (criterion "none") and record Fig. 2's two curves every `every` updates."""
    from .runs import train

    if config.criterion != "none":
        raise LsrlError(f"Fig. 2 is measured under criterion 'none' (deployed synced after every update); "
                        f"got {config.criterion!r}. Build the config with criterion='none'.")
    probe = SuccessiveNetworkProbe(every, batch_size, recent, layer)
    result = train(config, criterion=probe, progress=progress)
    rec = np.array(probe.records, dtype=np.float64).reshape(-1, 3)
    return UpdateDifferences(rec[:, 0].astype(np.int64), rec[:, 1], rec[:, 2], run=result)
