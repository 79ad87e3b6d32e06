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
# # 04 · MuJoCo: SAC under the six criteria, with continuous actions (Fig. 5)
#
# The paper's third domain is continuous control: six MuJoCo locomotion tasks (Swimmer, HalfCheetah,
# Ant, Walker2d, Hopper, Humanoid), learned by soft actor-critic (SAC) instead of Rainbow (Sec. 5.1,
# App. B.3). Algorithm 1 does not change, and neither do None and FIX_n; the four adaptive criteria
# read the actions or the networks, and each of them changes: the policy criterion measures a KL
# divergence instead of counting mismatched greedy actions, the feature criterion reads the *actor*,
# and visitation and info have to cope with a real-valued action. This lesson works through those changes, runs SAC under every
# criterion on one task, draws Fig. 5, and says what the full benchmark costs.
#
# **Objectives.** After this lesson you can
# 1. say how SAC fits Algorithm 1 — which actor acts, which one learns, what the critics are for, what
#    "None" costs with 50 updates every 50 env steps — and check SAC's tanh log-probability by hand;
# 2. derive the KL of two diagonal Gaussians, check `gaussian_kl` against it, and explain why a
#    threshold of σ_p = 1.5 nats cannot be compared with a mismatch ratio of 0.5;
# 3. say what the feature, visitation and info criteria read for continuous actions, and what follows
#    from hashing a real-valued [x; a];
# 4. run SAC under all six criteria, read each switch log, and draw the Fig. 5-style figure;
# 5. estimate, on your own machine, what one paper run and the whole 108-run benchmark cost.
#
# **Prerequisites.** Lesson 01 (Algorithm 1, the six criteria, RSI); lesson 02 is the model of the
# experiment sections. SAC itself at the level of Sec. 3 of the paper (the two losses).
#
# **Run time** (2-core CPU), set by `LSRL_BUDGET`: `smoke` (or `LSRL_SMOKE=1`) and `quick` (the
# default) train the same runs (preset `smoke` cut to 1 000 env steps, one task, one seed: six runs and
# two for section 3.4), `smoke` one at a time in this process (the budget of `pytest --nbmake -n 2`,
# which runs two notebooks at once), `quick` two at a time: measured on 2026-12-17 on a 2-core VM with
# nothing else running, 81 s for the whole notebook under nbmake beside lesson 03. `paper`, an explicit
# opt-in, runs
# the paper's protocol — six tasks × six criteria × three seeds = 108 runs of 1.5M env steps — and
# that takes **days**: one run costs 2.3–3.2 hours of one core on this machine (2.3 h as the compute
# bound on a quiet machine, up to 3.2 h under load; section 5 gives the measurements), so 108 runs two
# at a time take 5–7 days. Section 3.1 prints the figure for
# your machine before anything long starts. Finished runs are kept in `runs/lessons-mujoco-paper/`
# (git-ignored) and reused on a rerun, so the work can be spread over many sessions, or done with
# the command line of section 5 and only drawn here.
#
# **Library modules used** (read them beside this notebook):
#
# | what | module |
# |---|---|
# | SAC: the actors, critics, `tanh_gaussian_log_prob`, `sac_target`, what the criteria read | [`lsrl_lab/agents/sac.py`](../lsrl_lab/agents/sac.py) |
# | the MLP encoder (the actor's feature layer) | [`lsrl_lab/agents/networks.py`](../lsrl_lab/agents/networks.py) |
# | `make_env("mujoco:<Task>")`, `MUJOCO_TASKS` | [`lsrl_lab/envs/mujoco.py`](../lsrl_lab/envs/mujoco.py) |
# | `gaussian_kl`, `batch_similarity` | [`lsrl_lab/criteria/functional.py`](../lsrl_lab/criteria/functional.py) |
# | the criteria: [`policy.py`](../lsrl_lab/criteria/policy.py), [`feature.py`](../lsrl_lab/criteria/feature.py), [`visitation.py`](../lsrl_lab/criteria/visitation.py), [`info.py`](../lsrl_lab/criteria/info.py) | [`lsrl_lab/criteria/`](../lsrl_lab/criteria/) |
# | presets (App. B.3 for SAC), `make_config` | [`lsrl_lab/config.py`](../lsrl_lab/config.py) |
# | `train`, `compare`, `load_runs`, `summarize`, `format_table`, `run_name` | [`lsrl_lab/runs.py`](../lsrl_lab/runs.py), [`batch.py`](../lsrl_lab/batch.py), [`results.py`](../lsrl_lab/results.py) |
# | Algorithm 1 and the switch log | [`lsrl_lab/loop.py`](../lsrl_lab/loop.py) |
# | Fig. 5: `plot_grid` | [`lsrl_lab/plots.py`](../lsrl_lab/plots.py) |
# | RSI (Eq. 2), `rsi_table` | [`lsrl_lab/metrics.py`](../lsrl_lab/metrics.py) |
# | replaying a recorded trace with another threshold | [`lsrl_lab/widgets.py`](../lsrl_lab/widgets.py) |
# | throughput of SAC, measured | [`benchmarks/bench_sac.py`](../benchmarks/bench_sac.py) |

# %% tags=["parameters"]
import os

from lsrl_lab import course

# The budget: LSRL_BUDGET=smoke|quick|paper (LSRL_SMOKE=1 means smoke); quick unless you say otherwise.
# quick trains the same smoke-sized live runs as smoke (a run long enough to learn takes tens of minutes
# here); paper, an explicit opt-in, runs the paper's protocol.
BUDGET = course.budget()
LSRL_SMOKE = BUDGET in ("smoke", "quick")

CRITERIA = ("none", "fix", "policy", "feature", "visitation", "info")   # the paper's six
DEMO_TASK = "Hopper"          # the task of sections 2-3 (short falls, cheap resets)
if LSRL_SMOKE:
    PRESET = "smoke"          # 500 warm-up env steps, small batches B, FIX_100
    RUN_STEPS = {"total_steps": 1_000}   # the smoke preset's 2K cut to 10 bursts of 50 updates: ~10 s a run
    TASKS = ("Hopper",)
    SEEDS = (0,)
    JOBS = 1 if BUDGET == "smoke" else min(2, os.cpu_count() or 1)   # runs at a time; 1 trains in this
    #   process: a smoke run takes seconds, a worker process ~7 s of imports (torch's among them)
    SLICE_STEPS = 300         # env steps of learning in the timing slice of section 3.1
    ENV_TIMING_STEPS = 500    # random env steps per task in the tour of section 1
else:
    PRESET = "paper"          # 1.5M env steps per run: hours per run (estimate printed in section 3.1)
    RUN_STEPS = {}            # the preset's
    TASKS = ("Swimmer", "HalfCheetah", "Ant", "Walker2d", "Hopper", "Humanoid")   # Fig. 5
    SEEDS = (0, 1, 2)         # "All of the experiments are repeated over 3 seeds"
    JOBS = 2                  # one run per core on a 2-core machine
    SLICE_STEPS = 2_000
    ENV_TIMING_STEPS = 5_000
LOW_SIGMA_P = 0.05            # the lowered KL threshold (nats) of section 3.4, to show the mechanics
LOW_SIGMA_P_STEPS = 1_000     # K of that extra smoke run (RUN_STEPS' K: the σ_p = 1.5 run is reused)
RENDER = bool(os.environ.get("MUJOCO_GL"))   # draw the tasks only if a GL backend was chosen (section 1)
print(f"budget {BUDGET!r}:", f"run: preset {PRESET!r}, tasks {TASKS}, seeds {SEEDS}, jobs {JOBS};",
      "about 1.5 min on a 2-core CPU" if LSRL_SMOKE else
      "days on a 2-core CPU (section 3.1 prints an estimate before training starts)")

# %%
import math
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch

import lsrl_lab
from lsrl_lab import criteria, metrics, plots, widgets
from lsrl_lab.agents.sac import sac_target, tanh_gaussian_log_prob
from lsrl_lab.criteria.functional import gaussian_kl
from lsrl_lab.envs import MUJOCO_TASKS, make_env
from lsrl_lab.replay import FrameStack

# %matplotlib inline
torch.set_num_threads(1)
DEMO_ENV = f"mujoco:{DEMO_TASK}"

