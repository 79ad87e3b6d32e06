"""Visitation-based switching: deploy when n(phi(x_k), a_k) reaches 1, eta, eta^2, ... (Sec. 4.4, Alg. 2).

phi(x) = sign(A g(x)) with k = 32 hyperplanes (Bai et al. 2019's doubling, on hashed states). For
continuous actions [x; a] is hashed jointly with its own projection (the authors' SAC code). Where the
paper is silent the authors' code decides: counting starts at the first learning step, and a trigger
that comes while the online net has not changed since the last deployment waits for the next update
(warmup_counts=True and hold=False give the other forms). The Rainbow code also stopped counting while
such a trigger waited (pause_pending=True); the SAC code counted from the first env step and deployed
at any trigger after its warm-up (warmup_counts=True, hold=False: Eq. 1 ignores a trigger with no update).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import is_count, require
from ..hashing import CountTable, SimHash
from .base import NO_SWITCH, Criterion, Decision, StepInfo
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
    warmup_counts: bool = False
    """Count visits during the warm-up too (False: from the first learning step, as the authors' code)."""
    hold: bool = True
    """Keep a trigger that comes with no update since the last deployment until the next update (the
    authors' code); False drops it."""
    pause_pending: bool = False
    """While a held trigger waits for the next update, count no visits (the Rainbow code, which hashed
    without counting then); False counts every visit. Needs hold=True."""

    def __post_init__(self):
        require(is_count(self.hash_dim) and self.hash_dim <= 63,
                f"hash_dim must be between 1 and 63 bits, got {self.hash_dim}")
        require(is_count(self.eta, 2), f"eta must be an integer >= 2, got {self.eta}")
        require(self.hold or not self.pause_pending,
                "pause_pending=True pauses counting while a held trigger waits, so it needs hold=True")

    def bind(self, view, rng) -> None:
        super().bind(view, rng)
        self.joint = view.action_kind == "continuous"
        self.hash = SimHash(view.obs_dim + (view.action_dim if self.joint else 0), self.hash_dim, rng)
        self.counts = CountTable()
        self._learning = self._pending = False

    def key(self, obs, action):
        if not self.joint:
            return self.hash.key(obs), int(action)
        return self.hash.key(np.concatenate([np.ravel(obs), np.ravel(action)]))

    def state_dict(self) -> dict:
        return {"counts": self.counts.state_dict(), "learning": self._learning, "pending": self._pending}

    def load_state_dict(self, state: dict) -> None:
        self.counts.load_state_dict(state["counts"])
        self._learning, self._pending = bool(state["learning"]), bool(state["pending"])

    def decide(self, t: StepInfo) -> Decision:
        self._learning |= t.updates_since_deploy > 0  # the first update: learning has started
        if not (self._learning or self.warmup_counts):
            return NO_SWITCH
        if self.pause_pending and self._pending:  # the Rainbow code: no count while a trigger waits
            self._pending = t.updates_since_deploy == 0
            return Decision(not self._pending)
        n = self.counts.visit(self.key(t.obs, t.action))
        fire = is_power_of(n, self.eta) or self._pending
        self._pending = self.hold and fire and t.updates_since_deploy == 0
        return Decision(fire and not self._pending, statistic=float(n))
