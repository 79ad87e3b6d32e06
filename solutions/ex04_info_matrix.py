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
# # Exercise 4 — Switching when the information matrix doubles
#
# **From the paper:** Sec. 4.4 "Information-matrix-based Switching" and Algorithm 2 (after Ruan et al.
# 2020, Gao et al. 2021). **Wall time:** about 10 s.
#
# **Objectives**
# 1. Keep one information matrix Λ_h per episode timestep h.
# 2. Switch when its least eigenvalue has doubled since the previous switch.
# 3. Do it *lazily*: never loop over all h at a switch.
#
# Linear-MDP theory measures how much an agent knows at timestep h by the covariance of the features
# it has seen there,
#
# $$ \Lambda_h = \lambda I + \sum_{\text{visits of } h} \psi(x_h, a_h)\, \psi(x_h, a_h)^\top,
#    \qquad \psi(x, a) = [\phi(x), a], $$
#
# with φ the SimHash signs of Exercise 3 and a the action index. The paper switches when
# λ_min(Λ_h) ≥ 2 × λ_min of Λ_h *as it stood at the previous switch* (of any timestep's making).
#
# **The lazy reference.** Λ_h only changes when h is visited. So the value of Λ_h at the last switch
# is simply its value after its last visit *before* that switch. Keep, for each h, the value after its
# last visit and the number of switches seen at that visit: on the next visit, if a switch happened
# in between, that cached value becomes the reference. An h never visited before the previous switch
# had Λ_h = λI then, so its reference is λ. The library's version is `lsrl_lab/criteria/info.py`.

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 5 if LSRL_SMOKE else 40  # random psi streams for the check
DEMO_EPISODES = 200 if LSRL_SMOKE else 2_000

# %%
import matplotlib.pyplot as plt
import numpy as np

from lsrl_lab import checks
from lsrl_lab.criteria.functional import min_eigenvalue  # lambda_min by the symmetric eigen-solver

# %% [markdown]
# ## The criterion
#
# `InfoSwitch(dim, lam)` starts from Λ_h = λI (dim × dim) for every h. `observe(h, psi)` adds ψψᵀ to
# Λ_h and returns whether to switch; the loop calls `on_switch()` after every switch. Use
# `min_eigenvalue` (imported above) for λ_min.

# %%
class InfoSwitch:
    """The information-matrix criterion: switch when lambda_min(Lambda_h) doubles since the last switch."""

    def __init__(self, dim: int, lam: float = 1.0):
        ### BEGIN SOLUTION
        ### HINT: dicts keyed by h: Lambda_h, its lambda_min after the last visit, its reference, and the switches counted at that visit; plus a switch counter
        self.dim, self.lam = dim, lam
        self.matrices = {}   # h -> Lambda_h
        self.value = {}      # h -> lambda_min(Lambda_h) after its last visit
        self.reference = {}  # h -> lambda_min(Lambda_h) at the previous switch
        self.seen_at = {}    # h -> switches counted at its last visit
        self.switches = 0
        ### END SOLUTION

    def observe(self, h: int, psi: np.ndarray) -> bool:
        """Add psi psi^T to Lambda_h; True when lambda_min(Lambda_h) >= 2 x its value at the previous switch."""
        ### BEGIN SOLUTION
        ### HINT: on the first visit of h start from lam * I (reference lam); later, if a switch came since h's last visit, its cached value is the reference
        if h not in self.matrices:
            self.matrices[h] = self.lam * np.eye(self.dim)
            self.value[h] = self.reference[h] = self.lam
        elif self.seen_at[h] < self.switches:  # Lambda_h is unchanged since that switch
            self.reference[h] = self.value[h]
        self.seen_at[h] = self.switches
        self.matrices[h] += np.outer(psi, psi)
        self.value[h] = min_eigenvalue(self.matrices[h])
        return self.value[h] >= 2 * self.reference[h]
        ### END SOLUTION

    def on_switch(self) -> None:
        """Told after every switch."""
        ### BEGIN SOLUTION
        ### HINT: count the switch; observe() compares that count with each h's last visit
        self.switches += 1
        ### END SOLUTION


# %%
checks.check_info(InfoSwitch, cases=CASES)

# %% [markdown]
# ## How often does it switch?
#
# Episodes of 10 steps, ψ = [32 random signs, action index in 0..24] (dim 33). λ_min can only grow
# once Λ_h has seen about dim independent directions, and each doubling then needs about twice as
# many visits as the one before, so switches should come ever more rarely. The figure traces λ_min of
# one timestep's Λ_h (computed by the demo itself) with the threshold your criterion compares it with,
# twice its value at the previous switch, and marks every switch your `InfoSwitch` asked for.

