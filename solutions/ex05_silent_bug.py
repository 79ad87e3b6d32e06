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
# # Exercise 5 — A silent-bug hunt: a run whose curves look fine
#
# **From the paper:** Algorithm 1 (the deployed policy acts, the online one learns, a switch sets
# θ_dep ← θ_onl) and Eq. 1, the switching cost: the number of env steps at which the deployed policy changed.
# **Wall time:** about 15 s (three short GYMIC runs).
#
# **Objectives**
# 1. Read a run's reward and switching-cost curves, and build the measurement Eq. 1 defines.
# 2. Use it on a run whose curves look fine, and find what it exposes in code that runs without an error.
# 3. Fix it completely: the check below tells a partial fix from a full one.
#
# The run below trains Rainbow on GYMIC under FIX_100 with a hand-written `deploy` (θ_dep ← θ_onl) in
# place of the library's. Look at its two curves first: the return of every training episode, and the
# switching cost as the run's switch log counts it, next to what FIX_100 should give (one switch per 100
# env steps once learning has started). Do they tell you anything is wrong?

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
    """FIX_100 on GYMIC with the given deploy function; returns (the loop's result, the watcher or None)."""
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
    return out, watcher


out, _ = run_with(suspect_deploy)
log = out.switches
fig, (ax_r, ax_c) = plt.subplots(1, 2, figsize=(9, 2.6))
ax_r.plot(out.episode_returns[:, 0], out.episode_returns[:, 1], ".-", lw=0.8)
ax_r.axvline(200, color="grey", ls=":", lw=1)
ax_r.set(xlabel="env step", ylabel="training episode return", title="rewards")
steps = range(TOTAL_STEPS + 1)
ax_c.step([0, *log.steps, TOTAL_STEPS], [0, *range(1, log.cost + 1), log.cost], where="post", label="switch log")
ax_c.plot(steps, [max(0, k // 100 - 2) for k in steps], "k--", lw=1, label="FIX_100 from step 200")
ax_c.set(xlabel="env step", ylabel="cumulative switching cost", title="switching cost")
ax_c.legend(fontsize=8)
plt.tight_layout()
plt.show()
print(f"the switch log: {log.cost} switches, at env steps {log.steps}")

# %% [markdown]
# ## 1. The measurement
#
# Both curves look as they should. But Eq. 1 does not count what the loop logs: it counts the env steps at
# which the deployed policy *changed*, and nothing above measured that. Write the two halves of a device that sees that: `snapshot(net)` records everything that makes up the
# network's function now, and `changed(before, net)` says whether the network differs from that record.

# %%
def snapshot(net: nn.Module):
    """A record of the network's whole state, unaffected by anything done to the network later."""
    ### BEGIN SOLUTION
    ### HINT: a record of everything the output depends on, which stays as it is whatever is done to the network later; each failed check shows one more hint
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


out, watcher = run_with(suspect_deploy, TimedWatcher)
log = out.switches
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
# and what state does `suspect_deploy` leave the two networks in? Look at both right after a switch, and
# again a few updates later. The check in §3 gives one more hint with each failed try.

# %% [markdown]
# ## 3. The fix
#
# Write `deploy` so that afterwards the deployed network computes exactly what the online one computes
# and nothing done to the online network afterwards reaches it until the next switch. The check uses
# networks with LayerNorm and BatchNorm too.

# %%
def deploy(deployed: nn.Module, online: nn.Module) -> nn.Module:
    """theta_dep <- theta_onl (Alg. 1, line 7); returns the network that acts from now on."""
    ### BEGIN SOLUTION
    ### HINT: afterwards deployed computes what online computes now, and goes on doing so until the next deploy whatever happens to online; each failed check shows one more hint
    deployed.load_state_dict(online.state_dict())  # copies into deployed's tensors (parameters and buffers)
    return deployed
    ### END SOLUTION


# %%
checks.check_silent_bug(deploy)

# %%
out, watcher = run_with(deploy, ChangeWatcher)
log = out.switches
print(f"your deploy: the switch log says {log.cost} switches; the deployed network changed at "
      f"{watcher.changes} env steps")

# %% [markdown]
# ## Try this
#
# - Once your fix passes: write two more `deploy` functions that fail for the same reason as
#   `suspect_deploy`, each in a different way, run `checks.check_silent_bug` on each and read its message.
# - Compare your `deploy` with the library's (`RainbowAgent.deploy` in `lsrl_lab/agents/rainbow.py`):
#   what does each do to the deployed network's tensors, and why does yours pass the check?
# - With the bug, what would the reward curve of FIX_1000 look like next to None's and next to a correct
#   FIX_1000? Which of the paper's conclusions would such a bug quietly overturn?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. Two more ways to write the same bug (after the first deploy the two networks share storage):
#    `return online` fails with "expected a network distinct from online, got online itself" and names
#    the known mistake (the deployed policy follows every update);
#    `deployed.load_state_dict(online.state_dict(), assign=True); return deployed` fails with "expected
#    deployed unchanged until the next deploy, got deployed changed in [...]" and the hint that deployed
#    and online share the same tensors. The notebook's `dep.data = onl.data` gets the same failure plus
#    its own known-mistake line (copy the values instead). A partial fix, copying the parameters but not
#    the buffers, fails on the BatchNorm networks with "only buffers differ".
#
# 2. The library's `RainbowAgent.deploy` runs `torch._foreach_copy_(self._deployed_params,
#    self._online_params)` under `torch.no_grad()`: one fused in-place copy of every online parameter
#    into the deployed network's own parameter tensors, which keep their storage (the lists are built
#    once, in `__init__`). It copies parameters only, which is enough there because Rainbow's networks
#    have no buffers. `load_state_dict(online.state_dict())` without `assign` does the same, buffers
#    included: it copies each incoming tensor into the existing parameter or buffer with an in-place
#    `copy_`, so `deployed` keeps its own storage and only the values move; the sharing of
#    `state_dict()`'s tensors with `online` lasts only for the duration of the copy. Either passes
#    because after it no tensor of `deployed` is a tensor of `online`, so the check's SGD step on
#    `online` leaves `deployed` unchanged.
#
# 3. After its first switch the "FIX_1000" deployed network is the online one, so it acts as None does
#    (changing at every update, as the notebook's watcher shows: at the smoke budget the log says 4
#    switches, the deployed network changed at 76 env steps); its reward curve would sit on None's,
#    while its log still reports one switch per 1,000 env steps. A correct FIX_1000 acts with a policy
#    up to 1,000 steps old, so its curve can lag None's; the buggy one would not. Every criterion would then seem to
#    keep None's reward at a fraction of its cost, so the paper's central conclusion, that low
#    switching costs little or no reward (the RSI reward test, e.g. Feature's best RSI "without hurt
#    to sample efficiency"), would be manufactured by the bug, and so would "less training
#    fluctuations".
