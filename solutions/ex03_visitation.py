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
# # Exercise 3 — Visitation-based switching with SimHash
#
# **From the paper:** Sec. 4.4 "Visitation-based Switching" and Algorithm 2 (after Bai et al. 2019).
# **Wall time:** about 10 s.
#
# **Objectives**
# 1. Hash a high-dimensional state into a short code with a random projection, φ(x) = sign(A·g(x)).
# 2. Write the trigger "the count just reached 1, 2, 4, 8, …".
# 3. Put both together into the visitation criterion and watch its switches thin out exponentially.
#
# Tabular theory switches when the visit count n(x, a) of some state-action pair reaches a power of
# two; the number of switches then grows only logarithmically with the number of visits. States are
# continuous here, so the paper counts *hashed* states: A is a fixed k×D matrix with N(0, 1) entries
# (k = 32), g flattens x into a D-vector, and states whose projections have the same signs share a
# count. The library's version: `lsrl_lab/hashing.py` (SimHash) and `lsrl_lab/criteria/visitation.py`.

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 5 if LSRL_SMOKE else 40       # random cases (streams) per check
DEMO_STEPS = 2_000 if LSRL_SMOKE else 20_000  # length of the demo stream, in env steps

# %%
import matplotlib.pyplot as plt
import numpy as np

from lsrl_lab import checks

# %% [markdown]
# ## 1. φ(x) = sign(A · g(x))
#
# Return a float vector of k entries, each +1 or −1. `x` can have any shape (4 stacked GYMIC states
# are (4, 46); Atari frames are uint8): g flattens it. A projection that is exactly 0 counts as +1
# (note that `np.sign(0)` is 0).