# %%
rng = np.random.default_rng(0)
criterion = InfoSwitch(dim=33, lam=1.0)
switch_episodes = []
SHOWN = 0                              # the timestep whose lambda_min the figure traces
own = np.eye(33)                       # the demo's own Lambda_SHOWN, independent of your class
trace, reference, threshold = [], 1.0, []
for episode in range(DEMO_EPISODES):
    for h in range(10):
        psi = np.concatenate([rng.choice([-1.0, 1.0], 32), [float(rng.integers(25))]])
        if h == SHOWN:
            own += np.outer(psi, psi)
        if criterion.observe(h, psi):
            criterion.on_switch()
            switch_episodes.append(episode)
            reference = min_eigenvalue(own)  # Lambda_SHOWN as it stands at this switch, whichever h made it
    trace.append(min_eigenvalue(own))
    threshold.append(2 * reference)
print(f"{len(switch_episodes)} switches in {DEMO_EPISODES} episodes, at episodes {switch_episodes[:12]}...")

episodes = np.arange(1, DEMO_EPISODES + 1)
fig, ax = plt.subplots(figsize=(6.5, 3.2))
for i, e in enumerate(sorted(set(switch_episodes))):
    ax.axvline(e + 1, color="grey", lw=0.6, alpha=0.6, label="a switch (any h)" if i == 0 else None)
ax.plot(episodes, trace, color="C0", label=f"λ_min(Λ_{SHOWN}) after each episode")
ax.step(episodes, threshold, "--", color="C3", where="post", label=f"2 × λ_min(Λ_{SHOWN}) at the previous switch")
ax.set(xscale="log", yscale="log", xlabel="episode", ylabel="λ_min",
       title=f"{len(switch_episodes)} switches in {DEMO_EPISODES} episodes (your InfoSwitch)")
ax.legend(fontsize=7, loc="upper left")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Try this
#
# - The action index enters ψ raw (0..24) while φ is ±1. Which direction of Λ_h grows fastest, and
#   which eigenvalue is then the bottleneck? Try scaling the action to [0, 1].
# - Replace λ_min by log det(Λ_h + I) rising by ln 2 (`statistic="det"` in the library). Does it
#   switch more or less often here? The paper says the determinant "can be particularly inaccurate".
# - The authors' code also switched on every newly reached h (`new_bucket_switch=True`): on Atari,
#   with episodes of thousands of steps, what would that cost?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. The action direction grows fastest: each visit adds a² (E[a²] ≈ 196 for a uniform 0..24) to it,
#    against 1 per ±1 coordinate. In the demo after 2,000 episodes Λ_0 has λ_max ≈ 385,000 with its
#    eigenvector almost exactly the action axis, and λ_min ≈ 1,580 along the sign coordinates: the
#    bottleneck is a φ direction. Scaling the action to [0, 1] (a/24) gives λ_max ≈ 2,480 and λ_min ≈
#    660, now along the action axis; the switches barely change (13 raw, 12 scaled, in 2,000 episodes,
#    measured with the library's `Info(form="text")` on the same stream), because the rule compares
#    λ_min with itself.
#
# 2. Much more often: on the demo's stream the library's `criteria.make("info", form="text",
#    statistic="det")` switches 822 times in 2,000 episodes, against 13 with λ_min. log det is the sum
#    of the logs of all 33 eigenvalues, so it rises by ln 2 as soon as their product doubles, which
#    growth in the already well-known directions achieves on its own, and it grows from the very first
#    visit, before Λ_h has full rank. It measures the total volume of information, not the least-known
#    direction that the doubling argument is about, which is why it can be "particularly inaccurate"
#    as a proxy.
#
# 3. In the demo `new_bucket_switch=True` adds exactly one switch per timestep h (23 against 13: the
#    10 timesteps of these episodes). With one Λ_h per timestep (the text form) an Atari run would
#    switch once for every timestep that an episode reaches for the first time: the whole first long
#    episode after learning starts, and then every step by which an episode outlasts all earlier ones.
#    Episodes of thousands of agent steps (up to 27K at the 108K-frame cap) make that thousands of
#    switches, arriving exactly as the agent learns to survive longer; a good answer notes that the
#    cost depends on the longest episode reached, not on how much is learned.
