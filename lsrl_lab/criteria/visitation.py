"""Visitation-based switching: deploy when n(phi(x_k), a_k) reaches 1, eta, eta^2, ... (Sec. 4.4, Alg. 2).

phi(x) = sign(A g(x)) with k = 32 hyperplanes (Bai et al. 2019's doubling, on hashed states). For
continuous actions [x; a] is hashed jointly with its own projection (the authors' SAC code).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import is_count, require
from ..hashing import CountTable, SimHash
from .base import Criterion, Decision, StepInfo
from .functional import is_power_of
from .registry import register


@register
@dataclass
class Visitation(Criterion):
    """Counts hashed state-action pairs; the count after incrementing is the statistic."""

    name = "visitation"
    label = "Visitation"
    order = 4
    color = "#2ca02c"
    hash_dim: int = 32
    """k, bits of the SimHash of the state."""
    eta: int = 2
    """Base of the exponential trigger: counts 1, eta, eta^2, ... switch."""

    def __post_init__(self):
        require(is_count(self.hash_dim) and self.hash_dim <= 63, f"hash_dim must be between 1 and 63 bits, got {self.hash_dim}")
        require(is_count(self.eta, 2), f"eta must be an integer >= 2, got {self.eta}")

    def bind(self, view, rng) -> None:
        super().bind(view, rng)
        self.joint = view.action_kind == "continuous"
        self.hash = SimHash(view.obs_dim + (view.action_dim if self.joint else 0), self.hash_dim, rng)
        self.counts = CountTable()

    def key(self, obs, action):
        if not self.joint:
            return self.hash.key(obs), int(action)
        return self.hash.key(np.concatenate([np.ravel(obs), np.ravel(action)]))

    def state_dict(self) -> dict:
        return {"counts": self.counts.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.counts.load_state_dict(state["counts"])

    def decide(self, t: StepInfo) -> Decision:
        n = self.counts.visit(self.key(t.obs, t.action))
        return Decision(is_power_of(n, self.eta), statistic=float(n))
