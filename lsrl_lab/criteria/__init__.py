"""The six switching criteria of Algorithm 2, behind one registry (paper Sec. 4; docs/protocol.md §2).

    from lsrl_lab import criteria
    criteria.make("feature", sigma_f=0.97)   # names: none, fix, policy, feature, visitation, info

Taught in notebooks/01_low_switching_cost_rl.
"""

from . import feature, fix, info, none, policy, visitation  # noqa: F401  (each registers itself)
from .base import BatchCriterion, Criterion, Decision, StepInfo, Threshold
from .registry import available, get, label, make, parameters, register, row, row_label, row_order, unregister

__all__ = ["Criterion", "BatchCriterion", "Decision", "StepInfo", "Threshold", "available", "get", "label",
           "make", "parameters", "register", "row", "row_label", "row_order", "unregister"]
