# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% tags=["setup"]
# Colab, Binder or any Jupyter where lsrl_lab is not installed: clone the course and install it, with the
# shipped results (a few minutes, once). Where it is installed, this cell only says which copy runs.
import importlib.util
import os
import subprocess
import sys

REPOSITORY = os.environ.get("LSRL_REPO", "https://github.com/lsrl-lab/lsrl_lab")
CLONE = ["git", "clone", "--depth", "1", REPOSITORY, "lsrl_lab_course"]
INSTALL = [sys.executable, "-m", "pip", "install", "--quiet", "./lsrl_lab_course[course,atari,mujoco]"]
if importlib.util.find_spec("lsrl_lab") is None:
    for command in ([] if os.path.isdir("lsrl_lab_course") else [CLONE]) + [INSTALL]:
        print("$", " ".join(command), flush=True)
        subprocess.run(command, check=True)
    importlib.invalidate_caches()
if "google.colab" in sys.modules:  # Colab draws ipywidgets 8 through its own widget manager
    from google.colab import output
    output.enable_custom_widget_manager()
import lsrl_lab
print(f"lsrl_lab {lsrl_lab.__version__} from {os.path.dirname(lsrl_lab.__file__)}")

# %% [markdown]
# # 01 · Low-switching-cost RL: the setting, the six criteria, and RSI
#
# This first lesson sets up the problem of *A Benchmark for Low-Switching-Cost Reinforcement
# Learning* (Xu, Liang, Li, Du, Wu): a **deployed** policy acts in the world and may change only
# rarely, while an **online** policy keeps learning from what the deployed one collects. A
# **switching criterion** decides when to copy online into deployed. The paper benchmarks six
# criteria and scores them with one number, **RSI**. Here each of those pieces is run live, on inputs
# small enough to see everything.
#
# **Objectives.** After this lesson you can
# 1. state Algorithm 1 and the switching cost of Eq. 1, including the counting rules this library
#    uses ([protocol §1](../docs/protocol.md));
# 2. name the four properties a good criterion should have (Sec. 1);
# 3. run each of the six criteria of Algorithm 2 (None, FIX_n, policy, feature, visitation, info)
#    through the library and explain what makes it fire;
# 4. compute RSI (Eq. 2) and its no-log variant from the paper's own numbers, and explain what
#    σ_RSI does;
# 5. read the switch log of a real (tiny) training run.
#
# **Prerequisites.** DQN-style value learning and a replay buffer; PyTorch tensors; NumPy.
#
# **Run time** (measured on a 2-core CPU): about 15 s with `LSRL_SMOKE=1` (13–20 s measured); about
# 1.5–2.5 minutes for the full version (79–142 s measured, depending on machine load), almost all of it
# one 40K-step training run (preset `quick`) in the last section. The budget
# cell below prints which one you are running.
#
# **Library modules used** (read them beside this notebook):
#
# | what | module |
# |---|---|
# | Algorithm 1, Eq. 1, the switch log | [`lsrl_lab/loop.py`](../lsrl_lab/loop.py) |
# | Algorithm 2: the registry and one class per criterion | [`lsrl_lab/criteria/`](../lsrl_lab/criteria/) — [`registry.py`](../lsrl_lab/criteria/registry.py), [`base.py`](../lsrl_lab/criteria/base.py), [`fix.py`](../lsrl_lab/criteria/fix.py), [`policy.py`](../lsrl_lab/criteria/policy.py), [`feature.py`](../lsrl_lab/criteria/feature.py), [`visitation.py`](../lsrl_lab/criteria/visitation.py), [`info.py`](../lsrl_lab/criteria/info.py) |
# | the maths of the criteria as pure functions | [`lsrl_lab/criteria/functional.py`](../lsrl_lab/criteria/functional.py) |
# | SimHash φ(x) = sign(A g(x)) and visit counts | [`lsrl_lab/hashing.py`](../lsrl_lab/hashing.py) |
# | the dueling C51 network and its features | [`lsrl_lab/agents/networks.py`](../lsrl_lab/agents/networks.py), [`lsrl_lab/agents/rainbow.py`](../lsrl_lab/agents/rainbow.py) |
# | RSI (Eq. 2), its variants and the σ sweep | [`lsrl_lab/metrics.py`](../lsrl_lab/metrics.py) |
# | configs, presets and `train` | [`lsrl_lab/config.py`](../lsrl_lab/config.py), [`lsrl_lab/runs.py`](../lsrl_lab/runs.py), [`batch.py`](../lsrl_lab/batch.py), [`results.py`](../lsrl_lab/results.py) |

# %% tags=["parameters"]
from lsrl_lab import course

# The budget: LSRL_BUDGET=smoke|quick|paper (LSRL_SMOKE=1 means smoke); quick unless you say otherwise.
BUDGET = course.budget()
LSRL_SMOKE = BUDGET == "smoke"   # quick and paper are the same lesson here (about 1.5-2.5 min)

if LSRL_SMOKE:
    BATCH = 64                # states in the batch B of the policy/feature demos (paper: 512)
    PERTURB_SEEDS = 2         # random perturbations per size
    VISIT_STEPS = 300         # length of the visitation stream, in env steps
    INFO_STEPS = 600          # length of the info-criterion stream, in env steps
    RUN_PRESET = "smoke"      # preset of the feature run in section 5
else:
    BATCH = 512
    PERTURB_SEEDS = 8
    VISIT_STEPS = 3000
    INFO_STEPS = 6000
    RUN_PRESET = "quick"
print(f"budget {BUDGET!r}:", f"run: batch {BATCH}, feature run at preset {RUN_PRESET!r};",
      "measured on a 2-core CPU:", "about 15 s" if LSRL_SMOKE else "about 1.5-2.5 min")

# %%
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import torch

