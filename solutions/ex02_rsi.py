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
# # Exercise 2 — RSI, the benchmark's score
#
# **From the paper:** Sec. 5.2 "Evaluation Metric", Eq. 2 (and Appendix C for its variants).
# **Wall time:** about 5 s.
#
# **Objectives**
# 1. Implement the Reward-threshold Switching Improvement of a criterion J.
# 2. Get the two details right that decide most scores: negative rewards and "no improvement".
# 3. Reproduce the paper's GYMIC row of Table 1 from switching-cost ratios.
#
# A criterion is good when it keeps the reward of unconstrained RL ("None": reward R̂, switching cost
# Ĉ) while switching far less. RSI scores exactly that:
#
# $$ RSI(J) = \mathbb{1}\left[R_J > \left(1 - \mathrm{sign}(\hat R)\,\sigma\right)\hat R\right]
#             \cdot \ln\left(\max\left(\frac{\hat C}{C_J},\ 1\right)\right), \qquad \sigma = 0.2. $$
#
# - The indicator asks "did J lose at most a fraction σ of the reward?". It is **strict** (>).
#   With a negative R̂ the threshold becomes (1 + σ)·R̂: still "at most σ worse".
# - ln is the natural log. A criterion that switches *more* than None scores 0, not a negative number.
# - In this exercise costs are always at least one switch. (The library's `lsrl_lab.metrics.rsi`
#   also floors a zero cost at one switch; see its docstring.)

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 20 if LSRL_SMOKE else 300  # random cases for the check (edge cases are always run)

# %%
import math

import matplotlib.pyplot as plt
import numpy as np

from lsrl_lab import checks

# %%
def rsi(reward: float, cost: float, ref_reward: float, ref_cost: float, sigma: float = 0.2) -> float:
    """RSI of Eq. 2: reward R_J and cost C_J of criterion J against the reference R^ and C^ of None."""
    ### BEGIN SOLUTION
    ### HINT: first the indicator with np.sign(ref_reward), then ln(max(ref_cost / cost, 1))
    threshold = (1 - np.sign(ref_reward) * sigma) * ref_reward
    if not reward > threshold:
        return 0.0
    return math.log(max(ref_cost / cost, 1.0))
    ### END SOLUTION


# %%
checks.check_rsi(rsi, cases=CASES)

# %% [markdown]
# ## The paper's GYMIC row
#
# Table 1 reports RSI for GYMIC; every criterion there kept the reward (the patient outcomes of a
# random policy are already good), so RSI is just ln of the switching-cost ratio Ĉ/C_J. The ratios
# below are read off the no-log RSI table of Appendix C.1.

# %%
paper = {"Feature": (15152, 9.63), "Policy": (64, 4.16), "Info": (7210, 8.88), "FIX_1000": (1000, 6.91)}
for name, (ratio, table_1) in paper.items():
    mine = rsi(reward=13.0, cost=1.0, ref_reward=13.0, ref_cost=float(ratio))
    print(f"{name:<9} C^/C = {ratio:>6}  your RSI = {mine:.2f}  Table 1: {table_1}")

# %% [markdown]
# ## What your RSI does, in one picture
#
# Left: your `rsi` against the switching-cost ratio Ĉ/C_J (log axis) for a criterion that kept the
# reward (R_J = R̂ = 13) and for one that lost too much (R_J = 10 < 0.8 × 13), with the paper's GYMIC
# criteria on it. Right: against R_J / |R̂| at a fixed ratio Ĉ/C_J = 100, for a positive and a negative
# R̂: the score is a step at the threshold (1 − sign(R̂)σ)·R̂, the same "at most σ worse" on both sides.

# %%
ratios = np.logspace(-1, 4.5, 200)
fig, (ax_c, ax_r) = plt.subplots(1, 2, figsize=(10, 3))
for reward, style, label in ((13.0, "-", "R_J = 13 (kept the reward)"), (10.0, "--", "R_J = 10 (lost > 20%)")):
    ax_c.plot(ratios, [rsi(reward, 1.0, 13.0, float(r)) for r in ratios], style, label=label)
for name, (ratio, table_1) in paper.items():
    ax_c.plot(ratio, rsi(13.0, 1.0, 13.0, float(ratio)), "o")
    ax_c.annotate(f"{name} ({table_1})", (ratio, table_1), textcoords="offset points", xytext=(-10, 6), fontsize=7)
ax_c.axvline(1, color="grey", lw=0.8, ls=":")
ax_c.set(xscale="log", xlabel="switching-cost ratio C^ / C_J", ylabel="your RSI", title="RSI = ln(max(C^/C_J, 1))")
ax_c.legend(fontsize=7, loc="upper left")
fractions = np.linspace(-2.0, 2.0, 401)
for ref, style in ((13.0, "-"), (-13.0, "--")):
    ax_r.plot(fractions, [rsi(f * abs(ref), 1.0, ref, 100.0) for f in fractions], style, label=f"R^ = {ref:g}")
    ax_r.axvline((1 - np.sign(ref) * 0.2) * ref / abs(ref), color="grey", lw=0.8, ls=":")
ax_r.set(xlabel="R_J / |R^|", ylabel="your RSI", title="the reward test (sigma = 0.2), C^/C_J = 100")
ax_r.legend(fontsize=7)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Try this
#
# - Visitation scores 0 on GYMIC although it kept the reward. What does that say about its cost?
# - Sweep σ from 0.0 to 0.9 for a criterion with R_J = 10, R̂ = 13 (Appendix C.2): where does its
#   RSI jump from 0 to ln(Ĉ/C_J)? Compare with `lsrl_lab.metrics.sigma_sweep`.
# - The paper's tables mix two conventions for Ĉ: the measured cost of the None run and the number of
#   env steps after learning starts. Which one makes every criterion look better, and by how much for
#   Rainbow, which updates once every 4 env steps?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. RSI is 0 either because the reward test fails or because ln(max(Ĉ/C, 1)) = 0. Visitation kept the
#    reward, so its cost C was at least Ĉ: it switched as often as None (or more), and the max(·, 1)
#    floors its score at 0 rather than letting it go negative. In the shipped GYMIC runs its cost is
#    exactly None's, 20,000 switches in every seed (`results/README.md`): nearly every hashed (φ(x),
#    a) of GYMIC's continuous states is new, so it deploys at every update.
#
# 2. The indicator passes when 10 > (1 − σ)·13, i.e. σ > 3/13 ≈ 0.231, strictly. On the grid 0.0, 0.1,
#    …, 0.9 the RSI is 0 up to σ = 0.2 and jumps to ln(Ĉ/C_J) from σ = 0.3 on. `metrics.sigma_sweep`
#    run on `{"t": {"none": (13, 1000), "J": (10, 10)}}` with those σ gives exactly that: 0.0 for σ ≤
#    0.2 and 4.61 = ln 100 for σ ≥ 0.3. It is a step function, never a gradual rise: σ only decides
#    whether the cost ratio is counted.
#
# 3. Ĉ = K (env steps after learning starts) makes every criterion look better. With Rainbow's one
#    update every 4 env steps, None can change its deployed network at most once per update, so its
#    measured cost is K/4: Ĉ = K is 4 times larger and adds ln 4 = 1.39 to the RSI of every criterion
#    that passes the reward test (None itself then scores 1.39 instead of 0). The shipped GYMIC row
#    shows it: FIX 5.52 against 6.91, Feature 8.17 against 9.56, a difference of 1.39 every time
#    (`results/README.md`; `docs/rsi.md`).