# %% [markdown]
# ## 1. The six tasks
#
# `make_env("mujoco:Hopper")` builds Gymnasium's `Hopper-v5` (the current versions, [protocol §4](../docs/protocol.md)); the six
# names are `lsrl_lab.envs.MUJOCO_TASKS`. MuJoCo's own warnings are routed to Python warnings instead
# of a `MUJOCO_LOG.TXT` in the working folder. Each task's observation is a vector of joint positions
# and velocities (Ant and Humanoid add contact forces and more), its action a vector of joint torques
# in a box. The table measures each env alone under uniformly random actions: the cost of a step
# (resets included) and how long a random episode lasts before the robot falls (or the 1000-step
# time limit ends it).

# %%
env_step_s = {}
print(f"{'task':<12} {'obs':>4} {'action':>6} {'bounds':>8} {'time limit':>10} {'env step':>9} "
      f"{'random episode':>15}")
for task in MUJOCO_TASKS:
    env = make_env(f"mujoco:{task}")
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(ENV_TIMING_STEPS)]
    env.reset(seed=0)
    lengths, h = [], 0
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        h += 1
        if terminated or truncated:
            env.reset()
            lengths.append(h)
            h = 0
    env_step_s[task] = (time.perf_counter() - start) / ENV_TIMING_STEPS
    episode = f"{np.mean(lengths):.0f} env steps" if lengths else f"> {ENV_TIMING_STEPS} env steps"
    print(f"{task:<12} {env.observation_space.shape[0]:>4} {env.action_space.shape[0]:>6} "
          f"{'±' + format(float(env.action_space.high.max()), 'g'):>8} {env.spec.max_episode_steps:>10} "
          f"{env_step_s[task] * 1e6:>6.0f} µs {episode:>15}")

# %% [markdown]
# Two things to keep for later. Humanoid's torques are bounded by ±0.4, the others by ±1 — the actor
# works in [−1, 1] and the agent rescales (section 2.2). Hopper, Walker2d and Humanoid *terminate*
# when the robot falls, so early episodes are a few dozen steps long (Ant, when its torso leaves a
# height band, after a hundred or so), while Swimmer and HalfCheetah never terminate and every
# episode runs the full 1000 steps; that decides how often the feature
# criterion (checked at episode ends) is asked and how many visits each episode timestep h gets in
# the info criterion. (HalfCheetah's model file uses an attribute, `settotalmass`, that mujoco 4 marks
# as deprecated; the library sends that note to its debug log, logger `lsrl_lab.mujoco`. Harmless
# today, and one more reason to record the mujoco version with every result, section 5.)
#
# Set `MUJOCO_GL` before starting Jupyter (`egl` on a headless Linux machine, `glfw` on a desktop)
# and the next cell draws each task's starting pose; otherwise it says how. Nothing else renders.

# %%
if RENDER:
    import gymnasium
    fig, axes = plt.subplots(1, len(MUJOCO_TASKS), figsize=(2.2 * len(MUJOCO_TASKS), 2.4))
    for ax, task in zip(axes, MUJOCO_TASKS):
        renv = gymnasium.make(f"{task}-v5", render_mode="rgb_array", width=240, height=240)
        renv.reset(seed=0)
        ax.imshow(renv.render())
        ax.set_title(task, fontsize=9)
        ax.axis("off")
        renv.close()
    plt.show()
else:
    print("no frames drawn: set MUJOCO_GL (e.g. MUJOCO_GL=egl for a headless Linux machine) before "
          "starting Jupyter to see the six tasks")

# %% [markdown]
# ## 2. What changes for continuous actions
#
# ### 2.1 SAC inside Algorithm 1
#
# SAC (Sec. 3; Haarnoja et al. 2018) learns twin critics Q₁, Q₂ and a stochastic actor π. The critics
# minimise the soft Bellman error with the target y = r + γ (min Q̄(x', a') − α log π(a'|x')),
# a' ~ π(·|x'), and the actor maximises E_{a~π}[Q(x, a) − α log π(a|x)]. In the low-switching-cost
# setting (Alg. 1, [protocol §1](../docs/protocol.md)) there are **two actors**:
#
# * the **online** actor is the π inside both losses — it is trained, and it **never acts**;
# * the **deployed** actor is the only one that acts: it collects every transition in the replay,
#   sampling its actions (its Gaussian is all the exploration there is), and the evaluations play its
#   mean action tanh(μ);
# * the critics and their Polyak targets belong to learning only; a switch copies the online *actor*
#   into the deployed one (`SACAgent.deploy`), nothing else.
#
# So SAC learns off-policy from data of a stale actor — which it can, being off-policy — and the
# criterion decides how stale. The hyper-parameters are the paper's SAC table (App. B.3), read from the
# paper preset, not typed in:

# %%
paper_cfg = lsrl_lab.make_config(DEMO_ENV, "none", preset="paper")
sac = paper_cfg.agent
print(f"preset 'paper' for {DEMO_ENV}: K = {paper_cfg.total_steps:,} env steps, evaluation every "
      f"{paper_cfg.eval_every:,} env steps over {paper_cfg.eval_episodes} episodes (deterministic deployed actor)")
print(f"  {sac.learning_starts:,} env steps of uniformly random warm-up actions, then {sac.gradient_steps} "
      f"gradient updates every {sac.update_every} env steps")
print(f"  {sac.layers} x {sac.hidden} ReLU MLPs, Adam lr {sac.lr}, alpha {sac.alpha} (fixed), gamma {sac.gamma}, "
      f"tau {sac.tau} after every update, batch {sac.minibatch_size}, replay {sac.replay_capacity:,}")
for task in ("Swimmer", "Humanoid"):
    a = lsrl_lab.make_config(f"mujoco:{task}", "none", preset="paper").agent
    print(f"  {task}: lr {a.lr}, alpha {a.alpha}   (the table's two per-task values)")
L, U = sac.learning_starts, sac.update_every
none_cost = (paper_cfg.total_steps - L) // U
print(f"None deploys after every update; with {U} updates every {U} env steps that is one switch per {U} env "
      f"steps: {none_cost:,} switches in a paper run, at env steps {L + U:,}, {L + 2 * U:,}, ..., "
      f"{paper_cfg.total_steps:,}")

# %% [markdown]
# The library's `SACAgent` holds exactly these pieces. Build one for Hopper (smoke preset: a 500-step
# warm-up) and drive it by hand for 600 env steps, as the loop would: during the warm-up `act`
# returns uniform random actions whatever the actors say; at env steps 550 and 600, the multiples of
# 50 after the warm-up, a burst of 50 updates trains the online actor and the critics. Nobody has
# deployed, so the deployed actor is still the initial one.

# %%
demo_cfg = lsrl_lab.make_config(DEMO_ENV, "none", preset="smoke", seed=0)
env = make_env(DEMO_ENV)
agent = lsrl_lab.runs.build_agent(demo_cfg, env)
count = lambda net: sum(p.numel() for p in net.parameters())
print(f"online actor {count(agent.online):,} parameters, deployed actor {count(agent.deployed):,}, "
      f"critics 2 x {count(agent.q1):,} (+ 2 Polyak targets); obs {agent.obs_dim}-d, action {agent.action_dim}-d")

stacker = FrameStack(agent.stack, env.observation_space.shape, agent.frame_dtype)
obs, h = stacker.reset(env.reset(seed=0)[0]), 0
bursts, pairs = [], []
for k in range(1, 601):
    action = agent.act(obs)                       # uniform while k <= learning_starts
    pairs.append((obs.copy(), action))
    frame, reward, terminated, truncated, _ = env.step(action)
    agent.observe(obs, action, reward, frame, h, terminated, truncated)
    if agent.update(k):
        bursts.append(k)
    if terminated or truncated:
        obs, h = stacker.reset(env.reset()[0]), 0
    else:
        obs, h = stacker.push(frame), h + 1
print(f"bursts of updates at env steps {bursts}; {agent.updates} gradient updates; last losses "
      + ", ".join(f"{k} {v:+.3f}" for k, v in agent.last_losses.items()))
