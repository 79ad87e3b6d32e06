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
# # Exercise 8 — the KL of two diagonal Gaussians: the policy criterion for SAC
#
# **From the paper:** Sec. 4.2, the policy-based criterion: for continuous actions δ(π_onl, π_dep) is the
# KL divergence of the two policies, averaged over a batch of recent states and over action dimensions,
# with σ_p = 1.5 nats on MuJoCo (App. B). Lesson 04, §3.
# **Wall time:** about 15 s.
#
# **Objectives**
# 1. Implement KL(N_p ‖ N_q) per dimension for diagonal Gaussians given by means and log standard deviations.
# 2. Say which policy is p: the criterion computes KL(π_onl ‖ π_dep).
# 3. Plug it into the policy criterion on a real SAC run and see it switch exactly as the library's.
#
# $$ \mathrm{KL}\big(\mathcal N(\mu_p, \sigma_p^2) \,\|\, \mathcal N(\mu_q, \sigma_q^2)\big)
#    = \log\frac{\sigma_q}{\sigma_p} + \frac{\sigma_p^2 + (\mu_p - \mu_q)^2}{2 \sigma_q^2} - \frac12 .$$
#
# All four arguments are float32 tensors of one shape (…, d); return the KL per dimension, that shape.

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 20 if LSRL_SMOKE else 200  # random cases for the check (edge cases are always run)

# %%
import matplotlib.pyplot as plt
import torch

import lsrl_lab
from lsrl_lab import checks
from lsrl_lab.criteria import policy


# %%
def kl(mean_p: torch.Tensor, log_std_p: torch.Tensor, mean_q: torch.Tensor, log_std_q: torch.Tensor) -> torch.Tensor:
    """KL(N(mean_p, std_p^2) || N(mean_q, std_q^2)) per dimension."""
    ### BEGIN SOLUTION
    ### HINT: variances are exp(2 log_std); the log term is log_std_q - log_std_p; do not forget the - 1/2
    var_p, var_q = torch.exp(2 * log_std_p), torch.exp(2 * log_std_q)
    return log_std_q - log_std_p + (var_p + (mean_p - mean_q) ** 2) / (2 * var_q) - 0.5
    ### END SOLUTION


# %%
checks.check_gaussian_kl(kl, cases=CASES)

# %% [markdown]
# ## What the KL measures
#
# One dimension, q = N(0, 1): the KL as p's mean moves away (σ_p = 1), and as p's width changes (μ_p = 0).
# The criterion's threshold of 1.5 nats is marked: a mean shift of √3 σ_q reaches it on its own.

# %%
shift = torch.linspace(-3, 3, 200)
width = torch.linspace(-2, 2, 200)
z = torch.zeros(200)
fig, (left, right) = plt.subplots(1, 2, figsize=(9, 2.8), sharey=True)
left.plot(shift, kl(shift, z, z, z))
left.set(xlabel="mean_p - mean_q (sigma_q = sigma_p = 1)", ylabel="KL (nats)")
right.plot(width, kl(z, width, z, z))
right.set(xlabel="log_std_p (log_std_q = 0)")
for ax in (left, right):
    ax.axhline(1.5, color="grey", ls="--", lw=1)
plt.show()

# %% [markdown]
# ## Your KL inside the policy criterion
#
# `criteria.policy.policy_difference` calls `gaussian_kl` on the online and deployed actors' Gaussians over
# 512 recent states. Swap in yours for a short Hopper run under the policy criterion, with σ_p lowered so
# that it switches within the smoke budget, and compare the switch log with the library's.

# %%
config = lsrl_lab.make_config("mujoco:Hopper", "policy", preset="smoke", seed=0, sigma_p=0.05,
                              **({"total_steps": 1_000} if LSRL_SMOKE else {}))
library_run = lsrl_lab.train(config, progress=False)
with checks.plugged_in(policy, "gaussian_kl", kl):
    your_run = lsrl_lab.train(config, progress=False)
print(f"switches: library {library_run.switch_steps.tolist()}, yours {your_run.switch_steps.tolist()}")
print(f"KL at each check, library: {library_run.trace[:5, 1].round(4).tolist()} ...")
print(f"KL at each check, yours:   {your_run.trace[:5, 1].round(4).tolist()} ...")

# %% [markdown]
# ## Try this
#
# - Swap p and q (KL(π_dep ‖ π_onl)): on the run above, which direction grows faster when the online
#   actor narrows its Gaussians as it learns?
# - The criterion averages the KL over dimensions. Hopper has 3, Humanoid 17: how would a sum change
#   what σ_p = 1.5 means across tasks?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. Per dimension, with the deployed spread σ_d fixed and the online spread σ_o shrinking: KL(π_onl ‖
#    π_dep) = log(σ_d/σ_o) + σ_o²/(2σ_d²) − 1/2 grows only like the log of the ratio, while KL(π_dep ‖
#    π_onl) = log(σ_o/σ_d) + σ_d²/(2σ_o²) − 1/2 grows like its square. At a ratio of 2 they are 0.32
#    and 0.81 nats, at 4 they are 0.92 and 6.11 (computed from the formula). The swapped direction
#    grows much faster (it also divides any mean shift by the small online variance), so it would fire
#    far more often as the actor becomes confident; compare the two KL traces on the run to see it.
#
# 2. With independent dimensions the KL of the whole Gaussian is the sum over dimensions; the
#    criterion divides it by d. As a sum, σ_p = 1.5 would allow 0.5 nats per dimension on Hopper but
#    only about 0.09 on Humanoid: the same per-dimension drift would trigger 17/3 ≈ 5.7 times sooner
#    on Humanoid. Keeping the mean, σ_p = 1.5 means the same per-dimension tolerance on every task (a
#    sum threshold of 4.5 on Hopper and 25.5 on Humanoid), so one σ_p can be carried from task to
#    task.
