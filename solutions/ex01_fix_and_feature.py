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
# # Exercise 1 — FIX_n and the feature-based criterion
#
# **From the paper:** Sec. 4.1 (non-adaptive switching, FIX_n), Sec. 4.3 (feature-based switching,
# Eqs. 3–4) and Algorithm 2. **Wall time:** about 10 s (mostly importing torch).
#
# **Objectives**
# 1. Write FIX_n, the criterion every adaptive one is compared against.
# 2. Compute sim(B), the mean cosine similarity between the deployed and online features.
# 3. Turn sim(B) into a switching decision with the paper's inclusive threshold.
#
# In low-switching-cost RL (Algorithm 1) the *online* network learns at every update, but only the
# *deployed* network acts. A criterion J decides, once per env step k, whether to copy the online
# parameters into the deployed network (a *switch*). The library's versions live in
# `lsrl_lab/criteria/fix.py`, `lsrl_lab/criteria/feature.py` and `lsrl_lab/criteria/functional.py`;
# here you write them yourself and `lsrl_lab.checks` compares yours with the library's on random inputs.

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 20 if LSRL_SMOKE else 200  # random cases per check (edge cases are always run)

# %%
import torch

from lsrl_lab import checks
from lsrl_lab.agents.networks import DuelingC51, MLPEncoder

# %% [markdown]
# ## 1. FIX_n (Sec. 4.1)
#
# Switch every n env steps: J = bool(k mod n == 0), with k the env step counter (1-based: the first
# step is k = 1). "None", the unconstrained baseline that keeps the deployed policy in sync, is FIX_1.

# %%
def should_switch(k: int, n: int) -> bool:
    """FIX_n: True when env step k is a multiple of the switching interval n (both in env steps)."""
    ### BEGIN SOLUTION
    ### HINT: one line with the modulo operator
    return k % n == 0
    ### END SOLUTION


# %%
checks.check_fix(should_switch, cases=CASES)

# %% [markdown]
# ## 2. sim(B): feature similarity (Eqs. 3–4)
#
# For each state x of a batch B, compare the deployed and online features by their cosine:
#
# $$ sim(x) = \frac{\langle f_{dep}(x), f_{onl}(x) \rangle}{\|f_{dep}(x)\| \, \|f_{onl}(x)\|}, \qquad
#    sim(B) = \frac{1}{|B|} \sum_{x \in B} sim(x). $$
#
# `f_dep` and `f_onl` are float32 **torch tensors** of shape (batch, feature_dim), one row per state,
# exactly what `agent.outputs("deployed", states, "encoder")` returns. One case the paper does not spell out:
# features are ReLU outputs, and a row can be all zeros (every unit off). Such a row has no direction,
# so define its similarity as 0 against a non-zero row and 1 against another zero row (the two
# networks then agree exactly). Return a Python float.

# %%
def batch_similarity(f_dep: torch.Tensor, f_onl: torch.Tensor) -> float:
    """sim(B) of Eq. 4: the mean over rows of the cosine similarity of f_dep and f_onl (Eq. 3)."""
    ### BEGIN SOLUTION
    ### HINT: row-wise dot products and norms with .sum(-1) and .norm(dim=-1); handle zero rows
    dot = (f_dep * f_onl).sum(-1)
    norms = f_dep.norm(dim=-1) * f_onl.norm(dim=-1)
    identical = (f_dep == f_onl).all(-1).float()  # only used where a norm is 0
    sim = torch.where(norms > 0, dot / norms.clamp_min(1e-30), identical)
    return float(sim.mean())
    ### END SOLUTION


# %%
checks.check_feature_similarity(batch_similarity, cases=CASES)

# %% [markdown]
# ## 3. The feature criterion (Algorithm 2)
#
# Switch when the features have drifted far enough: sim(B) ≤ σ_f. The paper's test is inclusive
# (≤); the authors' code used a strict < (see `docs/deviations.md`). σ_f is 0.97 on GYMIC, 0.98 on
# Atari and 0.90 on MuJoCo.

