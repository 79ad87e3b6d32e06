""""None": the unconstrained baseline, deployed kept in sync with online (= FIX_1, Sec. 4.1).

With `probe_every` > 0 it also records the Fig. 2 diagnostic (Sec. 5.3) as the run goes: right before a
deployment the two networks differ by exactly one update, so every `probe_every`-th update it measures,
on a batch of recent states, the action difference (the policy criterion's statistic) and the feature
similarity sim(B) (Eq. 4, the feature criterion's). It draws that batch from its own generator and only
reads the networks, so a probed run trains exactly like an unprobed one. The record is saved in the run
folder (records.npz, "update_differences") and read by `diagnostics.update_differences`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import is_count, require
from .base import Criterion, Decision, StepInfo
from .feature import feature_similarity
from .policy import policy_difference
from .registry import register

UPDATE_DIFFERENCES = "update_differences"
"""The record's name in a run's `records`: rows of (env step, action difference, feature similarity)."""


@register
@dataclass
class NoneCriterion(Criterion):
    """Deploy at every env step; the loop counts only steps after an update, so it costs one switch per update."""

    name = "none"
    label = "None"
    order = 0
    color = "#444444"

    probe_every: int = 0
    """Record Fig. 2's two statistics at every `probe_every`-th update (0: no record)."""
    probe_batch: int = 512
    """States per measurement, drawn from the most recent `probe_recent` transitions (as the criteria do)."""
    probe_recent: int = 10_000

    def __post_init__(self):
        self._probed, self._records = 0, []
        require(is_count(self.probe_every, 0), f"probe_every must be an integer >= 0, got {self.probe_every!r}")
        for name in ("probe_batch", "probe_recent"):
            require(is_count(getattr(self, name)), f"{name} must be a positive integer, got {getattr(self, name)!r}")

    def decide(self, t: StepInfo) -> Decision:
        if self.probe_every and t.updates_since_deploy > 0:
            self._probed += 1
            if self._probed % self.probe_every == 0:
                states = self.view.recent_states(self.probe_batch, self.probe_recent, self.rng)
                self._records.append((t.step, policy_difference(self.view, states),
                                      feature_similarity(self.view, states)))
        return Decision(True)

    def records(self) -> dict[str, np.ndarray]:
        if not self.probe_every:
            return {}
        return {UPDATE_DIFFERENCES: np.array(self._records, dtype=np.float64).reshape(-1, 3)}

    def state_dict(self) -> dict:
        return {"probed": self._probed, **self.records()} if self.probe_every else {}

    def load_state_dict(self, state: dict) -> None:
        if self.probe_every:
            self._probed = int(state["probed"])
            self._records = [tuple(r) for r in np.asarray(state[UPDATE_DIFFERENCES]).tolist()]