import lsrl_lab
from lsrl_lab import criteria, metrics
from lsrl_lab.agents.rainbow import RainbowAgent, RainbowConfig
from lsrl_lab.criteria import StepInfo
from lsrl_lab.criteria.functional import (action_mismatch, batch_similarity, cosine_similarity, doubled,
                                          is_power_of, min_eigenvalue)
from lsrl_lab.envs import make_env
from lsrl_lab.hashing import SimHash
from lsrl_lab.replay import FrameStack

# %matplotlib inline
torch.set_num_threads(1)

# %% [markdown]
# ## 1. The setting: a deployed policy and an online policy
#
# In standard RL one policy both collects data and is trained, so every update changes the behaviour
# in the world. In a hospital, a recommender or a robot, each change of the acting policy costs an
# approval, an evaluation or a risk (Sec. 1). Low-switching-cost RL separates the two roles (Sec. 4):
#
# * **π_onl** (parameters θ_onl) is trained by an ordinary off-policy algorithm, but **never acts**;
# * **π_dep** (θ_dep) is the **only** policy that acts; a **switch** sets θ_dep ← θ_onl.
#
# **Algorithm 1** (General workflow of low-switching-cost RL):
#
# ```text
# initialise θ_onl, θ_dep, empty replay D, C_switch ← 0
# for k = 0 .. K-1:
#     act a_k = π_dep(x_k), observe r_k, x_{k+1}
#     store (x_k, a_k, r_k, x_{k+1}) in D
#     update θ_onl from D (any off-policy algorithm)
#     if J(★) is true:            # the switching criterion, Algorithm 2
#         θ_dep ← θ_onl;  C_switch ← C_switch + 1
# ```
#
# and the **switching cost** (Eq. 1) is the number of steps at which the deployed policy changed,
#
# $$C_{\mathrm{switch}} = \sum_{k=1}^{K-1} \mathbb 1\{\pi^{k-1}_{\mathrm{dep}} \ne \pi^{k}_{\mathrm{dep}}\}.$$
#
# The goal: learn as well (and as fast) as unconstrained RL with as small a C_switch as possible.
#
# In the library, Algorithm 1 is the function `run` in [`lsrl_lab/loop.py`](../lsrl_lab/loop.py): one
# agent-agnostic loop of ~40 lines that you can read top to bottom. Eq. 1 counts *changes* of the
# deployed policy, which fixes two counting rules ([protocol §1](../docs/protocol.md)) that the loop implements:
#
# * **the initial deployment is not counted** — the random-init deployed network acts from step 1 at
#   no cost, and nothing is deployed before learning starts (there is nothing new to deploy);
# * **a copy with no update since the last one is no switch** — it leaves θ_dep unchanged. The loop
#   checks `agent.updates > updates_at_deploy` before it deploys. So "None" (deploy at every step =
#   FIX_1) costs one switch *per gradient update*: for Rainbow one per 4 env steps after warm-up.
#
# Section 5 shows both rules in a real switch log. First, the setting in one picture: a short GYMIC run
# under FIX_250, with a measuring device that records, at every env step, how far each network has moved
# from where both started. The online network moves at every update; the deployed one only at switches.

# %%
from lsrl_lab import loop
from lsrl_lab.runs import build_agent

demo = lsrl_lab.make_config("gymic", "fix", preset="smoke", n=250, total_steps=1_500, learning_starts=300,
                            eval_every=1_500, eval_episodes=1)
agent = build_agent(demo, make_env("gymic"), "cpu")
start = torch.nn.utils.parameters_to_vector(agent.online.parameters()).detach().clone()


def moved(net) -> float:
    return float((torch.nn.utils.parameters_to_vector(net.parameters()).detach() - start).norm())


class Recorder(criteria.Criterion):
    """A measuring device around a criterion: how far each network has moved, at every env step."""

    name, label, order = "recorder", "Recorder", 99

    def __init__(self, inner):
        self.inner, self.online, self.deployed = inner, [], []

    def bind(self, view, rng):
        super().bind(view, rng)
        self.inner.bind(view, rng)

    def decide(self, t):
        self.online.append(moved(agent.online))
        self.deployed.append(moved(agent.deployed))
        return self.inner.decide(t)

    def on_switch(self, step):
        self.inner.on_switch(step)


recorder = Recorder(demo.make_criterion())
out = loop.run(agent, recorder, make_env("gymic"), make_env("gymic", evaluation=True), total_steps=demo.total_steps,
               eval_every=demo.eval_every, eval_episodes=1, seed=0)
fig, ax = plt.subplots(figsize=(8, 3))
steps = np.arange(1, len(recorder.online) + 1)
ax.plot(steps, recorder.online, label="online network: learns at every update")
ax.plot(steps, recorder.deployed, label="deployed network: the only one that acts")
for k in out.switches.steps:
    ax.axvline(k, color="grey", lw=0.8, ls=":")
ax.set(xlabel="env step k", ylabel="distance from the initial parameters",
       title=f"FIX_250 on GYMIC, {demo.agent.learning_starts} warm-up steps: {out.switches.cost} switches (dotted)")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ### What a good criterion should do (Sec. 1)
#
# 1. **Low switching cost** — the mission: fewer deployments.
# 2. **High reward** — data collected by a stale deployed policy is off-policy; the criterion must still
#    deploy at the right moments for the final reward to reach the optimum.
# 3. **Sample efficiency** — learn about as fast (per env step) as unconstrained RL.
# 4. **Generality** — work across domains without per-task tuning.
#
# RSI (section 4) folds properties 1 and 2 into one number per criterion.

# %% [markdown]
# ## 2. Algorithm 2: the criteria behind one registry
#
# Each criterion is a small object asked once per env step, after the online update, with a
# `StepInfo` (step k, episode timestep h, whether the episode ended, x_k, a_k, and the number of
# updates since the last deployment); it answers with a `Decision` (switch or not, the statistic it
# saw, whether the deployment is forced). See [`criteria/base.py`](../lsrl_lab/criteria/base.py). The
# registry names follow the paper's rows:

