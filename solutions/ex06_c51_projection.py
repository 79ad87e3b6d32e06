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
# # Exercise 6 — the C51 projection, the heart of distributional Rainbow
#
# **From the paper:** App. B.1 (the deterministic Rainbow of every discrete-action run: distributional
# C51 head, 51 atoms on [−10, 10]); the projection is Alg. 1 of Bellemare et al. (2017). Lesson 03, §2.
# **Wall time:** about 10 s.
#
# **Objectives**
# 1. Implement the projection of the shifted target distribution onto the fixed support.
# 2. Get the three details right that a quick version misses: the clamp, the atom that lands exactly
#    on a support point, and several atoms landing between the same two points.
# 3. Plug your function into a real Rainbow run and see it train exactly as the library's does.
#
# Rainbow's online network predicts, for each action, a distribution over N atoms z_1 < … < z_N
# (spacing Δz). The n-step target of a transition with return G and discount γ^n (0 at a terminal state)
# moves every atom of the next state's distribution p_j to T z_j = G + γ^n z_j. Those points are not on
# the support, so each one's probability is split between its two neighbours:
#
# $$ b_j = \frac{\mathrm{clip}(T z_j, v_{min}, v_{max}) - v_{min}}{\Delta z}, \quad l = \lfloor b_j \rfloor,
#    \ u = \lceil b_j \rceil, \qquad m_l \mathrel{+}= p_j (u - b_j), \quad m_u \mathrel{+}= p_j (b_j - l). $$
#
# `next_probs` is (B, N), `returns` and `discounts` are (B,), `support` is (N,); return m, (B, N).

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 20 if LSRL_SMOKE else 200  # random cases for the check (edge cases are always run)

# %%
import matplotlib.pyplot as plt
import torch

import lsrl_lab
from lsrl_lab import checks
from lsrl_lab.agents import rainbow


# %%
def project(next_probs: torch.Tensor, returns: torch.Tensor, discounts: torch.Tensor,
            support: torch.Tensor) -> torch.Tensor:
    """The C51 target: next_probs moved to G + discount * z and projected back onto the support."""
    ### BEGIN SOLUTION
    ### HINT: clamp T z, find b, l = floor(b), u = ceil(b); when l == u give the whole mass to l; accumulate with index_add_ on the flattened (B * N) target
    atoms = support.numel()
    v_min, v_max = float(support[0]), float(support[-1])
    dz = (v_max - v_min) / (atoms - 1)
    tz = (returns[:, None] + discounts[:, None] * support[None, :]).clamp(v_min, v_max)
    b = ((tz - v_min) / dz).clamp(0, atoms - 1)
    lower, upper = b.floor(), b.ceil()
    w_lower = (upper - b) + (lower == upper).to(b.dtype)
    w_upper = b - lower
    offset = (torch.arange(len(b)) * atoms)[:, None]
    target = torch.zeros(len(b) * atoms, dtype=next_probs.dtype)
    target.index_add_(0, (lower.long() + offset).flatten(), (next_probs * w_lower).flatten())
    target.index_add_(0, (upper.long() + offset).flatten(), (next_probs * w_upper).flatten())
    return target.view(len(b), atoms)
    ### END SOLUTION


# %%
checks.check_c51_projection(project, cases=CASES)

# %% [markdown]
# ## What your projection does
#
# A uniform next-state distribution, a reward of 1 and γ = 0.9: the support shrinks towards G by the
# discount, and the mass piles up at v_max where the shifted atoms fall off the end.

# %%
support = torch.linspace(-10, 10, 51)
uniform = torch.full((1, 51), 1 / 51)
moved = project(uniform, torch.tensor([1.0]), torch.tensor([0.9]), support)
fig, ax = plt.subplots(figsize=(7, 2.8))
ax.bar(support.numpy(), uniform[0].numpy(), width=0.35, alpha=0.5, label="next-state distribution p")
ax.bar(support.numpy(), moved[0].numpy(), width=0.2, label="projected target m (G = 1, discount 0.9)")
ax.set(xlabel="return atoms z", ylabel="probability")
ax.legend(fontsize=8)
plt.show()
print(f"total mass {float(moved.sum()):.6f} (a projection keeps it at 1)")

# %% [markdown]
# ## Your projection inside Rainbow
#
# `RainbowAgent.learn` calls `rainbow.project_distribution`. Swap in yours for one short GYMIC run and
# compare it with the library's run of the same seed: a projection that is right to the last bit gives
# the same switches, the same training returns and the same evaluation curve.

# %%
config = lsrl_lab.make_config("gymic", "feature", preset="smoke", seed=0)
library_run = lsrl_lab.train(config, progress=False)
with checks.plugged_in(rainbow, "project_distribution", project):
    your_run = lsrl_lab.train(config, progress=False)
same = (library_run.switch_steps.tolist() == your_run.switch_steps.tolist()
        and (library_run.eval_curve == your_run.eval_curve).all())
print(f"switches: library {library_run.switch_steps.tolist()}, yours {your_run.switch_steps.tolist()}")
print("the same run, bit for bit" if same else
      "a different run: your projection differs from the library's somewhere (by round-off at least)")

# %% [markdown]
# ## Try this
#
# - Lower the support to [−1, 1] (`v_min`, `v_max` of `RainbowConfig`) for GYMIC, whose returns are
#   ±15: what does the clamp do to every target, and what would the network learn?
# - With γ^n = 0 (a terminal transition) the target is a single atom at G. Show that your projection
#   then puts all the mass on at most two support points, and exactly one when G is on the support.

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. Every shifted atom T z = G + γ^n z is clamped into [−1, 1]. GYMIC's only non-zero reward is ±15
#    at the end of a stay, so every target that contains it collapses onto a single atom at v_max or
#    v_min, and the distinction between an outcome 1, 2 or 3 steps ahead (γ^j × 15) is lost;
#    bootstrapped targets without a reward are squeezed towards 0 by γ^n. The network can only learn
#    distributions on [−1, 1], roughly a rescaled (and distorted) probability of release against
#    death, not returns. (The library's default support [−10, 10] already clamps ±15 to ±10:
#    `project_distribution` with G = 15, γ^n = 0 puts all the mass on 10.)
#
# 2. With γ^n = 0 every atom moves to the same point T z_j = G, so clip(G) and b = (clip(G) −
#    v_min)/Δz are the same for all j. All the mass Σ p_j = 1 then goes to l = ⌊b⌋ with weight u − b
#    and to u = ⌈b⌉ with weight b − l: at most two adjacent support points. When G lies on the support
#    (or outside it, clamped to an end) b is an integer, l = u, and the l == u rule gives the whole
#    mass to l: one point. Measured with the library's projection on [−10, 10]: G = 0.3 gives 0.25 at
#    0.0 and 0.75 at 0.4. In float32 b may miss the integer by a round-off: for 13 of the 51 support
#    values G = z_i leaves about 2e-6 on a neighbour.