same = all(torch.equal(p, q) for p, q in zip(agent.online.parameters(), agent.deployed.parameters()))
print("online == deployed after the burst?", same, "(a switch would copy online into deployed)")

# %% [markdown]
# The critic target is the pure function `sac_target`; note that a terminal x' (a fall) contributes
# no soft value, while a time-limit truncation still bootstraps (the `discount` argument is 0 or γ):

# %%
print(sac_target(reward=torch.tensor([1.0, 1.0]), discount=torch.tensor([0.99, 0.0]),
                 next_q1=torch.tensor([10.0, 10.0]), next_q2=torch.tensor([12.0, 12.0]),
                 next_log_prob=torch.tensor([-2.0, -2.0]), alpha=0.2))
print("by hand:", 1 + 0.99 * (min(10, 12) - 0.2 * -2.0), "and", 1.0)

# %% [markdown]
# ### 2.2 The tanh squashing and its log-probability
#
# The actor outputs the mean and log standard deviation of a diagonal Gaussian over a *pre-tanh*
# action u; the action is a = tanh(u) in [−1, 1]^d, then scaled to the task's box. The entropy term
# α log π(a|x) needs the density of a, not of u — by the change of variables, per dimension,
#
# $$\log \pi(a) = \log \mathcal N(u;\, \mu, s^2) - \log\bigl(1 - \tanh^2 u\bigr),\qquad a = \tanh u,$$
#
# summed over the dimensions. `tanh_gaussian_log_prob` computes the correction as
# 2 (log 2 − u − softplus(−2u)), which is the same number but stays finite when tanh(u) rounds to ±1.
# Check it against a density obtained without the formula: the CDF of a is
# F(a) = Φ((atanh a − μ)/s), and its numerical derivative must equal exp(log π(a)).

# %%
from scipy.stats import norm

mu, s = 0.3, 0.5
a_grid = np.linspace(-0.99, 0.99, 9)
eps = 1e-5
cdf = lambda a: norm.cdf((np.arctanh(a) - mu) / s)
finite_diff = (cdf(a_grid + eps) - cdf(a_grid - eps)) / (2 * eps)
u_grid = torch.tensor(np.arctanh(a_grid)).unsqueeze(-1)                       # (9, 1): one action dimension
library = tanh_gaussian_log_prob(u_grid, torch.full_like(u_grid, mu), torch.full_like(u_grid, math.log(s))).exp()
print("a              ", a_grid.round(3))
print("dF/da (numeric)", finite_diff.round(4))
print("exp(log pi(a)) ", library.numpy().round(4))
print("largest difference:", f"{np.abs(finite_diff - library.numpy()).max():.1e}")
a_fine = np.linspace(-1 + 1e-9, 1 - 1e-9, 200_001)
u_fine = torch.tensor(np.arctanh(a_fine)).unsqueeze(-1)
density = tanh_gaussian_log_prob(u_fine, torch.full_like(u_fine, mu), torch.full_like(u_fine, math.log(s))).exp()
print("integral of the density over (-1, 1):", round(float(np.trapezoid(density.numpy(), a_fine)), 6))

u32 = torch.tensor([0.5, 5.0, 9.0, 10.0, 20.0])
print("\nlog(1 - tanh(u)^2) for u =", u32.tolist())
print("  naive float32:", [round(v, 3) for v in torch.log(1 - torch.tanh(u32) ** 2).tolist()])
print("  stable form:  ", [round(v, 3) for v in (2 * (math.log(2) - u32 - torch.nn.functional.softplus(-2 * u32))).tolist()])

# %% [markdown]
# The naive form is already wrong at u = 9 and −∞ from u = 10; a saturated actor would then send an
# infinite entropy term into both losses. `tanh_gaussian_log_prob` is the density of tanh(u) in [−1, 1]^d;
# the agent then scores actions in the env's units, as the authors' code does, by subtracting the constant
# log-Jacobian of the scaling to the task's box (`log_prob="env"`; the module docstring of
# [`agents/sac.py`](../lsrl_lab/agents/sac.py) says what that changes: nothing for boxes of ±1, an offset
# in the critic target on Humanoid's ±0.4; `log_prob="tanh"` leaves it out).
#
# ### 2.3 The policy criterion: a KL instead of a mismatch ratio (Sec. 4.2)
#
# "For continuous actions, we use KL-divergence to measure the policy differences" (Sec. 4.2). The
# library's δ ([protocol §2](../docs/protocol.md)) is KL(π_onl ‖ π_dep) of the two actors' pre-tanh Gaussians, averaged over a
# batch B of recent states and over the action dimensions; switch when δ ≥ σ_p. For one dimension,
# with p = N(μ_p, s_p²) and q = N(μ_q, s_q²):
#
# $$\log\frac{p(u)}{q(u)} = \log\frac{s_q}{s_p} - \frac{(u-\mu_p)^2}{2 s_p^2} + \frac{(u-\mu_q)^2}{2 s_q^2},$$
#
# and taking E_p with E_p[(u − μ_p)²] = s_p², E_p[(u − μ_q)²] = s_p² + (μ_p − μ_q)²:
#
# $$\mathrm{KL}(p\,\|\,q) = \log\frac{s_q}{s_p} + \frac{s_p^2 + (\mu_p - \mu_q)^2}{2 s_q^2} - \frac12 .$$
#
# A diagonal Gaussian's KL is the sum of these over the dimensions (they are independent); δ takes
# their mean. A hand example, the library's `gaussian_kl`, and a Monte Carlo estimate:

# %%
mu_p, s_p, mu_q, s_q = 0.3, 0.5, -0.2, 0.8
by_hand = math.log(s_q / s_p) + (s_p**2 + (mu_p - mu_q) ** 2) / (2 * s_q**2) - 0.5
lib_kl = float(gaussian_kl(torch.tensor(mu_p), torch.tensor(math.log(s_p)), torch.tensor(mu_q), torch.tensor(math.log(s_q))))
print(f"by hand: ln(0.8/0.5) + (0.25 + 0.25)/(2 * 0.64) - 0.5 = {math.log(1.6):.6f} + {0.5 / 1.28:.6f} - 0.5 "
      f"= {by_hand:.6f}")
print(f"gaussian_kl:                                        {lib_kl:.6f}")
gen = torch.Generator().manual_seed(0)
u = mu_p + s_p * torch.randn(200_000, 1, generator=gen, dtype=torch.float64)
log_ratio = (tanh_gaussian_log_prob(u, torch.full_like(u, mu_p), torch.full_like(u, math.log(s_p)))
             - tanh_gaussian_log_prob(u, torch.full_like(u, mu_q), torch.full_like(u, math.log(s_q))))
print(f"Monte Carlo E_p[log pi_p(a) - log pi_q(a)] over tanh-squashed actions: {float(log_ratio.mean()):.4f} "
      f"± {float(log_ratio.std()) / math.sqrt(len(u)):.4f}")

# %% [markdown]
# The Monte Carlo estimate scored the *squashed* actions a = tanh(u) with the tanh densities of
# section 2.2, and it agrees with the Gaussian formula: KL is invariant under an invertible map
# (the Jacobian appears in both densities and cancels in the ratio), and tanh followed by the scaling
# to the box is invertible. So the KL of the pre-tanh Gaussians *is* the KL of the two actors' action
# distributions, not an approximation of it (the agent's final clip to the box only catches
# round-off).
#
# **Why σ_p = 1.5 is not a mismatch ratio.** For discrete actions δ is a fraction of states in [0, 1]:
# σ_p = 0.5 means "half of the states now get another greedy action". A KL is measured in nats and is
# unbounded. With equal spreads s, KL = Δ²/(2s²) for a mean shift Δ, so δ = 1.5 means the means moved
# by √3 ≈ 1.7 standard deviations in an average dimension — a large change of behaviour. And the same
# shift Δ in action units weighs more as the deployed actor grows confident (s shrinks over training),
# while two actors saturated at the box edge can be far apart in KL and identical in the torques they
# send:

# %%
print("equal spreads, mean shift in standard deviations -> KL (nats):")
for shift in (0.5, 1.0, math.sqrt(3), 2.0, 3.0):
    kl = float(gaussian_kl(torch.tensor(shift), torch.tensor(0.0), torch.tensor(0.0), torch.tensor(0.0)))
    print(f"  {shift:>5.2f} sd -> {kl:.3f}" + ("   <- sigma_p = 1.5" if abs(kl - 1.5) < 1e-6 else ""))