# %%
for name in criteria.available():
    print(f"{name:<11}", criteria.parameters(name))

# %% [markdown]
# ### 2.1 None and FIX_n (Sec. 4.1)
#
# FIX_n deploys when k mod n == 0, with k counted in **env steps**; None is FIX_1. The paper found
# FIX_1000 "surprisingly effective". Ask the library's criterion directly, with hand-made `StepInfo`s:

# %%
fix = criteria.make("fix", n=250)
none = criteria.make("none")
fired_fix = [k for k in range(1, 1001) if fix.decide(StepInfo(k, 0, False, None, 0, 1)).switch]
fired_none = [k for k in range(1, 1001) if none.decide(StepInfo(k, 0, False, None, 0, 1)).switch]
print("FIX_250 says 'deploy' at env steps", fired_fix)
print("None says 'deploy' at", len(fired_none), "of 1000 steps; the loop turns that into one switch per update")

# %% [markdown]
# ### 2.2 Policy-based switching (Sec. 4.2)
#
# Sample a batch B of recent states; δ = the fraction of states whose greedy actions under π_dep and
# π_onl differ; switch when δ ≥ σ_p (GYMIC: σ_p = 0.5, checked every 32 env steps). The pure function
# is `action_mismatch`:

# %%
print(action_mismatch([0, 1, 2, 3], [0, 1, 3, 3]))   # one of four states differs -> 0.25

# %% [markdown]
# To see it on networks we build a small deterministic-Rainbow agent for GYMIC-shaped inputs
# (4 stacked 46-d states → a 2-layer 128-unit `MLPEncoder` → a `DuelingC51` head with 25 actions,
# exactly the networks of [`agents/networks.py`](../lsrl_lab/agents/networks.py)). Its `deployed` and
# `online` networks start identical; we perturb the online one by a relative amount ε (each
# parameter tensor gets Gaussian noise of ε × its standard deviation) and measure the policy
# criterion's δ through the criterion object itself. The states are real GYMIC observations collected
# with random actions.

# %%
env = make_env("gymic")
stacker = FrameStack(4, env.observation_space.shape)
frame, _ = env.reset(seed=0)
obs, states = stacker.reset(frame), []
rng_actions = np.random.default_rng(0)
while len(states) < BATCH:
    states.append(obs)
    frame, _, terminated, truncated, _ = env.step(int(rng_actions.integers(env.action_space.n)))
    obs = stacker.reset(env.reset()[0]) if terminated or truncated else stacker.push(frame)
states = torch.as_tensor(np.stack(states))
print("batch B:", tuple(states.shape), "(states, stacked frames, features)")

agent = RainbowAgent(RainbowConfig(replay_capacity=1_000), env.observation_space.shape, env.action_space.n,
                     total_steps=1_000, seed=0)
print(agent.online)

# %%
policy_crit = criteria.make("policy", sigma_p=0.5)
feature_enc = criteria.make("feature", sigma_f=0.97, layer="encoder")
feature_hid = criteria.make("feature", sigma_f=0.97, layer="hidden")
for c in (policy_crit, feature_enc, feature_hid):
    c.bind(agent, np.random.default_rng(0))


def perturb_online(eps, seed):
    """theta_onl <- theta_dep + eps * std(theta) * noise, tensor by tensor."""
    gen = torch.Generator().manual_seed(seed)
    agent.online.load_state_dict(agent.deployed.state_dict())
    with torch.no_grad():
        for p in agent.online.parameters():
            p.add_(eps * p.std() * torch.randn(p.shape, generator=gen))


eps_grid = np.logspace(-3, 0.3, 12)
delta, sim_enc, sim_hid = (np.zeros((len(eps_grid), PERTURB_SEEDS)) for _ in range(3))
for i, eps in enumerate(eps_grid):
    for j in range(PERTURB_SEEDS):
        perturb_online(eps, seed=j)
        delta[i, j] = policy_crit.statistic(states)
        sim_enc[i, j] = feature_enc.statistic(states)
        sim_hid[i, j] = feature_hid.statistic(states)

perturb_online(0.05, seed=0)
delta_005 = policy_crit.statistic(states)
print(f"eps = 0.05: delta = {delta_005:.3f} -> switch? {policy_crit.triggered(delta_005)}")

# %% [markdown]
# ### 2.3 Feature-based switching (Sec. 4.3, Eqs. 3–4)
#
# With f_dep(x), f_onl(x) the two networks' features of state x, the per-state score is the cosine
# similarity (Eq. 3) and the batch score its mean (Eq. 4):
#
# $$\mathrm{sim}(x) = \frac{\langle f_{\mathrm{dep}}(x), f_{\mathrm{onl}}(x)\rangle}{\lVert f_{\mathrm{dep}}(x)\rVert\,\lVert f_{\mathrm{onl}}(x)\rVert},\qquad
#   \mathrm{sim}(B) = \frac1{|B|}\sum_{x\in B}\mathrm{sim}(x);$$
#
# switch when sim(B) ≤ σ_f (GYMIC 0.97, Atari 0.98, MuJoCo 0.90). Which features? The paper says "the
# final hidden layer of the Q-network"; the authors' code used the encoder output. `DuelingC51.features(x,
# layer)` offers both (`"encoder"`, the default, and `"hidden"`, the dueling streams' hidden units). The
# criterion's statistic above is exactly `batch_similarity` of the two networks' features:

# %%
with torch.inference_mode():
    f_dep = agent.deployed.features(states, "encoder")
    f_onl = agent.online.features(states, "encoder")
print("per-state sim (Eq. 3), first 5:", cosine_similarity(f_dep, f_onl)[:5].numpy().round(4))
print("sim(B) (Eq. 4):", round(batch_similarity(f_dep, f_onl), 4), "== criterion statistic:",
      round(feature_enc.statistic(states), 4))

