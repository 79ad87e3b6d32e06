# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Exercise 5 — A silent-bug hunt: a switching cost that looks right
#
# **From the paper:** Algorithm 1 (the deployed policy acts, the online one learns, a switch copies one
# into the other) and Eq. 1, the switching cost: the number of env steps at which the deployed policy changed.
# **Wall time:** about 15 s (two short GYMIC runs).
#
# **Objectives**
# 1. Build the measurement Eq. 1 asks for, instead of trusting the number a loop reports.
# 2. Use it on a run whose logs look fine, and find what it exposes in code that runs without an error.
# 3. Fix it completely: the check below tells a partial fix from a full one.
#
# The run below trains Rainbow on GYMIC under FIX_100 with a hand-written `deploy` (θ_dep ← θ_onl) in
# place of the library's. It runs, its rewards are fine, and its switch log reports one switch per 100
# env steps after the warm-up, as FIX_100 should. Is that its switching cost?

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
TOTAL_STEPS = 600 if LSRL_SMOKE else 1_500  # env steps of each demo run (learning starts at 200)

# %%
import matplotlib.pyplot as plt
import torch
from torch import nn

from lsrl_lab import checks, loop, make_config
from lsrl_lab.criteria import Criterion
from lsrl_lab.envs import make_env
from lsrl_lab.runs import build_agent

torch.set_num_threads(1)  # small networks: one thread is fastest

# %%
def suspect_deploy(deployed: nn.Module, online: nn.Module) -> nn.Module:
    """theta_dep <- theta_onl (Alg. 1, line 7); returns the network that acts from now on."""
    with torch.no_grad():
        for dep, onl in zip(deployed.parameters(), online.parameters()):
            dep.data = onl.data
    return deployed


def run_with(deploy, watcher_factory=None, total_steps: int = TOTAL_STEPS):
    """FIX_100 on GYMIC with the given deploy function; returns (switch log, the watcher or None)."""
    config = make_config(env="gymic", criterion="fix", preset="smoke", n=100, learning_starts=200,
                         total_steps=total_steps, eval_every=total_steps, eval_episodes=1)
    env, eval_env = make_env(config.env), make_env(config.env)
    agent = build_agent(config, env, "cpu")

    def agent_deploy():
        agent.deployed = deploy(agent.deployed, agent.online)

    agent.deploy = agent_deploy  # the loop calls agent.deploy() at every switch
    criterion = config.make_criterion()
    watcher = watcher_factory(criterion, agent) if watcher_factory else None
    out = loop.run(agent, watcher or criterion, env, eval_env, total_steps=total_steps, eval_every=total_steps,
                   eval_episodes=1, seed=config.seed)
    if watcher is not None:
        watcher.look()  # a change at the very last step is seen only after the loop
    return out.switches, watcher


log, _ = run_with(suspect_deploy)
print(f"the switch log: {log.cost} switches, at env steps {log.steps}")

# %% [markdown]
# ## 1. The measurement
#
# Eq. 1 does not count what the loop logs: it counts the env steps at which the deployed policy *changed*.
# Write the two halves of a device that sees that: `snapshot(net)` records everything that makes up the
# network's function now, and `changed(before, net)` says whether the network differs from that record.

# %%
def snapshot(net: nn.Module):
    """A record of the network's whole state, unaffected by anything done to the network later."""
    ### BEGIN SOLUTION
    ### HINT: the state is more than the parameters, and a record must not move when the network does
    return {name: tensor.detach().clone() for name, tensor in net.state_dict().items()}
    ### END SOLUTION


def changed(before, net: nn.Module) -> bool:
    """Whether net's state differs from the record `before`, by however little."""
    ### BEGIN SOLUTION
    ### HINT: compare every tensor, exactly
    now = net.state_dict()
    return any(not torch.equal(tensor, now[name]) for name, tensor in before.items())
    ### END SOLUTION


# %%
checks.check_change_detector(snapshot, changed)

# %% [markdown]
# The device, wrapped around the criterion: at every env step it compares the deployed network with the
# step before (it looks past the criteria's read-only view at the network itself; it is a measuring
# instrument for this exercise, not part of the library).

# %%
class ChangeWatcher(Criterion):
    """Delegates to a criterion; counts the env steps at which the deployed network changed (Eq. 1)."""

    def __init__(self, inner: Criterion, agent):
        self.inner, self.agent, self.changes, self.last = inner, agent, 0, None

    def bind(self, view, rng):
        super().bind(view, rng)
        self.inner.bind(view, rng)

    def look(self):
        if self.last is not None and changed(self.last, self.agent.deployed):
            self.changes += 1
        self.last = snapshot(self.agent.deployed)

    def decide(self, t):
        self.look()
        return self.inner.decide(t)

    def on_switch(self, step):
        self.inner.on_switch(step)