# %%
def feature_switch(sim: float, sigma_f: float) -> bool:
    """The feature-based criterion: deploy when sim(B) <= sigma_f."""
    ### BEGIN SOLUTION
    return sim <= sigma_f
    ### END SOLUTION


# %%
checks.check_feature_criterion(feature_switch, cases=CASES)

# %% [markdown]
# ## Your criterion on a real network
#
# The GYMIC Q-network (`lsrl_lab/agents/networks.py`: a 2-layer MLP encoder on 4 stacked 46-feature
# states, then dueling C51 heads). We stand in for training by nudging the online weights with noise
# of growing size and ask your criterion, with σ_f = 0.97, when the deployed network is stale.

# %%
torch.manual_seed(0)
online = DuelingC51(MLPEncoder(4 * 46), num_actions=25)
deployed = DuelingC51(MLPEncoder(4 * 46), num_actions=25)
deployed.load_state_dict(online.state_dict())  # right after a switch the two are equal
states = torch.randn(512, 4, 46)               # the batch B
for scale in (0.0, 0.001, 0.003, 0.01, 0.03):
    drifted = DuelingC51(MLPEncoder(4 * 46), num_actions=25)
    drifted.load_state_dict(online.state_dict())
    with torch.no_grad():
        for p in drifted.parameters():
            p.add_(scale * torch.randn_like(p))
        sim = batch_similarity(deployed.features(states), drifted.features(states))
    print(f"noise {scale:<5} sim(B) = {sim:.4f}  switch: {feature_switch(sim, 0.97)}")

# %% [markdown]
# ## Try this
#
# - Use `layer="hidden"` in `features(...)` (the paper's "final hidden layer") instead of the encoder
#   output: does the same noise move sim(B) more or less?
# - Over K = 200,000 env steps FIX_1000 switches 200 times. Which n would match the feature
#   criterion's GYMIC cost in Table 1 (RSI 9.63, i.e. Ĉ/C ≈ 15,000)? Would so sparse a schedule learn?
# - Read `lsrl_lab/criteria/base.py`: by default sim(B) is only computed at episode resets. Why is a
#   forced deployment needed on top (think of Pong)?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. More, slightly. Rerunning this notebook's demo (same seed, the same 512 random states) with
#    `features(states, layer="hidden")` gives sim(B) = 0.9994 / 0.9948 / 0.9499 / 0.7477 at noise
#    0.001 / 0.003 / 0.01 / 0.03, against 0.9995 / 0.9960 / 0.9613 / 0.7548 at the encoder output.
#    Both cross σ_f = 0.97 between noise 0.003 and 0.01, so the decision here is the same; the hidden
#    layer sits one layer further downstream, so the same weight noise compounds a little more there.
#    A full answer states the direction and shows the printed numbers for both layers.
#
# 2. With Ĉ = K, FIX_n scores ln(K/(K/n)) = ln n (FIX_1000: ln 1000 = 6.91), so matching Ĉ/C ≈ 15,000
#    needs n ≈ 15,000 env steps: about 13 deployments in 200,000 env steps (200,000 / 15,152 ≈ 13.2).
#    Whether it would learn is open: the online network still learns from every update, but the replay
#    is filled by only about 13 successive behaviour policies, each acting for 15,000 env steps, so
#    the data improve slowly. On GYMIC the reward test is lenient (a random policy already scores
#    about 13 of the possible 15, Sec. 5.3), so it may well pass; the difference from Feature is that
#    Feature spends its few switches when the features change (early in training), FIX spends them
#    evenly. A good answer says what to measure: train FIX with `n=15000` at the paper preset and
#    compare its R with None's.
#
# 3. With `check="reset"` the statistic is computed only when an episode ends (`decide` in
#    `criteria/base.py`), so a deployment can only happen at an episode end. A Pong episode is a whole
#    game to 21 points (thousands of agent steps, up to the 108K-frame cap), and a poor or stuck
#    deployed policy can make episodes that long or longer, so without a fallback the deployed network
#    could stay stale for tens of thousands of steps and keep filling the replay with its own data.
#    `force_interval` (10,000 env steps by default) forces a deployment after that many steps without
#    a check, so the deployed policy is refreshed at least that often whatever the episode length.