# %%
fig, (ax_f, ax_p) = plt.subplots(1, 2, figsize=(11, 3.8), sharex=True)
for values, label, color in ((sim_enc, "encoder output (code's choice)", "tab:red"),
                             (sim_hid, "dueling hidden layer (paper's text)", "tab:purple")):
    ax_f.plot(eps_grid, values.mean(1), "o-", color=color, label=label)
    ax_f.fill_between(eps_grid, values.min(1), values.max(1), color=color, alpha=0.15)
ax_f.axhline(0.97, color="k", ls="--", lw=1, label="σ_f = 0.97 (GYMIC)")
ax_f.set(xscale="log", xlabel="relative perturbation ε of θ_onl", ylabel="feature similarity sim(B)",
         title="Feature criterion: sim(B) against ε")
ax_f.legend(fontsize=8)
ax_p.plot(eps_grid, delta.mean(1), "o-", color="tab:orange", label="δ = action mismatch")
ax_p.fill_between(eps_grid, delta.min(1), delta.max(1), color="tab:orange", alpha=0.15)
ax_p.axhline(0.5, color="k", ls="--", lw=1, label="σ_p = 0.5 (GYMIC)")
ax_p.set(xscale="log", xlabel="relative perturbation ε of θ_onl", ylabel="δ",
         title="Policy criterion: δ against ε", ylim=(-0.02, 1.02))
ax_p.legend(fontsize=8)
for ax in (ax_f, ax_p):
    ax.grid(alpha=0.3)
fig.tight_layout()
plt.show()

# %% [markdown]
# Two things to notice. The similarity falls smoothly and predictably with the size of the change,
# so a threshold σ_f selects "how much the representation moved"; the two layers agree closely. The
# action mismatch is already sizeable where the features have barely moved (compare both panels
# around ε ≈ 0.1, where sim(B) is still above 0.97): at random initialisation the 25 expected
# Q-values are nearly tied, so small changes flip argmaxes, and how many flip depends on the
# particular perturbation (the bands show the spread over random perturbations). This is the paper's
# Fig. 2 argument in miniature — on Pong, under
# "None", the action difference after a *single* update "fluctuates significantly" while the feature
# similarity is "much more stable" (Sec. 5.3) — and why σ_p was hard to tune. Appendix D (lesson 05)
# gives the feature criterion a theoretical motivation; that lesson tests it exactly.
#
# The library checks the feature criterion only at **episode resets**, forcing a deployment after
# `force_interval` env steps without a reset (the paper's *reset-checking*, Sec. 4.3), and offers the
# released Atari script's `check="periodic", check_every=32` as an option
# ([`criteria/base.py`](../lsrl_lab/criteria/base.py), `BatchCriterion`).

# %% [markdown]
# ### 2.4 Visitation-based switching (Sec. 4.4)
#
# Following Bai et al. (2019): switch when the visit count of the current (hashed) state-action pair
# reaches 1, 2, 4, 8, … . States are hashed by SimHash, φ(x) = sign(A g(x)) with A a fixed k × D
# Gaussian matrix (k = 32), so nearby states share a key. Below, a stream of states drawn around 4
# "situations" (small noise, so each situation hashes to one key) with 2 actions feeds the library's
# `Visitation` criterion. A criterion sees an agent only through the read-only view of
# [`interface.py`](../lsrl_lab/interface.py); here it needs just the input size and the kind of action
# space, so a stand-in object gives it that.

# %%
rng = np.random.default_rng(1)
situations = rng.normal(size=(4, 8))
NOISE = 0.001                                      # spread of the states around each situation
visit = criteria.make("visitation")
visit.bind(SimpleNamespace(action_kind="discrete", obs_dim=8, action_dim=1), np.random.default_rng(2))

weights = np.array([0.5, 0.3, 0.15, 0.05])         # some situations are common, some rare
log = {"k": [], "pair": [], "count": [], "switch": []}
for k in range(1, VISIT_STEPS + 1):
    s = rng.choice(4, p=weights)
    a = int(rng.integers(2))
    x = situations[s] + NOISE * rng.normal(size=8)
    d = visit.decide(StepInfo(k, 0, False, x, a, 1))
    log["k"].append(k), log["pair"].append(visit.key(x, a)), log["count"].append(d.statistic)
    log["switch"].append(d.switch)
log = {key: (v if key == "pair" else np.array(v, dtype=float)) for key, v in log.items()}
margin = np.abs(situations @ visit.hash.A.T).min(1)      # distance of each situation to its nearest hyperplane
print("projection margin of each situation:", margin.round(5))
print(f"{len(visit.counts)} distinct hashed (state, action) pairs; "
      f"{int(log['switch'].sum())} switches in {VISIT_STEPS} env steps")
print("is_power_of(n) for n = 1..9:", [is_power_of(n) for n in range(1, 10)])
assert log["switch"].sum() == sum(1 + int(np.log2(n)) for n in visit.counts.counts.values())

# %%
fig, (ax_c, ax_s) = plt.subplots(1, 2, figsize=(11, 3.8))
pairs = list(dict.fromkeys(log["pair"]))
for p in pairs:
    mask = np.array([q == p for q in log["pair"]])
    ks, counts, sw = log["k"][mask], log["count"][mask], log["switch"][mask].astype(bool)
    line, = ax_c.step(ks, counts, where="post", lw=1)
    ax_c.plot(ks[sw], counts[sw], "o", color=line.get_color(), ms=4)
ax_c.set(yscale="log", xlabel="env step k", ylabel="n(φ(x), a) after the visit",
         title="Visit counts; dots = switches at n = 1, 2, 4, 8, …")
