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
# # Exercise 5 — Find the silent bug
#
# **From the paper:** Algorithm 1, line 7 (θ_dep ← θ_onl) and the switching cost of Eq. 1.
# **Wall time:** about 15 s (two short GYMIC runs).
#
# **Objectives**
# 1. See a low-switching-cost run that *reports* a tiny switching cost and is nonetheless wrong.
# 2. Measure the switching cost the way Eq. 1 defines it: the number of steps at which the deployed
#    policy actually changed.
# 3. Find the bug in `buggy_deploy` and fix it.
#
# Eq. 1 counts the env steps k at which π_dep changed. Algorithm 1 changes π_dep in exactly one
# place, the switch θ_dep ← θ_onl, so a loop that counts its switches believes it measures Eq. 1.
# It does only if the deployed network is a *copy*: if it shares memory with the online network,
# every gradient step on the online net silently moves the deployed policy too. Nothing crashes, the
# rewards look fine (better, even: the deployed policy is always fresh), and the cost curve is a lie.
# This is the kind of bug Spinning Up's exercises are about: the code runs, the numbers are wrong.

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
TOTAL_STEPS = 600 if LSRL_SMOKE else 1_500  # env steps of each demo run (learning starts at 200)

# %%
import torch
from torch import nn

from lsrl_lab import checks, loop, make_config
from lsrl_lab.criteria import Criterion
from lsrl_lab.envs import make_env
from lsrl_lab.runs import build_agent

torch.set_num_threads(1)  # small networks: one thread is fastest

# %% [markdown]
# ## The deploy function under suspicion
#
# `deploy(deployed, online)` performs θ_dep ← θ_onl and returns the network that acts from now on.
# It looks right. Read it carefully before running anything.

# %%
def buggy_deploy(deployed: nn.Module, online: nn.Module) -> nn.Module:
    """theta_dep <- theta_onl (Alg. 1, line 7)."""
    with torch.no_grad():
        for dep, onl in zip(deployed.parameters(), online.parameters()):
            dep.data = onl.data
    return deployed


# %% [markdown]
# ## Measuring Eq. 1 honestly
#
# The loop's switch log (`lsrl_lab/loop.py`) counts the deployments the criterion asked for. To see
# what Eq. 1 counts, `ChangeWatcher` wraps the criterion and, at every env step, compares the
# deployed parameters with those of the step before. It is a measuring device for this exercise,
# not part of the library.

# %%
class ChangeWatcher(Criterion):
    """Delegates to a criterion; counts the env steps at which the deployed parameters changed (Eq. 1)."""

    def __init__(self, inner: Criterion):
        self.inner, self.changes, self.last = inner, 0, None

    def bind(self, agent, rng):
        super().bind(agent, rng)
        self.agent = agent  # a measuring device looks past the criteria's read-only view, at the network itself
        self.inner.bind(agent, rng)

    def look(self):
        """Compare the deployed parameters with the last look; count a change."""
        now = nn.utils.parameters_to_vector(self.agent.deployed.parameters()).detach().clone()
        if self.last is not None and not torch.equal(now, self.last):
            self.changes += 1
        self.last = now

    def decide(self, t):
        self.look()
        return self.inner.decide(t)

    def on_switch(self, step):
        self.inner.on_switch(step)


def short_run(deploy, total_steps: int = TOTAL_STEPS):
    """FIX_100 on GYMIC with the given deploy function: (switches logged, deployed-policy changes)."""
    config = make_config(env="gymic", criterion="fix", preset="smoke", n=100, learning_starts=200,
                         total_steps=total_steps, eval_every=total_steps, eval_episodes=1)
    env, eval_env = make_env(config.env), make_env(config.env)
    agent = build_agent(config, env)

    def agent_deploy():
        agent.deployed = deploy(agent.deployed, agent.online)

    agent.deploy = agent_deploy  # the loop calls agent.deploy() at every switch
    watcher = ChangeWatcher(config.make_criterion())
    out = loop.run(agent, watcher, env, eval_env, total_steps=total_steps, eval_every=total_steps,
                   eval_episodes=1, seed=config.seed)
    watcher.look()  # a switch at the very last step is seen only after the loop
    return out.switches.cost, watcher.changes


# %%
logged, changed = short_run(buggy_deploy)
print(f"buggy deploy: the switch log says {logged} switches; the deployed policy changed at {changed} steps")

# %% [markdown]
# ## Your fix
#
# Find the line that makes the two networks share memory, and write a `deploy` that copies the
# values instead: afterwards the deployed and online networks must compute the same thing, yet be
# distinct tensors, so that training the online net leaves the deployed one alone until the next
# switch. (`lsrl_lab/agents/rainbow.py` has the library's version; try without looking.)

# %%
def deploy(deployed: nn.Module, online: nn.Module) -> nn.Module:
    """theta_dep <- theta_onl as a copy: afterwards the two networks share no tensors."""
    ### BEGIN SOLUTION
    ### HINT: start from buggy_deploy: which line leaves the two networks sharing memory?
    with torch.no_grad():
        for dep, onl in zip(deployed.parameters(), online.parameters()):
            dep.copy_(onl)
    return deployed
    ### END SOLUTION


# %%
checks.check_silent_bug(deploy)

# %%
logged, changed = short_run(deploy)
print(f"fixed deploy: the switch log says {logged} switches; the deployed policy changed at {changed} steps")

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