print("the same mean shift 0.2, both spreads s shrinking:")
for spread in (1.0, 0.3, 0.1, 0.03):
    kl = float(gaussian_kl(torch.tensor(0.2), torch.tensor(math.log(spread)), torch.tensor(0.0), torch.tensor(math.log(spread))))
    print(f"  s = {spread:<5} -> KL {kl:8.3f}")
kl_sat = float(gaussian_kl(torch.tensor(5.0), torch.tensor(math.log(0.5)), torch.tensor(8.0), torch.tensor(math.log(0.5))))
print(f"means 5 and 8 (s = 0.5): KL {kl_sat:.1f} nats, mean actions tanh(5) = {math.tanh(5):.5f}, "
      f"tanh(8) = {math.tanh(8):.5f}")

# %% [markdown]
# So a σ_p that suits one task, one phase of training or one action dimensionality says little about
# another, and the paper's three candidates σ_p ∈ {0.5, 1.0, 1.5} ("the thresholds of KL", App. B.4)
# share nothing with the mismatch ratios {0.25, 0.5} tried on GYMIC and Atari. The library's default
# for MuJoCo is the largest, 1.5 nats (`Policy.defaults` in [`criteria/policy.py`](../lsrl_lab/criteria/policy.py)).
#
# ### 2.4 The feature criterion reads the actor (Sec. 4.3)
#
# The paper takes "the final hidden layer of the Q-network" — written for Rainbow, where the Q-network
# *is* the policy. In SAC the deployed policy is the actor; the critics are never deployed, so their
# features would say how the learning machinery changed, not how the behaviour in the world would.
# The authors' SAC code, and the library, read the actor's last hidden layer: 256 ReLU units
# (`SACAgent.features`). Bind the library's policy and feature criteria to the agent of section 2.1
# and measure both statistics on a batch of its recent states — before and after a switch:

# %%
rng = np.random.default_rng(0)
policy_crit = criteria.make("policy", sigma_p=1.5)
feature_crit = criteria.make("feature", sigma_f=0.90)
for c in (policy_crit, feature_crit):
    c.bind(agent, rng)
states = agent.recent_states(64, 1_000, rng)
f_onl = agent.outputs("online", states, "encoder")
print(f"batch B: {tuple(states.shape)} (states, stack, observation); actor features f(x): {tuple(f_onl.shape)}")
with torch.no_grad():
    per_dim = gaussian_kl(*agent.online(states), *agent.deployed(states))   # (B, d_a)
print(f"{f'after {agent.updates} updates:':<18} delta = mean KL = {policy_crit.statistic(states):.4f} nats "
      f"(by hand from gaussian_kl: {float(per_dim.mean()):.4f}; per dimension {per_dim.mean(0).numpy().round(4)}), "
      f"sim(B) = {feature_crit.statistic(states):.4f}")
print(f"{'':<18} delta is {policy_crit.statistic(states) / policy_crit.sigma_p:.0%} of sigma_p = {policy_crit.sigma_p}")
agent.deploy()
print(f"{'after deploy():':<18} delta = {policy_crit.statistic(states):.4f}, "
      f"sim(B) = {feature_crit.statistic(states):.4f}")

# %% [markdown]
# After two bursts (100 updates) the actor's output has barely moved — δ is about a tenth of
# σ_p = 1.5 (the printed fraction; one action dimension carries most of it) — while its hidden
# features have turned a lot (a mean cosine well below σ_f = 0.90). Early in training Adam's steps of lr = 10⁻³ are large beside the initial weights of a
# 256-unit layer, so the features rotate fast, and much of that rotation does not reach the Gaussian's
# mean and spread. On SAC the two criteria therefore behave very differently from the start of
# learning; section 3 shows it over a run.
#
# ### 2.5 Visitation and info with a real-valued action (Sec. 4.4)
#
# Both criteria of Sec. 4.4 were defined with a discrete action in mind: visitation counts pairs
# (φ(x), a) with φ(x) = sign(A g(x)), and info builds Λ_h = λI + Σ ψψᵀ with ψ = [φ(x), a]. With a
# continuous a:
#
# * **visitation** hashes the concatenation [x; a] with its own projection (k = 32 bits of an
#   (obs + action)-dimensional input), the authors' SAC choice — counting exact real-valued actions
#   would never see a repeat;
# * **info**, in its MuJoCo default `form="sac"` (the authors' SAC code, [protocol §2](../docs/protocol.md)),
#   projects [x; a] jointly too, ψ = B·[x; a] with a raw k-row projection, so each Λ_b (one per bucket
#   of 10 timesteps, no λI) is k × k whatever d_a; the paper's text, `form="text"`, puts the action
#   vector itself into ψ = [φ(x), a], so its Λ_h is (k + d_a) × (k + d_a).

# %%
visit_crit = criteria.make("visitation")
info_crit = criteria.make("info", form="sac")                   # make_config's MuJoCo default
info_text = criteria.make("info", form="text")
for c in (visit_crit, info_crit, info_text):
    c.bind(agent, np.random.default_rng(1))
assert lsrl_lab.make_config(DEMO_ENV, "info").criterion_params == {"form": "sac"}
print(f"visitation hashes [x; a]: SimHash({visit_crit.hash.input_dim} inputs -> {visit_crit.hash.hash_dim} bits)")
print(f"info, form 'sac': psi = B [x; a] (SimHash({info_crit.hash.input_dim} inputs -> {info_crit.hash_dim} rows, raw)) "
      f"-> Lambda_b is {info_crit.dim} x {info_crit.dim}")
print(f"info, form 'text': psi = [phi(x) ({info_text.hash_dim} signs), a ({agent.action_dim} numbers)] -> "
      f"Lambda_h is {info_text.dim} x {info_text.dim}")
for task in ("Swimmer", "Humanoid"):
    d_a = make_env(f"mujoco:{task}").action_space.shape[0]
    print(f"  {task}: form 'text' Lambda_h is {info_text.hash_dim + d_a} x {info_text.hash_dim + d_a}, "
          f"form 'sac' Lambda_b {info_crit.hash_dim} x {info_crit.hash_dim}")

# %% [markdown]
# How often does a hashed [x; a] repeat? Hash the 600 transitions the agent of section 2.1 collected
# (random actions), with and without the action:

# %%
keys_xa = [visit_crit.key(x, a) for x, a in pairs]
keys_x = [info_text.hash.key(x) for x, _ in pairs]
print(f"{len(pairs)} transitions: {len(set(keys_xa))} distinct hashed [x; a] pairs, {len(set(keys_x))} distinct hashed "
      f"states phi(x)")

# %% [markdown]
# Almost every pair is new. A new pair has count 1, and 1 is a power of 2: visitation says "deploy" at
# nearly every env step. The only thing that stops it costing one switch per env step is the
# counting rule of Eq. 1 ([protocol §1](../docs/protocol.md)): a deployment with no update since the last one changes nothing
# and is not counted. So visitation should cost about what None costs — one switch per burst of
# updates. (The hashed *states* repeat more often: Hopper starts every episode from nearly the same
# pose, and random actions make it fall within a few dozen steps.)
#
# ## 3. SAC under every criterion on Hopper
#
# Each run's frozen config comes from `make_config`; the smoke preset shortens the warm-up to 500 env
# steps and uses smaller batches B (64 states from the last 1 000) and FIX_100, so that every
# criterion has something to do in a short run; at the smoke budget the lesson cuts the preset's 2 000
# env steps to 1 000 (`RUN_STEPS`), 10 bursts of 50 updates. σ_p = 1.5 and σ_f = 0.90 are the MuJoCo values
# of every preset.

# %%
ENVS = [f"mujoco:{t}" for t in TASKS]
configs = [lsrl_lab.make_config(e, c, preset=PRESET, seed=s, **RUN_STEPS)
           for e in ENVS for c in CRITERIA for s in SEEDS]