ax_c.set_yticks([1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024][: int(np.log2(log["count"].max())) + 2])
ax_c.get_yaxis().set_major_formatter(plt.ScalarFormatter())
seen = np.cumsum([p not in log["pair"][:i] for i, p in enumerate(log["pair"])])
ax_s.plot(log["k"], np.cumsum(log["switch"]), color="tab:green", label="switching cost")
ax_s.plot(log["k"], seen, color="tab:gray", ls="--", label="distinct pairs seen (each fired at n = 1)")
ax_s.set(xlabel="env step k", ylabel="count", xscale="log",
         title="Cost = Σ over pairs of (1 + ⌊log₂ n⌋)")
ax_s.legend(fontsize=8)
for ax in (ax_c, ax_s):
    ax.grid(alpha=0.3, which="both")
fig.tight_layout()
plt.show()

# %% [markdown]
# Right: each pair's first visit fires, then its visits 2, 4, 8, …, so the cost is the number of pairs
# plus the sum of their ⌊log₂ n⌋, logarithmic once no new pair appears.
#
# There are more keys than the 4 × 2 = 8 true pairs whenever a situation lies closer to one of the
# 32 random hyperplanes than the noise (the printed margins): its states then straddle the hyperplane
# and split into two keys, each with its own doubling sequence. With few pairs the cost is
# logarithmic — the tabular guarantee. But every *new* pair fires at once (count 1). In GYMIC or
# Atari, with continuous or image states and 2^32 possible keys, a large share of states hash to keys
# never seen before, so the criterion keeps firing: in Fig. 1 the Visitation cost "almost overlaps
# with None" and its RSI is 0 (Table 1). Exercise `ex03_visitation` has you build this criterion;
# exercise 6 below explores the hashing.

# %% [markdown]
# ### 2.5 Information-matrix switching (Sec. 4.4)
#
# For each episode timestep h keep Λ_h = λI + Σ ψψᵀ over the visits at h, with ψ(x, a) = [φ(x), a]
# (the sign hash and the scalar action index); switch when the least eigenvalue λ_min(Λ_h) reaches
# twice its value at the previous switch (the determinant-doubling rule of Abbasi-Yadkori et al.
# 2011 is offered as `statistic="det"`). The reference for h is the value Λ_h had at the **last
# switch of any cause**;
# since Λ_h only changes when h is visited, the library takes it lazily, on h's first visit after a
# switch (see the module docstring of [`criteria/info.py`](../lsrl_lab/criteria/info.py)). This is
# the paper's text, `form="text"` (λ = 1). The paper leaves λ and a zero or missing reference open,
# so training runs default to the authors' released code ([protocol §2](../docs/protocol.md)):
# `form="rainbow"` on GYMIC and Atari, `form="sac"` on MuJoCo (det(Λ_b + I)) — no λI, one Λ per
# bucket of 10 timesteps, one reference per bucket stored at its own flags, checked at a bucket's last
# timestep, and a bucket with no reference or a zero one flags. Lesson 03 (section 3.5) shows on Pong
# why that matters: under a fixed policy the text form's Λ_h never reaches full rank, so λ_min stays λ.
#
# We feed the text form a stream of ψ vectors directly (`reset_matrices(dim)`, then
# `observe_psi(h, psi)` per step and `on_switch(k)` after each switch), with episodes of 3 timesteps,
# 4-bit hashes and 3 actions. Every step counts as having an update, so each "deploy" is a switch.

# %%
H, BITS, ACTIONS = 3, 4, 3
info = criteria.make("info", form="text")
info.reset_matrices(BITS + 1)                            # psi = [phi(x) (BITS signs), a]
hash4 = SimHash(6, BITS, np.random.default_rng(3))
rng = np.random.default_rng(4)
trace = {h: {"k": [], "value": [], "reference": []} for h in range(H)}
switches = []                                            # (k, h that fired)
for k in range(1, INFO_STEPS + 1):
    h = (k - 1) % H
    psi = np.concatenate([hash4.signs(rng.normal(size=6)), [float(rng.integers(ACTIONS))]])
    d = info.observe_psi(h, psi)
    b = h // info.bucket
    trace[h]["k"].append(k)
    trace[h]["value"].append(info.value[b])            # lambda_min(Lambda_h) now
    trace[h]["reference"].append(info.reference[b])    # lambda_min(Lambda_h) at the previous switch
    if d.switch:
        info.on_switch(k)
        switches.append((k, h))
assert np.isclose(min_eigenvalue(info.matrices[0]), info.value[0])
print(f"{len(switches)} switches in {INFO_STEPS} env steps at (k, h):", switches)
print("doubled(2.0, 1.0) =", doubled(2.0, 1.0), "| doubled(1.9, 1.0) =", doubled(1.9, 1.0))

# %%
fig, axes = plt.subplots(1, H, figsize=(13, 3.6), sharey=True)
for h, ax in enumerate(axes):
    t = trace[h]
    ax.plot(t["k"], t["value"], color="tab:purple", label="λ_min(Λ_h)")
    ax.step(t["k"], 2 * np.array(t["reference"]), where="post", color="k", ls="--", lw=1,
            label="2 × reference (lazy)")
    for k, hs in switches:
        ax.axvline(k, color="tab:red" if hs == h else "tab:gray", alpha=0.6 if hs == h else 0.3, lw=1)
    ax.set(yscale="log", xscale="log", xlabel="env step k", title=f"h = {h}")
    ax.grid(alpha=0.3, which="both")
axes[0].set_ylabel("least eigenvalue")
axes[0].plot([], [], color="tab:red", label="switch fired by this h")
axes[0].plot([], [], color="tab:gray", label="switch fired by another h")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# λ_min grows roughly linearly with the number of visits once every direction of ψ has been seen, so
# doubling it takes twice as many visits each time: the switches thin out geometrically (the log-log
# axes make the spacing regular). A switch fired by one h also resets the references of the others —
# the dashed threshold of each panel jumps (at that h's next visit) after every switch, red or grey.
# With 3 timesteps the cost stays small; with hundreds of timesteps per episode (Atari) there are many
# such sequences (one per bucket of 10 timesteps in the authors' form), and their union costs much more
# (Sec. 5.3: the information-gain variants "produce substantially more policy updates"). Exercise
# `ex04_info_matrix` builds the text form.

