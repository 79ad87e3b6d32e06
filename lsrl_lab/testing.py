"""Test hooks, kept out of the library's code paths: `LSRL_FAULT` makes chosen runs fail mid-way.

LSRL_FAULT="<run-name part>@<n>[:kill]": in matching runs the env raises once this process has taken n env
steps; with ":kill" the process SIGKILLs itself instead (a lost worker). The count is the process's own,
so a run resumed from a checkpoint less than n steps before its end finishes. The variable reaches pool
workers through the environment and Ray tasks with the task (cluster.py). tests/test_checkpoints.py,
tests/test_batches.py and tests/test_cluster.py use it.
"""

from __future__ import annotations

import os
import signal

FAULT = "LSRL_FAULT"


class _FaultAt:
    """An env that raises (or kills its process) at the n-th env step this process takes."""

    def __init__(self, env, step: int, kill: bool):
        self.env, self.step_at, self.kill, self.steps = env, step, kill, 0

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step(self, action):
        self.steps += 1
        if self.steps >= self.step_at:
            if self.kill:
                os.kill(os.getpid(), signal.SIGKILL)
            raise RuntimeError(f"fault injected by LSRL_FAULT at env step {self.steps}")
        return self.env.step(action)


def with_fault(env, name: str):
    """`env`, or a faulty wrapper of it when LSRL_FAULT names this run (`name`: its run folder name)."""
    spec = os.environ.get(FAULT, "")
    spec, kill = (spec[:-5], True) if spec.endswith(":kill") else (spec, False)
    part, _, step = spec.rpartition("@")
    if not spec or part not in name or not step.isdigit():
        return env
    return _FaultAt(env, int(step), kill)