class TimedWatcher(ChangeWatcher):
    """The same device, keeping the env steps of the changes it sees."""

    def __init__(self, inner, agent):
        super().__init__(inner, agent)
        self.steps, self.step = [], 0

    def decide(self, t):
        self.step = t.step
        return super().decide(t)

    def look(self):
        before = self.changes
        super().look()
        if self.changes > before:
            self.steps.append(self.step)


log, watcher = run_with(suspect_deploy, TimedWatcher)
print(f"the switch log: {log.cost} switches; the deployed network changed at {watcher.changes} env steps")
fig, ax = plt.subplots(figsize=(8, 1.8))
ax.eventplot([watcher.steps, log.steps], lineoffsets=[1, 0], linelengths=0.8, colors=["C3", "C0"])
ax.set(yticks=[0, 1], yticklabels=["switch log", "deployed network changed"], xlabel="env step")
plt.show()

# %% [markdown]
# ## 2. The hunt
#
# If the two numbers differ, find out why before you change anything: when exactly does the deployed
# network change (record the steps), what happens at those steps (the loop is in `lsrl_lab/loop.py`),
# and what does `suspect_deploy` leave behind? `id`, `data_ptr()` and a look at both networks after a
# switch will tell you.

# %% [markdown]
# ## 3. The fix
#
# Write `deploy` so that afterwards the deployed network computes exactly what the online one computes
# and nothing done to the online network afterwards reaches it until the next switch. The check uses
# networks with LayerNorm and BatchNorm too.

# %%
def deploy(deployed: nn.Module, online: nn.Module) -> nn.Module:
    """theta_dep <- theta_onl, the whole state, as a copy."""
    ### BEGIN SOLUTION
    ### HINT: copy values into the deployed network's own tensors, all of them
    deployed.load_state_dict(online.state_dict())  # copies into deployed's tensors (parameters and buffers)
    return deployed
    ### END SOLUTION


# %%
checks.check_silent_bug(deploy)

# %%
log, watcher = run_with(deploy, ChangeWatcher)
print(f"your deploy: the switch log says {log.cost} switches; the deployed network changed at "
      f"{watcher.changes} env steps")

# %% [markdown]
# ## Try this
#
# - Other ways to write the same bug: `return online`, or
#   `deployed.load_state_dict(online.state_dict(), assign=True)`. Run `checks.check_silent_bug` on each
#   and read its message.
# - Why does `load_state_dict(online.state_dict())` without `assign=True` copy, although
#   `state_dict()` returns tensors that share memory with `online`?
# - With the bug, what would the reward curve of FIX_1000 look like compared with None? Which of the
#   paper's conclusions would such a bug quietly overturn?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. `return online` fails with "expected a network distinct from online, got online itself" and names
#    the known mistake (the deployed policy follows every update). `load_state_dict(..., assign=True)`
#    fails with "expected deployed unchanged until the next deploy, got deployed changed in [...]" and
#    the hint that deployed and online share the same tensors; the notebook's `dep.data = onl.data`
#    gets the same failure plus its own known-mistake line (copy the values instead). All three are
#    the same bug: after the first deploy the two networks share storage.
#
# 2. `load_state_dict` without `assign` copies each incoming tensor into the module's existing
#    parameter and buffer with an in-place `copy_`, so `deployed` keeps its own storage and only the
#    values move; the sharing of `state_dict()`'s tensors with `online` lasts only for the duration of
#    the copy. `assign=True` instead makes the module's parameters the given tensors themselves, which
#    is exactly the aliasing the check catches.
#
# 3. After its first switch the "FIX_1000" deployed network is the online one, so it acts as None does
#    (changing at every update, as the notebook's watcher shows: at the smoke budget the log says 4
#    switches, the deployed network changed at 76 env steps); its reward curve would sit on None's,
#    while its log still reports one switch per 1,000 env steps. Every criterion would then seem to
#    keep None's reward at a fraction of its cost, so the paper's central conclusion, that low
#    switching costs little or no reward (the RSI reward test, e.g. Feature's best RSI "without hurt
#    to sample efficiency"), would be manufactured by the bug, and so would "less training
#    fluctuations".
