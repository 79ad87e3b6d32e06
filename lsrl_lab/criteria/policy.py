"""Policy-based switching: deploy when delta(pi_onl, pi_dep) on a batch B >= sigma_p (Sec. 4.2, Alg. 2).

delta is the agent's own policy difference: the fraction of mismatched greedy actions for discrete
actions, the mean per-dimension KL(pi_onl || pi_dep) of the pre-tanh Gaussians for SAC. The paper's
inclusive >= is used; the authors' code used a strict >.
"""

from __future__ import annotations

from dataclasses import dataclass

from .base import BatchCriterion, require
from .registry import register


@register
@dataclass
class Policy(BatchCriterion):
    """Mismatch ratio (or KL) of the deployed and online policies, checked every 32 env steps by default."""

    name = "policy"
    adaptive = True
    sigma_p: float = 0.5
    """Threshold on delta: a mismatch ratio in [0, 1] (discrete) or a KL in nats (continuous; 1.5)."""
    check: str = "periodic"
    """When to compute delta: "periodic" (every check_every env steps, the default) or "reset"."""

    def __post_init__(self):
        super().__post_init__()
        require(self.sigma_p >= 0, f"sigma_p must be >= 0, got {self.sigma_p}")

    def bind(self, agent, rng) -> None:
        super().bind(agent, rng)
        require(not agent.discrete or self.sigma_p <= 1,
                f"sigma_p is a mismatch ratio for discrete actions and must lie in [0, 1], got {self.sigma_p}")

    def statistic(self, states) -> float:
        return self.agent.policy_difference(states)

    def triggered(self, value: float) -> bool:
        return value >= self.sigma_p
