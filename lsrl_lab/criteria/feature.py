"""Feature-based switching: deploy when sim(B) <= sigma_f (Sec. 4.3, Eqs. 3-4, Alg. 2).

sim(B) is the mean cosine similarity of f_dep(x) and f_onl(x) over a batch of recent states; by default
it is checked only at episode resets, with a forced deployment after long episodes (reset-checking).
The paper's inclusive <= is used; the authors' code used a strict <, and its released Atari script
checked every 32 env steps (check="periodic").
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ..errors import require
from ..interface import FEATURE_LAYERS, CriterionView
from .base import BatchCriterion, Threshold
from .functional import batch_similarity
from .registry import register


def feature_similarity(view: CriterionView, states: torch.Tensor, layer: str = "encoder") -> float:
    """sim(B) of Eq. 4: the mean cosine similarity of f_dep(x) and f_onl(x) over the batch."""
    return batch_similarity(view.outputs("deployed", states, layer), view.outputs("online", states, layer))


@register
@dataclass
class Feature(BatchCriterion):
    """Cosine similarity of the two networks' features (GYMIC 0.97, Atari 0.98, MuJoCo 0.90)."""

    name = "feature"
    label = "Feature"
    order = 3
    color = "#d62728"
    threshold = Threshold("le", "sigma_f")
    defaults = {"gymic": {"sigma_f": 0.97}, "atari": {"sigma_f": 0.98}, "mujoco": {"sigma_f": 0.90}}
    sigma_f: float = 0.97
    """Similarity threshold in [0, 1]: deploy when sim(B) <= sigma_f."""
    layer: str = "encoder"
    """Which features: "encoder" (the authors' code) or "hidden" (the paper's final hidden layer)."""

    def __post_init__(self):
        super().__post_init__()
        require(0.0 <= self.sigma_f <= 1.0, f"sigma_f must lie in [0, 1], got {self.sigma_f} "
                                             f"(a cosine similarity; the paper uses 0.97 to 0.98)")
        require(self.layer in FEATURE_LAYERS, f"layer must be one of {FEATURE_LAYERS}, got {self.layer!r}")

    def statistic(self, states) -> float:
        return feature_similarity(self.view, states, self.layer)

    def triggered(self, value: float) -> bool:
        return value <= self.sigma_f
