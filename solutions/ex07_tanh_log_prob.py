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
# # Exercise 7 — SAC's tanh-Gaussian log-probability
#
# **From the paper:** App. B's SAC table (every MuJoCo run) and Sec. 4.2, where the policy criterion
# compares SAC's Gaussians; the formula is App. C of Haarnoja et al. (2018). Lesson 04, §2.
# **Wall time:** about 15 s.
#
# **Objectives**
# 1. Compute log π(a) for a = tanh(u), u ~ N(μ, σ²) per dimension, with the change-of-variables term.
# 2. Make it exact and finite for every u, including |u| > 9 where tanh(u) rounds to ±1 in float32.
# 3. Plug it into a real SAC run and compare with the library's.
#
# SAC's actor outputs μ and log σ of a Gaussian over u; the action is a = tanh(u) (then scaled to the
# env's bounds, which adds a constant and is left out here). By the change of variables,
#
# $$ \log \pi(a) = \sum_{i=1}^{d} \Big[ \log \mathcal N(u_i; \mu_i, \sigma_i^2) - \log\big(1 - \tanh^2 u_i\big) \Big]. $$
#
# `u`, `mean` and `log_std` are float32 tensors (B, d); return a tensor (B,).

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 20 if LSRL_SMOKE else 200  # random cases for the check (edge cases are always run)

# %%
import math

import matplotlib.pyplot as plt
import torch
from torch.nn import functional as F

import lsrl_lab
from lsrl_lab import checks
from lsrl_lab.agents import sac


# %%
def log_prob(u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(tanh(u)) for u ~ N(mean, exp(log_std)^2) per dimension, summed over the last axis."""
    ### BEGIN SOLUTION
    ### HINT: the Gaussian log-density of u, minus log(1 - tanh(u)^2) written as 2 (log 2 - u - softplus(-2u)), summed over the last axis
    z = (u - mean) * torch.exp(-log_std)
    gaussian = -0.5 * z * z - log_std - 0.5 * math.log(2 * math.pi)
    log_det = 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))
    return (gaussian - log_det).sum(-1)
    ### END SOLUTION


# %%
checks.check_tanh_log_prob(log_prob, cases=CASES)

# %% [markdown]
# ## What the correction does
#
# One dimension, μ = 0, σ = 1: the density of a = tanh(u) against a, from your function (u = atanh(a)),
# and the plain Gaussian density of u at the same points. The tanh squeezes the tails into ±1, so the
# density of a piles up at the ends rather than vanishing there.

# %%
a = torch.linspace(-0.999, 0.999, 400)
u = torch.atanh(a)[:, None]
zeros = torch.zeros_like(u)
fig, ax = plt.subplots(figsize=(7, 2.8))
ax.plot(a, log_prob(u, zeros, zeros).exp(), label="density of a = tanh(u) (your log_prob)")
ax.plot(a, torch.distributions.Normal(0.0, 1.0).log_prob(u[:, 0]).exp(), label="N(u; 0, 1) at u = atanh(a)")
ax.set(xlabel="a", ylabel="density")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Your log-probability inside SAC
#
# `SACAgent.learn` calls `sac.tanh_gaussian_log_prob` for both the critic's target and the actor's loss.
# Swap in yours for a short Hopper run and compare it with the library's run of the same seed.

# %%
config = lsrl_lab.make_config("mujoco:Hopper", "none", preset="smoke", seed=0,
                              **({"total_steps": 1_000} if LSRL_SMOKE else {}))
library_run = lsrl_lab.train(config, progress=False)
with checks.plugged_in(sac, "tanh_gaussian_log_prob", log_prob):
    your_run = lsrl_lab.train(config, progress=False)
gap = abs(library_run.eval_curve[:, 1] - your_run.eval_curve[:, 1]).max()
print(f"evaluation returns: library {library_run.eval_curve[:, 1].round(2).tolist()}, "
      f"yours {your_run.eval_curve[:, 1].round(2).tolist()} (largest gap {gap:.3g})")

# %% [markdown]
# ## Try this
#
# - Drop the correction term and rerun the SAC comparison: which way does the entropy bonus α log π push
#   the actions, and why does the policy drift to ±1?
# - Write the naive log(1 − tanh²u) and find the smallest u (float32) where it returns −inf.

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. Without −log(1 − tanh²u) the "log π" is the Gaussian log-density of u, which is most negative for
#    large |u|. SAC's actor minimises α log π − Q, so the entropy bonus then rewards large |u| (wide
#    Gaussians, means pushed outwards) at no cost, although a = tanh(u) saturates there and the true
#    density of a piles up at ±1 (it is the correction term that charges for that). The policy drifts
#    towards bang-bang actions at ±1. What to look at: the rerun's actions and evaluation returns
#    against the library's run.
#
# 2. Measured in float32 by stepping through consecutive floats: the naive `torch.log(1 -
#    torch.tanh(u)**2)` first returns −inf at u ≈ 9.01084, where tanh(u) rounds to exactly 1.0 (just
#    below, it still returns about −15.9). That matches the notebook's remark that tanh rounds to ±1
#    beyond |u| ≈ 9; the stable form 2 (log 2 − u − softplus(−2u)) stays finite for every u.