# %% [markdown]
# ## 3. Summary of Algorithm 2
#
# | criterion | statistic | fires when | library |
# |---|---|---|---|
# | None | — | every step (FIX_1) | `criteria/none.py` |
# | FIX_n | env step k | k mod n == 0 | `criteria/fix.py` |
# | Policy | δ = action mismatch (or KL for SAC) on B | δ ≥ σ_p | `criteria/policy.py`, `functional.action_mismatch` |
# | Feature | sim(B), Eqs. 3–4 | sim(B) ≤ σ_f | `criteria/feature.py`, `functional.batch_similarity` |
# | Visitation | n(φ(x_k), a_k) | n ∈ {1, 2, 4, …} | `criteria/visitation.py`, `functional.is_power_of` |
# | Info | λ_min(Λ_b) of a bucket of 10 timesteps (MuJoCo: det(Λ_b + I)) | ≥ 2 × the bucket's reference, or no or a zero reference (`form="text"`: λ_min(Λ_h) ≥ 2 × its value at the last switch) | `criteria/info.py`, `functional.min_eigenvalue`, `doubled` |
#
# The library uses the paper's inclusive thresholds (≥, ≤); the authors' code used strict ones. Other
# differences between the paper and the released code are listed in
# [`docs/deviations.md`](../docs/deviations.md).

# %% [markdown]
# ## 4. RSI: scoring a criterion (Sec. 5.2, Eq. 2)
#
# With R̂, Ĉ the reward and switching cost of unconstrained RL ("None") and R_J, C_J those of
# criterion J,
#
# $$\mathrm{RSI}(J) = \mathbb 1\!\left[R_J > (1 - \mathrm{sign}(\hat R)\,\sigma_{\mathrm{RSI}})\,\hat R\right]\,
#   \ln\!\left(\max\!\left(\frac{\hat C}{C_J}, 1\right)\right),\qquad \sigma_{\mathrm{RSI}} = 0.2 .$$
#
# The indicator asks "did the reward stay within a fraction σ of None's?"; the log measures by how many
# *orders of magnitude* the cost fell (costs differ by orders of magnitude, App. C.1). Natural log.
#
# What is Ĉ? For None, C_switch counts one switch per *update*, not per env step (section 1): Rainbow
# updates every 4 env steps after a 20K-step warm-up, so over K env steps None costs (K − 20 000)/4.
# The paper's tables mix conventions for Ĉ (per env step, Ĉ = K − warm-up, for GYMIC and MuJoCo; per
# update, the None run's own cost, for Atari, as the released Rainbow code counts it), so `metrics.rsi`
# takes Ĉ explicitly and the results lesson shows both. The whole account, once:
# [protocol §1, the cost convention](../docs/protocol.md#the-cost-convention).
#
# ### The paper's GYMIC row, recomputed
#
# The no-log table of App. C.1 (`tab:rsi_variant`) gives, for GYMIC, Ĉ/C_J itself: Feature 15152, Policy 64,
# Info 7210, Visitation 1, FIX_1000 1000. Table 1 reports the log form. The paper does not list the
# rewards; it says all criteria reach "very similar" rewards near None's (a random policy already scores
# about +13) and, in the σ sweep (App. C.2), that only at σ = 0 do Feature and Info score 0, i.e. their
# rewards are a little *below* None's while Policy's and FIX's are not. The rewards below are
# **illustrative values chosen to be consistent with those statements**; the costs are the paper's
# ratios with a notional Ĉ.

# %%
C_HAT = 1_515_200.0                                            # notional None cost; only the ratios matter
RATIOS = {"feature": 15152, "policy": 64, "info": 7210, "visitation": 1, "fix": 1000}
REWARDS = {"none": 13.0, "feature": 12.9, "policy": 13.2, "info": 12.8, "visitation": 13.0, "fix": 13.1}
gymic = {"gymic": {"none": (REWARDS["none"], C_HAT),
                   **{c: (REWARDS[c], C_HAT / r) for c, r in RATIOS.items()}}}
PAPER_TABLE1 = {"feature": 9.63, "policy": 4.16, "info": 8.88, "visitation": 0.0, "fix": 6.91}

log_table = metrics.rsi_table(gymic, reference="none", sigma=0.2)
nolog_table = metrics.rsi_table(gymic, reference="none", sigma=0.2, log=False)
print(f"{'criterion':<11} {'C_hat/C':>8} {'RSI (Eq. 2)':>12} {'paper Table 1':>14} {'no-log RSI':>11}")
for c in RATIOS:
    print(f"{c:<11} {RATIOS[c]:>8} {log_table[c]['average']:>12.2f} {PAPER_TABLE1[c]:>14.2f}"
          f" {nolog_table[c]['average']:>11.0f}")
assert all(abs(log_table[c]["average"] - PAPER_TABLE1[c]) < 0.005 for c in RATIOS)

# %% [markdown]
# All five entries of Table 1's GYMIC row are reproduced: ln 15152 = 9.63, ln 64 = 4.16, ln 7210 = 8.88,
# ln 1000 = 6.91. Visitation scores 0 in the log form but **1** in the no-log table: its reward test
# passes, and its cost ratio is ≤ 1 (it switched about as often as None; Sec. 5.3 finds no significant
# difference), so ln max(ratio, 1) = 0 while max(ratio, 1) = 1. `metrics.rsi` applies the indicator in
# both forms, as the appendix equation is written; [`docs/rsi.md`](../docs/rsi.md) discusses this.
#
# One more thing the tables teach: the domain average of the log is not the log of the average. For
# Atari and MuJoCo, Table 1's averages are far below the logs of the no-log table's averages, because
# each is a mean over tasks whose ratios vary by orders of magnitude (and the mean of logs ≤ the log of
# the mean, Jensen's inequality):