first = configs[0]
K, L = first.total_steps, first.agent.learning_starts
print(f"preset {PRESET!r}: K = {K:,} env steps, warm-up {L:,}, then {first.agent.gradient_steps} updates every "
      f"{first.agent.update_every} env steps; evaluation every {first.eval_every:,} env steps over "
      f"{first.eval_episodes} episodes; {len(configs)} runs")
for c in configs[: len(CRITERIA) * len(SEEDS): len(SEEDS)]:
    print(f"  {c.criterion:<11} {c.criterion_params}")

# %% [markdown]
# ### 3.1 What a run costs
#
# Time a short slice of a **paper-preset** run on each task (the paper's networks, batch and 50/50
# schedule; only the warm-up, the replay size and the evaluations are cut) and extrapolate by env
# steps. Updates dominate: 50 gradient steps of two critics and an actor per 50 env steps, each
# several milliseconds on one core, against tens to hundreds of µs for an env step. The slice's time
# includes one evaluation episode, so it errs slightly high. Evaluations of a paper run add at most
# 150 × 10 episodes × 1000 env steps of acting; that bound is included below.

# %%
SLICE_WARMUP = 200
per_step_s, eval_step_s = {}, {}
for task in TASKS:
    cfg = lsrl_lab.make_config(f"mujoco:{task}", "none", preset="paper", seed=0,
                               total_steps=SLICE_WARMUP + SLICE_STEPS, learning_starts=SLICE_WARMUP,
                               eval_every=SLICE_WARMUP + SLICE_STEPS, eval_episodes=1, replay_capacity=20_000)
    probe = lsrl_lab.train(cfg)
    per_step_s[task] = probe.wall_time / SLICE_STEPS        # s per env step with 50 updates per 50 env steps
    timing_env = make_env(cfg.env)
    timing_agent = lsrl_lab.runs.build_agent(cfg, timing_env)
    x = np.zeros(timing_agent.obs_shape, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(500):
        timing_agent.act(x, deterministic=True)
    eval_step_s[task] = (time.perf_counter() - start) / 500 + env_step_s[task]

paper = {t: lsrl_lab.make_config(f"mujoco:{t}", "none", preset="paper") for t in TASKS}


def paper_run_seconds(task):
    c = paper[task]
    learning = (c.total_steps - c.agent.learning_starts) * per_step_s[task]
    warmup = c.agent.learning_starts * env_step_s[task]
    evals = (c.total_steps // c.eval_every + 1) * c.eval_episodes * 1000 * eval_step_s[task]  # an upper bound
    return learning + warmup + evals


print(f"{'task':<12} {'per env step':>13} {'one paper run':>14} {'replay memory':>14}")
for task in TASKS:
    c = paper[task]
    obs_dim = make_env(c.env).observation_space.shape[0]
    print(f"{task:<12} {per_step_s[task] * 1e3:>10.2f} ms {paper_run_seconds(task) / 3600:>12.2f} h "
          f"{c.agent.replay_capacity * obs_dim * 4 / 1e9:>11.2f} GB")
bench_hours = sum(paper_run_seconds(t) for t in TASKS) / len(TASKS) / 3600
print(f"\nthe full benchmark, 6 tasks x 6 criteria x 3 seeds = 108 runs: about {108 * bench_hours:.0f} h of one core "
      f"(mean over {'the tasks timed here' if len(TASKS) < 6 else 'the six tasks'}), "
      f"{108 * bench_hours / 2 / 24:.1f} days two at a time")

# %% [markdown]
# Now the runs this notebook will train. In smoke mode they go to a temporary folder. In full mode
# they go to `runs/lessons-mujoco-paper/` (git-ignored): every run folder found there whose config is
# exactly one of these is reused, and only the missing runs are trained
# — `compare` writes each run folder as soon as that run is complete, so an interrupted session loses
# at most the runs in flight. The estimate assumes `JOBS` runs at a time get one core each.

# %%
if LSRL_SMOKE:
    RUN_DIR = Path(tempfile.mkdtemp(prefix="lsrl-04-"))
else:
    RUN_DIR = Path("..") / "runs" / "lessons-mujoco-paper"
found = lsrl_lab.runs.load_runs(RUN_DIR) if RUN_DIR.is_dir() else []
reuse = [next((r for r in found if r.config == c), None) for c in configs]
to_train = [c for c, r in zip(configs, reuse) if r is None]
seconds = [((c.total_steps - c.agent.learning_starts) * per_step_s[c.env.partition(":")[2]]) for c in to_train]
estimate = sum(seconds) / min(JOBS, max(len(to_train), 1))
print(f"{len(configs) - len(to_train)} of {len(configs)} runs already in {RUN_DIR}; {len(to_train)} to train, "
      f"{JOBS} at a time: about {estimate / 60:.1f} min" + ("" if LSRL_SMOKE else f" ({estimate / 3600:.1f} h)"))

# %% [markdown]
# ### 3.2 Train

# %%
start = time.perf_counter()
trained = lsrl_lab.compare(to_train, out_dir=RUN_DIR, jobs=JOBS) if to_train else []
fresh = iter(trained)
results = [r if r is not None else next(fresh) for r in reuse]
print(f"trained {len(trained)} runs in {time.perf_counter() - start:.0f} s; {len(results)} runs in {RUN_DIR}")
for r in results:
    s = r.summary()
    print(f"  {s['env']:<18} {s['criterion']:<11} seed {s['seed']}  cost {s['switching_cost']:>6}  "
          f"final reward {s['final_reward']:>8.1f}  {s['sps']} env steps/s  ({s['wall_time_s']:.0f} s)")

# %% [markdown]
# ### 3.3 What each switch log shows
#
# Every run records the env step of each switch (`switch_steps`), whether it was forced, and the
# statistic the criterion saw. Each criterion leaves its own signature, and each can be checked
# against its rule (Alg. 2, [protocol §1–§2](../docs/protocol.md)):

# %%
SHOW_ENV = DEMO_ENV if DEMO_ENV in ENVS else ENVS[0]
demo = {r.config.criterion: r for r in results if r.config.env == SHOW_ENV and r.config.seed == SEEDS[0]}
cfg0 = demo["none"].config
K0, L0, U0 = cfg0.total_steps, cfg0.agent.learning_starts, cfg0.agent.update_every
bursts = np.arange((L0 // U0 + 1) * U0, K0 + 1, U0)


def show(name, r, note):
    st = r.switch_steps
    print(f"{name:<11} cost {r.switching_cost:>6}  first switches {st[:6].tolist()}{' ...' if len(st) > 6 else ''}")
    print(f"{'':<11} {note}")


r = demo["none"]
show("none", r, f"exactly the {len(bursts)} bursts of updates (every {U0} env steps after the {L0}-step warm-up): "
     f"{np.array_equal(r.switch_steps, bursts)}")
r = demo["fix"]
n = r.config.criterion_params["n"]
show("fix", r, f"all at multiples of n = {n}: {bool(np.all(r.switch_steps % n == 0))}; (K - warm-up)/n = {(K0 - L0) // n}"
     f" (k = {L0} is a multiple too, but nothing has been learned yet)")
r = demo["policy"]
every = r.config.criterion_params.get("check_every", 32)
show("policy", r, f"checked every {every} env steps ({len(r.trace)} checks); largest delta {np.nanmax(r.trace[:, 1]) if len(r.trace) else float('nan'):.3f} "
     f"nats against sigma_p = {r.config.criterion_params['sigma_p']}")
r = demo["feature"]
ends = r.episode_returns[:, 0]
at_reset = np.isin(r.switch_steps, ends)
show("feature", r, f"checked at episode ends ({len(r.trace)} checks); switches at an episode end: {int(at_reset.sum())}, "
     f"forced: {int(r.switch_forced.sum())}; sim(B) at the switches {np.round(r.switch_statistic[:4], 3).tolist()}")
r = demo["visitation"]
counts = r.trace[:, 1]
show("visitation", r, f"hashed pair new (count 1) at {np.mean(counts == 1):.1%} of the {len(counts)} env steps; "
     f"switches {r.switching_cost} vs None's {demo['none'].switching_cost} (at most one per burst)")
r = demo["info"]
growth = r.trace[:, 1]                            # det(Lambda_b + I) / its value at the bucket's reference
show("info", r, f"{len(growth)} checks, {int(np.isinf(growth).sum())} of them on a bucket with no reference yet "
     f"(growth inf); growth at the first switches {np.round(r.switch_statistic[:6], 1).tolist()} (flag at >= 2x)")

# %% [markdown]
# Reading them:
#
# * **None** is FIX_1 in env steps but costs one switch per *burst*: after a burst the deployed actor
#   is refreshed once, and the next 49 "deploys" copy identical parameters, which Eq. 1 does not count.
#   A paper run therefore costs None (1.5M − 10K)/50 = 29 800 switches, not 1.5M
#   ([the cost convention](../docs/protocol.md#the-cost-convention)).
# * **FIX_n** switches at multiples of n (here the smoke preset's n = 100; the paper's FIX_1000 costs
#   1 490 switches in a paper run).
# * **Policy** checks every 32 env steps; whether it ever switches depends on how fast the KL grows
#   (section 3.4).
# * **Feature** checks only when an episode ends (reset-checking, Sec. 4.3), and forces a deployment
#   when 300 env steps pass without a check (smoke preset; 10 000 in the paper preset). On Swimmer and
#   HalfCheetah every episode is 1000 env steps long, so it is checked at most once per 1000.
# * **Visitation** fires on nearly every env step, because nearly every hashed [x; a] is new; its cost
#   is capped only by the update schedule, so it sits on top of None. What the exponential schedule of
#   Bai et al. (2019) bounds is the number of switches *per (state, action) pair*; with a hash under
#   which almost every pair is new, that bound says nothing.
# * **Info** (`form="sac"`) keeps one Λ_b = Σψψᵀ per bucket of 10 timesteps and checks a bucket, once
#   learning has started, at its last timestep and at episode ends. It flags when the bucket has no
#   reference yet (growth ∞ in the trace) or when det(Λ_b + I) has at least doubled since the bucket's
#   own last flag, and each flag stores that bucket's reference. log det(Λ_b + I) grows from the first
#   visit, each by less as the bucket fills, so a bucket's doublings come further and further apart and
#   the cost grows with the logarithm of its visits. (The paper's text form instead waits for
#   λ_min(Λ_h) to double from λ = 1, which cannot happen before the ψ's seen at one timestep h span all
#   k + d_a = 35 directions on Hopper; lesson 03, section 3.5, shows that on Pong.)
#
# ### 3.4 The policy criterion's KL, against its threshold
#
# With σ_p = 1.5 the smoke run may never switch: the trace below is then KL(π_onl ‖ π_init) — how
# far the online actor has drifted from the initial deployed actor. To show the mechanics, the same
# run is repeated with σ_p lowered to `LOW_SIGMA_P` (a lesson-only value: the paper tried 0.5, 1.0
# and 1.5), for the first `LOW_SIGMA_P_STEPS` env steps. Both are smoke-preset runs of the same seed,
# so they are identical up to the first switch.

# %%
mech_default = lsrl_lab.make_config(DEMO_ENV, "policy", preset="smoke", seed=0, total_steps=LOW_SIGMA_P_STEPS)
mech_low = lsrl_lab.make_config(DEMO_ENV, "policy", preset="smoke", seed=0, sigma_p=LOW_SIGMA_P,
                                total_steps=LOW_SIGMA_P_STEPS)
mech = [next((r for r in results if r.config == c), None) or lsrl_lab.train(c) for c in (mech_default, mech_low)]
fig, ax = plt.subplots(figsize=(8, 3.6))
for r, color in zip(mech, ("#ff7f0e", "#1f77b4")):
    sp = r.config.criterion_params["sigma_p"]
    ax.plot(r.trace[:, 0], r.trace[:, 1], ".-", ms=3, lw=0.8, color=color,
            label=f"delta, sigma_p = {sp} ({r.switching_cost} switches)")
    ax.axhline(sp, color=color, ls="--", lw=0.8)
    for s in r.switch_steps:
        ax.axvline(s, color=color, alpha=0.3, lw=0.8)
ax.set(xlabel="env steps", ylabel="mean KL(pi_onl || pi_dep), nats", yscale="log",
       title=f"policy criterion on {DEMO_TASK}, preset 'smoke' (dashed: thresholds; vertical: switches)")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
same_span = mech[0].trace[mech[0].trace[:, 0] <= LOW_SIGMA_P_STEPS]
replayed = widgets.replay_threshold(same_span, LOW_SIGMA_P, "ge")
print(f"replaying sigma_p = {LOW_SIGMA_P} on the sigma_p = {mech_default.criterion_params['sigma_p']} trace: first switch at "
      f"{replayed.steps[0] if replayed.count else None}; the real run's first switch: "
      f"{mech[1].switch_steps[0] if mech[1].switching_cost else None}; switches {replayed.count} replayed vs "
      f"{mech[1].switching_cost} real")

# %% [markdown]
# The lowered run's KL is a sawtooth: each switch makes the two actors equal (δ = 0), and δ climbs
# again as the online actor learns. A replay of the recorded trace finds the first switch exactly (the
# two runs are the same until then) and over-counts afterwards — the recorded δ never resets (lesson
# 02, section 5, explains the general limit). The slope of the σ_p = 1.5 trace is the lesson: in
# the smoke run, 750 updates move the actor by well under 1.5 nats, so this threshold waits until
# the online actor has drifted far from the deployed one, and then replaces it in one big jump. That
# is one plausible reading of the paper's remark that the policy-based criterion "produces the most
# unstable training" (Sec. 5.3); exercise 3 tests it on longer runs.
#
# ### 3.5 The RSI table
#
# `summarize` averages R (the mean evaluation return over the last 10% of training) and C (the final
# switching cost) over seeds, per task, and computes RSI (Eq. 2, σ = 0.2) with two references: Ĉ =
# the measured cost of the None run (the library's default) and Ĉ = K − warm-up, the paper's MuJoCo
# convention ("RSI (C=K)"; FIX_1000's RSI of 6.91 = ln 1000 in Table 1 is that convention; the whole
# account: [protocol §1, the cost convention](../docs/protocol.md#the-cost-convention)). With
# `LSRL_SMOKE=1` the rewards of 1 000-step runs mean nothing; the costs already show the ordering.

# %%
table = {}
for e in ENVS:
    rows = lsrl_lab.results.summarize([r for r in results if r.config.env == e])
    table[e.partition(":")[2]] = {row["criterion"]: row for row in rows}
    print(f"{e}\n{lsrl_lab.results.format_table(rows)}\n")
res = {t: {c: (row["reward"], row["cost"]) for c, row in rows.items()} for t, rows in table.items()}
k_minus_l = {e.partition(":")[2]: float(c.total_steps - c.agent.learning_starts)
             for e in ENVS for c in configs if c.env == e and c.criterion == "none"}
avg_run = metrics.rsi_table(res)
avg_env = metrics.rsi_table(res, ref_cost=k_minus_l)
PAPER_RSI = {"feature": 8.20, "policy": 3.45, "info": 4.83, "visitation": 1.92, "fix": 6.91}
print(f"domain average over {len(table)} task(s)   {'RSI':>6} {'RSI (C=K)':>10} {'paper Table 1':>14}")
for c in CRITERIA[1:]:
    print(f"  {c:<33} {avg_run[c]['average']:>6.2f} {avg_env[c]['average']:>10.2f} {PAPER_RSI[c]:>14.2f}")

# %% [markdown]
# Two things to read in these columns. First, under Ĉ = K − warm-up even None scores ln 50 ≈ 3.9:
# Eq. 1 as counted here gives it one switch per burst of 50 updates, so the paper's convention credits every criterion with a factor of 50 that the 50/50
# schedule provides for free. Second, that floor is at odds with the paper's MuJoCo Visitation entry.
# With at most one switch per burst, each task's Visitation RSI under Ĉ = K is either 0 (reward test
# failed) or at least ln 50 ≈ 3.9 with Ĉ/C ≥ 50. An average RSI of 1.92 over six tasks (Table 1)
# then allows at most two passing tasks, at ln Ĉ/C ≈ 5.8 each on average, and those alone would push
# the no-log average (App. C.1) above 100 — the paper reports 10. The paper's numbers fit costs well
# above one switch per 50 env steps, e.g. counting every deployment, changed or not (which also makes
# None cost K and explains the Ĉ = K convention); the library follows Eq. 1 ([protocol §1](../docs/protocol.md)). Lesson 06
# compares the conventions on full runs.
#
# ## 4. Fig. 5: reward and switching cost per task
#
# `plots.plot_grid` draws Fig. 5: for each task the deployed actor's evaluation return (top; mean ±
# std over seeds) above the switching cost on a log scale (bottom). First from the runs this
# repository ships (`results/mujoco/`: the reduced benchmark, Hopper and HalfCheetah × six criteria ×
# 3 seeds, 100K env steps per run where the paper runs 1.5M, evaluated every 2K env steps so that each
# run's R averages 5 evaluations), whatever your budget. The title says
# which criteria and seeds each task holds. `results/README.md` gives the machine and the dates and
# sets each of the paper's MuJoCo findings against these runs; `lsrl-lab report results/mujoco`
# regenerates the figure and its tables from a clean clone.

# %%
shipped, shipped_budget = lsrl_lab.reporting.shipped_runs("mujoco")
fig = plots.plot_grid(shipped, ncols=3, title=f"Fig. 5 from the shipped runs ({shipped_budget})\n"
                                              f"{lsrl_lab.reporting.coverage(shipped)}")
plt.show()
print(lsrl_lab.reporting.task_table(shipped))
print("\nHow much each criterion's evaluation curve moves between evaluations (protocol §5; the paper judges "
      "this by eye):\n" + lsrl_lab.reporting.fluctuation_table(shipped))
print("\nThe Policy runs' switches, and the largest KL delta their trace reached after the last one:")
for r in sorted((r for r in shipped if r.config.criterion == "policy"), key=lambda r: (r.config.env, r.config.seed)):
    after = r.trace[r.trace[:, 0] > (r.switch_steps[-1] if r.switching_cost else 0)]
    print(f"  {r.config.env.partition(':')[2]:<12} seed {r.config.seed}: {r.switching_cost:>4} switches, the last at "
          f"env step {int(r.switch_steps[-1]) if r.switching_cost else '-'}; max delta after it "
          f"{after[:, 1].max():.2f} nats (sigma_p = {r.config.criterion_params['sigma_p']}); R {r.final_reward:,.1f}")

# %% [markdown]
# **Why Policy stalls on HalfCheetah.** The paper calls the policy criterion "the most unstable
# training"; the shipped runs show the opposite failure. On HalfCheetah Policy deploys 3–7 times, all
# before 29.2K env steps (the last lines above), and then never again: after its last switch the KL δ
# between the online and the deployed actor climbs to 1.2–1.4 nats and stays below σ_p = 1.5 for
# the remaining 70K env steps or more, so the deployed actor stays at its early level (R 826, 2,495
# and 2,691 for the three seeds against None's 5,863; fluctuation 0.31 of None's, `results/README.md`).
# Nothing in the rule forces a deployment, and every transition comes from the deployed actor, so a
# threshold the drift does not reach freezes the behaviour: section 3.4 showed that 1,500 updates move
# the actor by well under 1.5 nats. On Hopper, where δ crosses 1.5 between 45 and 142 times per run,
# Policy keeps deploying to the end and its fluctuation is 0.40 of None's. So at this budget Policy
# stalls rather than oscillates; whether a paper-length run (1.5M env steps) lets δ reach σ_p again
# is open here (exercise 3 varies σ_p).

# %% [markdown]
# At 100K env steps (a fifteenth of a paper run, 95K of them learning) the reward curves are the
# start of learning and the costs are those of 1,900 bursts of 50 updates. Whatever the budget, None's cost is
# one switch per 50 env steps after the warm-up and FIX_n's a staircase below it. The fluctuation is
# in return units, so a run that learns less also moves less: read it next to R, not alone.
#
# Next, the same figure from the runs this notebook trained, at your budget. In smoke mode it has one
# task and 1 000 env steps: its reward curves are noise; the costs show each criterion's mechanics only.

# %%
caption = {"smoke": "smoke budget: noise, not a finding", "quick": "quick budget: smoke-sized runs, not a finding"}
fig = plots.plot_grid(results, envs=ENVS, ncols=3,
                      title=f"your run: MuJoCo, SAC, preset {PRESET!r}, seeds {list(SEEDS)} "
                            f"({caption.get(BUDGET, 'the paper budget')})")
plt.show()

# %% [markdown]
# What to look for: None's cost climbs by one switch per 50 env steps after the warm-up, FIX_n's is
# a staircase below it, Visitation on top of None; Feature, Policy and Info decide for
# themselves. Over a paper run Feature and Policy should sit orders of magnitude lower, Info in the
# authors' form only a few times lower (the paper's MuJoCo Info RSI implies about 11K switches per
# 1.5M env steps, against None's 29 800; the shipped quick runs: 1,737 and 1,172 against 1,900).
# In the paper's Fig. 5 (Sec. 5.3): "the feature-based solution achieves the lowest switching cost
# among all the baseline methods while the policy-based solution produces the most unstable training",
# and FIX, with a
# higher cost than Feature, "has the less training fluctuations". The next cell computes those
# comparisons from this notebook's runs, whatever the budget.

# %%
def fluctuation(runs):
    """metrics.fluctuation (mean |change| between consecutive evaluations), averaged over seeds."""
    return float(np.mean([metrics.fluctuation(r.eval_curve[:, 1]) for r in runs]))


for e in ENVS:
    runs = [r for r in results if r.config.env == e]
    rows = table[e.partition(":")[2]]
    by_cost = sorted((c for c in CRITERIA if c != "none"), key=lambda c: rows[c]["cost"])
    fluct = {c: fluctuation([r for r in runs if r.config.criterion == c]) for c in CRITERIA}
    print(f"{e}: lowest cost {by_cost[0]} ({rows[by_cost[0]]['cost']:.0f}); feature ranks "
          f"{by_cost.index('feature') + 1} of 5 ({rows['feature']['cost']:.0f} vs FIX {rows['fix']['cost']:.0f}, "
          f"None {rows['none']['cost']:.0f})")
    print("   fluctuation of the evaluation curve: " + ", ".join(f"{c} {fluct[c]:.1f}" for c in
          sorted(fluct, key=fluct.get, reverse=True)) + f"  (most: {max(fluct, key=fluct.get)})")
if LSRL_SMOKE:
    print("\n(smoke: 3 evaluations of 2 episodes per run; the fluctuations are noise, the cost ranks are real)")

# %% [markdown]
# The paper's t-test claim for MuJoCo — significant differences in switching cost between every pair
# of criteria (Sec. 5.3) — needs the three seeds of every task; lesson 06 runs it on a results folder.
#
# ## 5. Running the full benchmark
#
# **What it costs.** The paper's protocol is 6 tasks × 6 criteria × 3 seeds = 108 runs of 1.5M env
# steps. Measured on this course's 2-core development machine (x86-64, torch 2.13 CPU, one thread per
# run):
#
# * [`benchmarks/bench_sac.py`](../benchmarks/bench_sac.py) (HalfCheetah, paper preset, warm-up cut
#   to 1 000 env steps; medians of 3, the criteria's runs interleaved), on a quiet machine on
#   2026-12-15: HalfCheetah's env alone 44 µs per step; the deployed actor acting alone 59 µs; **one
#   SAC update** (two critics, the actor, the Polyak step, batch 128, sampling included) **5.5 ms**;
#   the loop under None, learning on, **146 env steps/s, 82% of its compute bound** (the same loop
#   measured 145–174 env steps/s in `bench_peers.py` minutes later: this VM's timings move by ±10%).
#   Its projection: **2.3 h per paper run** as a compute bound, about 2.8 h at the loop's speed, 250–300
#   core-hours for the 108. FIX, Policy, Feature and Visitation ran at 101–108% of None's env steps/s
#   (within the noise), Info at 88%.
# * The slice of section 3.1 gave 5.4–6.3 ms per env step on Hopper and 6.4–7.7 ms on Swimmer,
#   depending on the load, i.e. **2.3–3.2 h per paper run**, almost all of it the 29 800 bursts of 50
#   updates (≈ 1.49M gradient steps).
# * So the whole benchmark is **about 250–350 core-hours (250–300 measured quiet): 5–7 days with two runs at a time** on 2
#   cores. The env's share is small even on Ant and Humanoid (≈ 0.2 ms per step against ≈ 6 ms of
#   updates, section 1's table). Your own figures are the ones section 3.1 printed.
#
# The library runs SAC on the CPU with one torch thread per run, so more cores help one run per core.
# Memory is the replay: 1M observations of float32 per run, ≈ 1.4 GB for Humanoid's 348-d
# observations, under 0.5 GB for the others.
#
# **How to run it.** The command line trains and writes one run folder per run, each one complete
# or absent; point `--out` at this notebook's folder and a later full-mode run of this notebook
# reuses them (the config of each folder must equal the notebook's, which it does for the paper preset
# without `--set`):
#
# ```bash
# for task in Swimmer HalfCheetah Ant Walker2d Hopper Humanoid; do
#     lsrl-lab compare --env mujoco:$task --criteria none,fix,policy,feature,visitation,info \
#         --seeds 0 1 2 --preset paper --jobs 2 --out runs/lessons-mujoco-paper
# done
# ```
#
# `compare` writes `comparison.png` and `rsi_table.txt` for the task into `--out` as well (each task
# replaces the previous task's), and it trains every config it is given — interrupt it and rerun only
# the missing runs, e.g. one at a time:
#
# ```bash
# lsrl-lab run --env mujoco:Hopper --criterion feature --preset paper --seed 1 --out runs/lessons-mujoco-paper
# lsrl-lab run --env mujoco:Hopper --criterion info --preset paper --set form=text --out runs/mujoco-info-text
# ```
#
# The second line runs the paper's text form of Info (λ_min(Λ_h) doubling, λ = 1, one Λ per timestep)
# instead of the default, the authors' SAC form (det(Λ_b + I) doubling per bucket of 10 timesteps,
# [protocol §2](../docs/protocol.md)).
# A run folder is named by env, criterion, preset and seed (`runs.run_name`); a config that
# differs from its preset, like this variant, gets a short digest of its settings appended, so a
# variant never replaces the default run even in the same `--out`.
# `lsrl-lab compare` and `lsrl-lab run` both accept `--set name=value` for any config field
# (`sigma_p=1.0`, `sigma_f=0.8`, `form=text`, ...); `lsrl-lab run --help` lists the options.
#
# **The mujoco version.** MuJoCo's physics changes between major versions, and the HalfCheetah, Ant
# and Humanoid trajectories drift with it: the same seed and the same actions need not give the same
# returns under another mujoco. The paper's runs also predate Gymnasium's v5 tasks, so its curves are
# a reference for shape and ordering, not for exact returns. Every run records the versions it ran
# under (`RunResult.versions`, `config.json`); compare runs only within one mujoco version:

# %%
import mujoco

recorded = sorted({r.versions.get("mujoco", "not recorded") for r in results})
print(f"installed mujoco {mujoco.__version__}; these runs recorded mujoco {', '.join(recorded)}")
if any(v != mujoco.__version__ for v in recorded):
    print("WARNING: some reused runs come from another mujoco version; do not mix them in one figure")
print("example run folder name:", lsrl_lab.runs.run_name(results[0].config))

# %% [markdown]
# **Headless rendering.** To render frames (videos of the deployed actor, section 1's poses) on a
# machine without a display, set `MUJOCO_GL=egl` (GPU or Mesa's EGL) or `MUJOCO_GL=osmesa` (software)
# *before* MuJoCo is imported, e.g. `MUJOCO_GL=egl jupyter lab`. Training and evaluation never render.
#
# ## Exercises
#
# 0. **SAC's pieces by hand**: `exercises/ex07_tanh_log_prob` (log π of a tanh-squashed Gaussian, exact
#    for every u, plugged into a real SAC run) and `exercises/ex08_gaussian_kl` (the KL of two diagonal
#    Gaussians that the policy criterion thresholds, plugged into a real policy-criterion run).
# 1. **The KL by hand.** Extend section 2.3's check to two dimensions with different spreads, and show
#    that `criteria.policy.policy_difference` is the mean, not the sum, over dimensions. What σ_p would make a
#    mean-of-dimensions threshold of 1.5 equivalent on Humanoid (17 dimensions) if δ were a sum
#    instead? Why does the mean make one σ_p more portable across tasks?
# 2. **KL direction.** δ uses KL(π_onl ‖ π_dep). Compute KL(π_dep ‖ π_onl) for section 2.3's shrinking
#    spreads (change only the *online* spread) and explain which direction punishes an online actor that
#    has become more confident than the deployed one.
# 3. **The σ_p grid (App. B.4).** Train the policy criterion on Hopper at σ_p ∈ {0.5, 1.0, 1.5} with
#    preset `quick` (100K env steps; about ten minutes per run on one core) and plot the three KL traces
#    as in section 3.4. Which σ_p keeps the reward within 20% of None's (the test inside RSI)?
# 4. **Feature vs policy.** On the same `quick` runs, record both statistics: train the feature
#    criterion and compare its trace of sim(B) with the policy run's trace of δ. Which one moves more
#    smoothly from check to check (the paper's Fig. 2 argument, Sec. 5.3)?
# 5. **Visitation's hash.** Rerun visitation on Hopper with `hash_dim=8` (and then 4). How many distinct
#    hashed [x; a] pairs remain, and how far below None does its cost fall? What does a hash coarse
#    enough to repeat throw away?
# 6. **Info's statistic.** Rerun info with `statistic="min_eig"` (on the default `form="sac"`) and with
#    `form="text"` (the paper's text, [protocol §2](../docs/protocol.md)). Which switches earlier, and
#    why does log det(Λ_b + I) grow from the very first visit while λ_min cannot grow before the ψ's
#    span all their directions (32 for the sac form, 35 for the text form on Hopper)?
# 7. **Cost on your machine.** Use section 3.1's numbers to decide how many seeds and tasks of the full
#    benchmark you can afford in a week on your hardware, then launch that subset with section 5's
#    command line into `runs/lessons-mujoco-paper/` and rerun this notebook to draw Fig. 5 from it.

# %% [markdown]
# ## Self-check
#
# Answer each question for yourself before you open its answer.
#
# **Q1.** Why does None cost one switch per 50 env steps under SAC, and what is that over a paper run?
#
# <details><summary>Answer</summary>
#
# SAC does 50 gradient updates every 50 env steps; after a burst the deployed actor is refreshed once
# and the next 49 "deploys" copy identical parameters, which Eq. 1 does not count. A paper run costs
# (1.5M − 10K) / 50 = 29,800 switches.
#
# </details>
#
# **Q2.** What does the policy criterion's δ measure when the actions are continuous?
#
# <details><summary>Answer</summary>
#
# KL(π_onl ‖ π_dep) of the two actors' pre-tanh diagonal Gaussians, averaged over the batch and the
# action dimensions, compared with σ_p = 1.5 nats.
#
# </details>
#
# **Q3.** Which features does the feature criterion read in SAC, and why those?
#
# <details><summary>Answer</summary>
#
# The actor's last hidden layer (256 ReLU units). The actor is what is deployed; the critics never act,
# so their features would say how the learning machinery changed, not how behaviour in the world would.
#
# </details>
#
# **Q4.** Why does Visitation sit on top of None on MuJoCo?
#
# <details><summary>Answer</summary>
#
# Nearly every hashed [x; a] of continuous states and actions is new, so it fires at almost every env
# step; only the update schedule (one change per burst) caps its cost. The exponential schedule bounds
# switches per (state, action) pair, which says nothing when almost every pair is new.
#
# </details>
#
# **Q5.** In the shipped runs Policy deploys 3–7 times on HalfCheetah and then stops. Why?
#
# <details><summary>Answer</summary>
#
# After its last switch the KL δ between the online and the deployed actor stays below σ_p = 1.5 (it
# peaks at 1.2–1.4 nats), nothing forces a deployment, and every transition comes from the frozen
# deployed actor, which stays at its early reward. At this budget Policy stalls rather than oscillates.
#
# </details>
