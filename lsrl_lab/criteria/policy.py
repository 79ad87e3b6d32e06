"""Policy-based switching: deploy when delta(pi_onl, pi_dep) on a batch B >= sigma_p (Sec. 4.2, Alg. 2).

delta is computed here from the two networks' raw policy outputs: the fraction of mismatched greedy
actions for discrete actions, the mean per-dimension KL(pi_onl || pi_dep) of the pre-tanh Gaussians for
continuous ones (docs/protocol.md §2). The paper's inclusive >= is used; the authors' code used a strict >.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ..errors import require
from ..interface import POLICY_LAYER, CriterionView
from .base import BatchCriterion, Threshold
from .functional import action_mismatch, gaussian_kl
from .registry import register


def policy_difference(view: CriterionView, states: torch.Tensor) -> float:
    """delta(pi_onl, pi_dep) on a batch of states: greedy-action mismatch, or the mean KL of the Gaussians."""
    deployed = view.outputs("deployed", states, POLICY_LAYER)
    online = view.outputs("online", states, POLICY_LAYER)
    if view.action_kind == "discrete":  # expected Q per action
        return action_mismatch(deployed.argmax(1), online.argmax(1))
    mean_dep, log_std_dep = deployed.chunk(2, dim=-1)  # [mean; log_std] of the pre-tanh Gaussian
    mean_onl, log_std_onl = online.chunk(2, dim=-1)
    return float(gaussian_kl(mean_onl, log_std_onl, mean_dep, log_std_dep).mean())


@register
@dataclass
class Policy(BatchCriterion):
    """Mismatch ratio (or KL) of the deployed and online policies, checked every 32 env steps by default."""

    name = "policy"
    label = "Policy"
    order = 2
    color = "#ff7f0e"
    threshold = Threshold("ge", "sigma_p")
    deployed_layer = POLICY_LAYER
    defaults = {"mujoco": {"sigma_p": 1.5}}  # a KL in nats
    sigma_p: float = 0.5
    """Threshold on delta: a mismatch ratio in [0, 1] (discrete) or a KL in nats (continuous; 1.5)."""
    check: str = "periodic"
    """When to compute delta: "periodic" (every check_every env steps, the default) or "reset"."""

    def __post_init__(self):
        super().__post_init__()
        require(self.sigma_p >= 0, f"sigma_p must be >= 0, got {self.sigma_p}")

    @classmethod
    def check_action_kind(cls, params, action_kind: str) -> None:
        sigma_p = params.get("sigma_p", cls.sigma_p)
        require(action_kind == "continuous" or not isinstance(sigma_p, (int, float)) or sigma_p <= 1,
                f"sigma_p is a mismatch ratio for discrete actions and must lie in [0, 1], got {sigma_p} "
                f"(a KL threshold above 1 fits only the MuJoCo tasks)")

    def bind(self, view, rng) -> None:
        super().bind(view, rng)
        require(view.action_kind == "continuous" or self.sigma_p <= 1,
                f"sigma_p is a mismatch ratio for discrete actions and must lie in [0, 1], got {self.sigma_p}")

    def statistic(self, states) -> float:
        return policy_difference(self.view, states)

    def triggered(self, value: float) -> bool:
        return value >= self.sigma_p