# %%
NOLOG = {"Atari": {"feature": 1214, "policy": 154, "info": 98, "visitation": 76, "fix": 571},
         "MuJoCo": {"feature": 10516, "policy": 133, "info": 139, "visitation": 10, "fix": 1000}}
LOG = {"Atari": {"feature": 3.61, "policy": 2.82, "info": 2.11, "visitation": 1.81, "fix": 3.15},
       "MuJoCo": {"feature": 8.20, "policy": 3.45, "info": 4.83, "visitation": 1.92, "fix": 6.91}}
for domain in NOLOG:
    print(domain + ":", ", ".join(f"{c} ln({n}) = {np.log(n):.2f} vs {LOG[domain][c]}"
                                  for c, n in NOLOG[domain].items()))

# %% [markdown]
# Only MuJoCo's FIX_1000 has ln(no-log) = log RSI (6.91): every MuJoCo task gives FIX_1000 the same
# ratio, 1000, because the MuJoCo row takes Ĉ = K − warm-up, one switch per env step, and FIX_1000
# switches once per 1000 env steps. (Counted by Eq. 1, SAC's None switches once per burst of 50
# updates, every 50 env steps, so with the measured None cost the ratio would be 20:
# [the cost convention](../docs/protocol.md#the-cost-convention).)
#
# ### What σ_RSI does
#
# σ is the tolerated relative reward drop. The `sign(R̂)` makes the test mean "at most a fraction σ
# worse" for negative rewards too: with R̂ = −20 and σ = 0.2 the threshold is (1 + 0.2)(−20) = −24.
# At σ = 0 a criterion must *beat* None (the inequality is strict). `metrics.sigma_sweep` recomputes
# the domain average for each σ of App. C.2; with the rewards above it reproduces the GYMIC block of
# the σ table of App. C.2 (`tab:different_sigma`): Feature and Info are 0 at σ = 0 and constant
# afterwards, the others constant throughout.

# %%
print(metrics.rsi(-23.0, 10, -20.0, 1000), metrics.rsi(-25.0, 10, -20.0, 1000), "(R_hat = -20: threshold -24)")
sweep = metrics.sigma_sweep(gymic, reference="none")
fig, ax = plt.subplots(figsize=(6.5, 3.6))
for c in RATIOS:
    ax.step(list(sweep[c]), list(sweep[c].values()), where="post", marker="o", ms=3, label=c)
ax.set(xlabel="σ_RSI", ylabel="GYMIC RSI", title="RSI vs σ_RSI (App. C.2), GYMIC row")
ax.legend(fontsize=8, ncol=3, loc="center right")
ax.grid(alpha=0.3)
plt.show()
print({c: [round(v, 2) for v in sweep[c].values()][:3] for c in RATIOS}, "... (sigma = 0.0, 0.1, 0.2)")

# %% [markdown]
# ## 5. A real run: the switch log of Algorithm 1
#
# `lsrl_lab.train` runs Algorithm 1 with deterministic Rainbow on the library's synthetic GYMIC simulator
# (no patient data; see [`lsrl_lab/envs/gymic.py`](../lsrl_lab/envs/gymic.py)). Preset `smoke` is 2 000
# env steps, learning from step 401, one update per 4 env steps, FIX with n = 100. First the two
# counting rules, on None and FIX_100:

# %%
run_none = lsrl_lab.train(lsrl_lab.make_config(env="gymic", criterion="none", preset="smoke", seed=0))
run_fix = lsrl_lab.train(lsrl_lab.make_config(env="gymic", criterion="fix", preset="smoke", seed=0))
for r in (run_none, run_fix):
    print(f"{r.config.criterion:<5} cost {r.switching_cost:>4}  updates {r.updates:>4}  "
          f"first switches at env steps {r.switch_steps[:6].tolist()}")

# %% [markdown]
# * None asks to deploy at **every** step, yet its first switch is at step 404 and then one every 4
#   env steps: nothing changes before learning starts (step 400) and between updates, and **a copy
#   with no update is no switch**. Its cost equals the number of updates.
# * FIX_100 asks at 100, 200, 300, 400 too, but those copies would change nothing: its first switch
#   is at 500. **The initial deployment is not counted** either: the random-init network acted for
#   free until then.
#
# Now the feature criterion, at preset `RUN_PRESET` (`smoke`: 2 000 env steps; `quick`, in the full
# run: 40 000 env steps with a 5 000-step warm-up and σ_f = 0.97).

# %%
run_feat = lsrl_lab.train(lsrl_lab.make_config(env="gymic", criterion="feature", preset=RUN_PRESET, seed=0))
print(run_feat.summary())
print("switch log (env step, forced?, sim(B) at the switch):")
for k, forced, stat in zip(run_feat.switch_steps, run_feat.switch_forced, run_feat.switch_statistic):
    print(f"  {k:>6}  {'forced' if forced else '      '}  {stat:.4f}")
c_hat = run_feat.updates                 # what None would cost on the same update schedule
ratio = c_hat / max(run_feat.switching_cost, 1)
print(f"None would have switched {c_hat} times (once per update): C_hat/C = {ratio:.0f},"
      f" ln = {np.log(ratio):.2f} (the RSI if the reward test passes)")

# %%
fig, (ax_t, ax_c) = plt.subplots(1, 2, figsize=(11, 3.6))
tr = run_feat.trace
ax_t.plot(tr[:, 0], tr[:, 1], ".", ms=3, color="tab:red", label="sim(B) at each episode reset")
ax_t.axhline(run_feat.config.criterion_params["sigma_f"], color="k", ls="--", lw=1, label="σ_f")
for k in run_feat.switch_steps:
    ax_t.axvline(k, color="tab:gray", lw=1, alpha=0.6)
