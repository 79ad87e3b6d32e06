""""None": the unconstrained baseline, deployed kept in sync with online (= FIX_1, Sec. 4.1)."""

from __future__ import annotations

from dataclasses import dataclass

from .base import Criterion, Decision, StepInfo
from .registry import register


@register
@dataclass
class NoneCriterion(Criterion):
    """Deploy at every env step; the loop counts only steps after an update, so it costs one switch per update."""

    name = "none"
    label = "None"
    order = 0
    color = "#444444"

    def decide(self, t: StepInfo) -> Decision:
        return Decision(True)
