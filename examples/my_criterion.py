"""A criterion of your own, in one file: `lsrl-lab lab examples/my_criterion.py --dry-run` plans it at the
shipped GYMIC runs' settings, and without --dry-run trains it and places it in their Table 1 row.

Doubling deploys after `first` gradient updates, then waits twice as many updates as the previous gap
each time (the doubling schedule of low-switching-cost theory): about log2(updates / first) switches in
a run, whatever the agent learns. Copy this file, rename the class and its `name`, and change `decide`.
"""

from dataclasses import dataclass

from lsrl_lab.criteria.base import NO_SWITCH, Criterion, Decision, StepInfo
from lsrl_lab.errors import is_count, require


@dataclass
class Doubling(Criterion):
    """Deploy when the updates since the last deployment reach the gap; the gap doubles at every switch."""

    name = "doubling"       # the registry name: --criteria, run folders, the table's rows
    label = "Doubling"      # the name in legends
    order = 6               # the place in the tables: after the paper's six (None 0 .. Info 5)
    color = "#8c564b"
    first: int = 100
    """Updates before the first deployment; each later gap is twice the one before."""

    def __post_init__(self):
        require(is_count(self.first), f"first must be a positive integer number of updates, got {self.first!r}")
        self._gap = self.first

    def decide(self, t: StepInfo) -> Decision:
        if t.updates_since_deploy < self._gap:
            return NO_SWITCH
        return Decision(True, statistic=float(t.updates_since_deploy))

    def on_switch(self, step: int) -> None:
        self._gap *= 2

    def state_dict(self) -> dict:  # a checkpointed run resumes with the gap it had reached
        return {"gap": self._gap}

    def load_state_dict(self, state: dict) -> None:
        self._gap = int(state["gap"])
