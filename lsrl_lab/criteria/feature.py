"""Feature-based switching: deploy when sim(B) <= sigma_f (Sec. 4.3, Eqs. 3-4, Alg. 2).

sim(B) is the mean cosine similarity of f_dep(x) and f_onl(x) over a batch of recent states; by default
it is checked only at episode resets, with a forced deployment after long episodes (reset-checking).
The paper's inclusive <= is used; the authors' code used a strict <, and its released Atari script
checked every 32 env steps (check="periodic"). The authors' SAC code (MuJoCo `f90`) checked 256 states
of the whole replay at every env step with no forcing: check="periodic", check_every=1, batch_size=256,
draw="replay". Their GYMIC sigma_f = 0.97 script also kept switches 10,000 checks apart (min_checks).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ..errors import is_count, require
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
    min_checks: int = 0
    """Due checks (after an update) passed over without computing sim(B): the first min_checks of the run
    and the first min_checks - 1 after every switch, so two switches are at least min_checks checks apart
    (0: none). The authors' only GYMIC sigma_f = 0.97 script used 10,000 with a check after every update
    (here check="periodic", check_every=4: at least 40,000 env steps between switches)."""

    def __post_init__(self):
        super().__post_init__()
        require(0.0 <= self.sigma_f <= 1.0, f"sigma_f must lie in [0, 1], got {self.sigma_f} "
                                             f"(a cosine similarity; the paper uses 0.97 to 0.98)")
        require(self.layer in FEATURE_LAYERS, f"layer must be one of {FEATURE_LAYERS}, got {self.layer!r}")
        require(is_count(self.min_checks, 0), f"min_checks must be an integer >= 0 checks (0: none), "
                                              f"got {self.min_checks!r}")
        self._checks = 0

    def skip_check(self) -> bool:
        if self._checks >= self.min_checks:
            return False
        self._checks += 1  # the authors' counter (agent.py, dqn-feature-min)
        return True

    def on_switch(self, step: int) -> None:
        self._checks = 1  # the check that switched counts as the first of the next interval

    def state_dict(self) -> dict:
        return {**super().state_dict(), "checks": self._checks}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self._checks = int(state.get("checks", 0))

    @property
    def deployed_layer(self) -> str:
        return self.layer

    def statistic(self, states) -> float:
        return feature_similarity(self.view, states, self.layer)

    def triggered(self, value: float) -> bool:
        return value <= self.sigma_f
