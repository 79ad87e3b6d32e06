"""FIX_n, the non-adaptive criterion: deploy when k mod n == 0 (Sec. 4.1, Alg. 2)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import is_count, require
from .base import NO_SWITCH, Criterion, Decision, StepInfo
from .registry import register


@register
@dataclass
class Fix(Criterion):
    """Switch every n env steps (the authors' older code counted n in updates; we count env steps)."""

    name = "fix"
    label = "FIX"
    order = 1
    color = "#1f77b4"
    n: int = 1000
    """Switching interval, in env steps."""

    def __post_init__(self):
        require(is_count(self.n), f"n must be a positive integer number of env steps, got {self.n!r} (e.g. n=1000)")

    @classmethod
    def display_label(cls, params) -> str:
        return f"FIX_{params.get('n', cls.n)}"

    def decide(self, t: StepInfo) -> Decision:
        return Decision(True) if t.step % self.n == 0 else NO_SWITCH
