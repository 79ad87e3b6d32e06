"""The six switching criteria of Algorithm 2, behind one registry (paper Sec. 4; SPEC §2).

    from lsrl_lab import criteria
    criteria.make("feature", sigma_f=0.97)   # names: none, fix, policy, feature, visitation, info

Taught in notebooks/01_low_switching_cost_rl.
"""

from . import none, fix, policy, feature, visitation, info  # noqa: F401  (registers in paper order)
from .base import BatchCriterion, Criterion, Decision, StepInfo
from .registry import available, get, make, parameters, register

__all__ = ["Criterion", "BatchCriterion", "Decision", "StepInfo", "available", "get", "make",
           "parameters", "register"]