ax_t.set(xlabel="env step", ylabel="feature similarity", title="Feature criterion's trace (grey: switches)")
ax_t.legend(fontsize=8)
grid = np.linspace(0, run_feat.config.total_steps, 400)
ax_c.plot(grid, np.maximum(run_feat.cost_curve(grid), 0.8), color="tab:red", label="Feature")
warmup, period = run_feat.config.agent.learning_starts, run_feat.config.agent.replay_period
none_cost = np.floor(np.maximum(grid - warmup, 0) / period)           # one switch per update
ax_c.plot(grid, np.maximum(none_cost, 0.8), color="k", ls=":", label="None (one per update)")
ax_c.set(yscale="log", xlabel="env step", ylabel="switching cost", title="Cost curves (cf. Fig. 1, bottom)")
ax_c.legend(fontsize=8)
for ax in (ax_t, ax_c):
    ax.grid(alpha=0.3, which="both")
fig.tight_layout()
plt.show()

# %% [markdown]
# Just after learning starts the online network moves fast and the similarity soon drops below σ_f;
# later the updates change the features less per episode and the switches become rare. Lesson 02 runs
# all six criteria on GYMIC and reproduces Fig. 1; lesson 06 builds the RSI tables from such runs.

# %% [markdown]
# ## Exercises
#
# The course's exercises (each checks itself; solutions are kept apart in `solutions/`):
#
# 1. [`exercises/ex01_fix_and_feature`](../exercises/ex01_fix_and_feature.ipynb): write FIX_n's rule,
#    sim(B) of Eqs. 3–4 and the feature criterion's decision (sections 2.1 and 2.3), and run your
#    criterion on a real network.
# 2. [`exercises/ex02_rsi`](../exercises/ex02_rsi.ipynb): write Eq. 2 and reproduce the paper's GYMIC
#    row (section 4).
# 3. [`exercises/ex03_visitation`](../exercises/ex03_visitation.ipynb): build φ(x) = sign(A g(x)), the
#    1, 2, 4, 8, … trigger and the visitation criterion (section 2.4).
# 4. [`exercises/ex04_info_matrix`](../exercises/ex04_info_matrix.ipynb): build the information-matrix
#    criterion with its lazy reference (section 2.5).
# 5. [`exercises/ex05_silent_bug`](../exercises/ex05_silent_bug.ipynb): a deployment step that looks
#    right but silently breaks Eq. 1. Before opening it, write down what θ_dep ← θ_onl must guarantee
#    about the *next* update of θ_onl.
#
# And to try in this notebook:
#
# 6. In section 2.4, raise `NOISE` from 0.001 to 0.5. How many distinct keys appear, and what happens
#    to the switching cost? Relate this to Visitation ≈ None on GYMIC.
# 7. In section 2.5, use `criteria.make("info", form="text", new_bucket_switch=True)` (also switch on
#    every newly reached h) and count the extra switches; then try `statistic="det"`. Which one thins
#    out faster, and why? Then feed the same stream to the authors' form,
#    `criteria.make("info", form="rainbow")`, with `info.observe_step(StepInfo(k, h, h == H - 1, None, 0, 1), psi)`
#    in place of `observe_psi`: when does it check, and what do its per-bucket references hold?
# 8. In section 2.3, find the ε at which sim(B) crosses σ_f = 0.97 for each layer. Which choice would
#    switch more often on the same training run?
# 9. In section 5, rerun the feature criterion with `sigma_f=0.98` and `check="periodic"` (the
#    released Atari script's schedule). How do the cost and the trace change?

# %% [markdown]
# ## Self-check
#
# Answer each question for yourself before you open its answer.
#
# **Q1.** A Rainbow run has K env steps, a 20K-step warm-up and one update every 4 env steps. What does
# None (FIX_1) cost, and why not K?
#
# <details><summary>Answer</summary>
#
# (K − 20,000) / 4 switches. Eq. 1 counts the steps at which the deployed policy *changed*: the initial
# random deployment is not counted, nothing new exists to deploy during the warm-up, and a copy with no
# update since the last one leaves θ_dep unchanged, so None costs one switch per update ([the cost
# convention](../docs/protocol.md#the-cost-convention)).
#
# </details>
#
# **Q2.** Which network chooses the actions in the environment, including the exploratory ones?
#
# <details><summary>Answer</summary>
#
# Only the deployed network. The online network is trained and read by the criterion, but never acts; a
# switch copies its parameters into the deployed one.
#
# </details>
#
# **Q3.** A criterion keeps its reward within the σ = 0.2 band of None's (R̂ > 0) and costs 1/1000 of Ĉ.
# What is its RSI? And if its reward is 25% below None's?
#
# <details><summary>Answer</summary>
#
# ln 1000 = 6.91 (natural log). With the reward 25% below None's the indicator 1[R_J > 0.8 R̂] is 0, so
# its RSI is 0, however few switches it made.
#
# </details>
#
# **Q4.** With R̂ = −20 and σ = 0.2, which rewards pass the reward test?
#
# <details><summary>Answer</summary>
#
# R_J > (1 − sign(R̂) σ) R̂ = (1 + 0.2)(−20) = −24: the sign makes the test mean "at most 20% worse" for
# negative rewards too.
#
# </details>
#
# **Q5.** Why does every MuJoCo task give FIX_1000 a ratio of exactly 1000 in the paper's tables?
#
# <details><summary>Answer</summary>
#
# The MuJoCo row takes Ĉ = K − warm-up (one switch per env step) and FIX_1000 switches once per 1000 env
# steps. Counted by Eq. 1, SAC's None switches once per burst of 50 updates, so with the measured None
# cost the ratio would be 20.
#
# </details>
