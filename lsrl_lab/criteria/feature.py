"""Feature-based switching: deploy when sim(B) <= sigma_f (Sec. 4.3, Eqs. 3-4, Alg. 2).

sim(B) is the mean cosine similarity of f_dep(x) and f_onl(x) over a batch of recent states; by default
it is checked only at episode resets, with a forced deployment after long episodes (reset-checking).
The paper's inclusive <= is used; the authors' code used a strict <, and its released Atari script
checked every 32 env steps (check="periodic").
"""

from __future__ import annotations

from dataclasses import dataclass

from ..agents.networks import FEATURE_LAYERS
from .base import BatchCriterion, require
from .functional import batch_similarity
from .registry import register


@register
@dataclass
class Feature(BatchCriterion):
    """Cosine similarity of the two networks' features (GYMIC 0.97, Atari 0.98, MuJoCo 0.90)."""

    name = "feature"
    adaptive = True
    sigma_f: float = 0.97
    """Similarity threshold in [0, 1]: deploy when sim(B) <= sigma_f."""
    layer: str = "encoder"
    """Which features: "encoder" (the authors' code) or "hidden" (the paper's final hidden layer)."""

    def __post_init__(self):
        super().__post_init__()
        require(0.0 <= self.sigma_f <= 1.0, f"sigma_f must lie in [0, 1], got {self.sigma_f}")
        require(self.layer in FEATURE_LAYERS, f"layer must be one of {FEATURE_LAYERS}, got {self.layer!r}")

    def statistic(self, states) -> float:
        return batch_similarity(self.agent.features("deployed", states, self.layer),
                                self.agent.features("online", states, self.layer))

    def triggered(self, value: float) -> bool:
        return value <= self.sigma_f