# %%
def phi(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """SimHash code of state x: the signs (+1/-1) of A @ g(x), with g the flatten function."""
    ### BEGIN SOLUTION
    ### HINT: flatten x with np.ravel, project with A @ ..., then np.where(... >= 0, 1.0, -1.0)
    projection = A @ np.ravel(x).astype(np.float32)
    return np.where(projection >= 0, 1.0, -1.0)
    ### END SOLUTION


# %%
checks.check_visitation(phi=phi, cases=CASES)

# %% [markdown]
# ## 2. The trigger: n ∈ {1, 2, 4, 8, …}
#
# n is the count *after* incrementing, so a first visit (n = 1) triggers. Zero is not in the set.

# %%
def is_switch_count(n: int) -> bool:
    """True when the visit count n is a power of two (1, 2, 4, 8, ...)."""
    ### BEGIN SOLUTION
    ### HINT: a power of two has exactly one bit set; or halve n while it is even
    return n >= 1 and n & (n - 1) == 0
    ### END SOLUTION


# %%
checks.check_visitation(is_switch_count=is_switch_count)

# %% [markdown]
# ## 3. The criterion
#
# `VisitationCounter(A)` keeps one count per hashed pair (φ(x), a) (discrete actions: a is an int).
# `visit(obs, action)` increments that count and returns whether the criterion says "switch" now.
# The key must be hashable: a tuple or `bytes` of the signs works.

# %%
class VisitationCounter:
    """The visitation criterion of Algorithm 2 on SimHash codes of the states."""

    def __init__(self, A: np.ndarray):
        ### BEGIN SOLUTION
        ### HINT: keep A, and a dict from hashed pair to visit count
        self.A = A
        self.counts = {}
        ### END SOLUTION

    def visit(self, obs: np.ndarray, action: int) -> bool:
        """Count (phi(obs), action) once more; True when that count just reached 1, 2, 4, 8, ..."""
        ### BEGIN SOLUTION
        ### HINT: a dict keyed on the hashed pair: phi as bytes or a tuple, the action as an int
        key = (phi(self.A, obs).tobytes(), int(action))
        self.counts[key] = self.counts.get(key, 0) + 1
        return is_switch_count(self.counts[key])
        ### END SOLUTION


# %%
checks.check_visitation(counter=VisitationCounter, cases=CASES)

# %% [markdown]
# ## How often does it switch?
#
# A stream of states that jitter around 5 prototypes (noise of size `NOISE` per feature), with 25
# actions as on GYMIC. Count the switches your criterion asks for as the stream grows: each new
# hashed pair costs one switch, and each known pair only log2 of its visits.
#
# The figure shows the count-doubling bound: a pair visited n times has triggered at n = 1, 2, 4, …,
# 2^⌊log₂ n⌋, that is 1 + ⌊log₂ n⌋ times, so after any number of steps the criterion has switched exactly
# Σ_pairs (1 + ⌊log₂ n_pair⌋) times (`n.bit_length()` is 1 + ⌊log₂ n⌋; the demo counts the pairs itself).
# Your counter's curve should lie on it; the number of pairs is its floor (one switch per new pair), and
# None's one switch per step its ceiling.

# %%
NOISE = 0.05
rng = np.random.default_rng(0)
A = rng.standard_normal((32, 4 * 46))
counter = VisitationCounter(A)
prototypes = rng.standard_normal((5, 4 * 46))
switches = 0
visits = {}  # the demo's own count per hashed pair, for the bound below (independent of your counter)
marks = set(np.unique(np.geomspace(1, DEMO_STEPS, 60).astype(int)).tolist())
trace = []   # (env step, your switches, hashed pairs, sum over pairs of 1 + floor(log2 n))
for k in range(1, DEMO_STEPS + 1):
    obs, action = prototypes[rng.integers(5)] + NOISE * rng.standard_normal(4 * 46), int(rng.integers(25))
    switches += counter.visit(obs, action)
    key = (tuple(A @ obs >= 0), action)
    visits[key] = visits.get(key, 0) + 1
    if k in marks:
        trace.append((k, switches, len(visits), sum(n.bit_length() for n in visits.values())))
    if k in (DEMO_STEPS // 100, DEMO_STEPS // 10, DEMO_STEPS):
        print(f"after {k:>6} env steps: {switches:>5} switches, {len(counter.counts):>5} hashed pairs seen")

steps, yours, pairs, bound = np.array(trace).T
fig, ax = plt.subplots(figsize=(6.5, 3.2))
ax.plot(steps, steps, "k:", lw=1, label="None (a switch per env step)")
ax.plot(steps, bound, "-", color="C1", lw=4, alpha=0.4, label="Σ (1 + ⌊log₂ n⌋) over hashed pairs")
ax.plot(steps, yours, "-", color="C0", label="your criterion's switches")
ax.plot(steps, pairs, "--", color="C2", label="hashed pairs seen")
ax.set(xscale="log", yscale="log", xlabel="env step", ylabel="cumulative switches",
       title=f"{int(yours[-1])} switches in {DEMO_STEPS:,} steps; the bound says {int(bound[-1])}")
ax.legend(fontsize=7)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Try this
#
# - Set `NOISE = 0.3`: almost every state gets a new code, and the criterion switches nearly as often
#   as None. Now lower k (the rows of A) to 8: fewer codes, fewer switches, but coarser counts.
# - Atari frames are 4 × 84 × 84 = 28,224 numbers per state. Is a new code per state likely there?
# - On GYMIC the paper found Visitation about as costly as None (RSI 0). Explain why from the demo.
# - The authors' SAC code hashed [x; a] jointly for continuous actions. Why can't a continuous action
#   be a dictionary key the way an action index can?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. Measured with this notebook's demo over the full 20,000 env steps: NOISE = 0.05 gives 2,215
#    switches and 560 hashed pairs, NOISE = 0.3 gives 15,506 switches and 11,546 pairs (None would
#    switch at all 20,000). With NOISE = 0.3 and k = 8 rows of A it drops to 4,646 switches and 1,704
#    pairs (the stream differs a little, since A is drawn from the same generator). Fewer bits means
#    at most 2^8 × 25 = 6,400 keys, so more states share a count and their counts reach high powers of
#    2; the price is that states that differ are counted as one, so the counts no longer say which
#    situations are new.
#
# 2. Less likely than the dimension suggests. A code is the signs of 32 projections; for uint8 frames
#    much of each projection comes from the static background, and consecutive frames differ in a few
#    pixels, so many states share a code (and the same screens recur exactly). The shipped Atari runs
#    confirm it: Visitation deployed 249 times on Pong and 929 on Breakout, against None's 22,500
#    (`results/README.md`), while on GYMIC's and MuJoCo's continuous states it deploys as often as
#    None.
#
# 3. GYMIC's states are continuous and noisy: every patient's features differ, like the demo with
#    NOISE = 0.3, so nearly every hashed (φ(x), a) is new, with 25 actions multiplying the keys. A new
#    pair fires at its first visit (count 1), so the criterion asks to deploy at almost every step,
#    and Eq. 1 then counts a switch at every update, as for None. In the shipped runs Visitation's
#    cost is exactly None's (20,000), so ln(max(Ĉ/C, 1)) = 0.
#
# 4. A continuous action is a float vector drawn from a continuous distribution: two actions are
#    almost never exactly equal, so a key on the raw floats would be new at every step (and a numpy
#    array is not hashable at all; its bytes would be, but would still almost never repeat). An action
#    index is one of a few integers, so (φ(x), a) pairs recur. Hashing [x; a] jointly puts the action
#    through the same sign-projection, so nearby actions share a code and counts can grow.
