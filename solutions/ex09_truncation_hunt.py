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
# # Exercise 9 — A silent-bug hunt: values that look right
#
# **From the paper:** Sec. 5.1 and App. B: every episode in the benchmark has a cap (GYMIC's stay, Atari's
# 108K frames, MuJoCo's 1,000 steps), and the agents bootstrap their targets (Rainbow's n-step C51 target,
# SAC's soft Q target). **Wall time:** about 5 s.
#
# **Objectives**
# 1. Decide, with a measurement you build, whether a learned value function is right.
# 2. Find the cause of what the measurement shows, in code that runs without an error.
# 3. Fix it completely: the check below tells a partial fix from a full one.
#
# Here is a small task and a learner. A policy walks along a chain of 5 states, starting at state 0: at
# each step it moves one state right with probability 1/2 and stays otherwise, and earns a reward of 1.
# Reaching state 4 ends the episode. Episodes are also cut after 6 steps, but that cap is not part of the
# task: it is a time limit on how long the collector plays (as the benchmark's caps are: Atari's 108K frames
# and MuJoCo's 1,000 steps limit a run, not the game), so the values wanted are those of the chain itself,
# where only state 4 ends an episode and a state's value does not depend on how long the episode has
# lasted. The data collector and the learner below are written the way many RL codebases write them; the learner fits V(s) by repeated
# one-step TD backups over the collected transitions, with γ = 0.9, and it converges smoothly.

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 20 if LSRL_SMOKE else 200  # random cases for the checks (edge cases are always run)
EPISODES = 2_000 if LSRL_SMOKE else 20_000

# %%
import matplotlib.pyplot as plt
import numpy as np

from lsrl_lab import checks

GAMMA, TIME_LIMIT, N = 0.9, 6, 5
P = np.zeros((N, N))                      # P[s, s']: the policy's transition probabilities
for s in range(N - 1):
    P[s, s] = P[s, s + 1] = 0.5
REWARDS = np.array([1.0, 1.0, 1.0, 1.0, 0.0])
TERMINAL = np.array([False, False, False, False, True])


def collect(episodes: int, rng: np.random.Generator) -> dict:
    """Run the policy; like a vectorised gymnasium env, the env resets itself when an episode ends, and the
    state it returns then is the next episode's first one (the real last state is in `final_states`)."""
    rows = []
    for _ in range(episodes):
        s = 0
        for t in range(TIME_LIMIT):
            s_next = min(s + int(rng.random() < 0.5), N - 1)
            terminated = bool(TERMINAL[s_next])
            truncated = not terminated and t == TIME_LIMIT - 1
            returned = 0 if (terminated or truncated) else s_next     # what env.step hands back
            rows.append((s, REWARDS[s], returned, s_next, terminated, truncated))
            if terminated or truncated:
                break
            s = s_next
    states, rewards, next_states, final_states, terminated, truncated = map(np.array, zip(*rows))
    return {"states": states, "rewards": rewards, "next_states": next_states, "final_states": final_states,
            "terminated": terminated, "truncated": truncated}


def targets_as_written(rewards, next_states, final_states, terminated, truncated, values, gamma):
    """The learner's one-step TD targets."""
    done = terminated | truncated
    return rewards + gamma * values[next_states] * (1.0 - done)


def fit_values(data: dict, targets, sweeps: int = 200) -> np.ndarray:
    """V(s) <- the mean TD target of the transitions from s, repeated until it settles."""
    values = np.zeros(N)
    counts = np.bincount(data["states"], minlength=N)
    fields = {k: v for k, v in data.items() if k != "states"}
    for _ in range(sweeps):
        t = targets(**fields, values=values, gamma=GAMMA)
        values = np.where(counts > 0, np.bincount(data["states"], weights=t, minlength=N) / np.maximum(counts, 1), 0)
    return values


data = collect(EPISODES, np.random.default_rng(0))
learned = fit_values(data, targets_as_written)
fig, ax = plt.subplots(figsize=(6, 2.6))
ax.plot(range(N), learned, "o-", label="learned V(s)")
ax.set(xlabel="state s", ylabel="value", title=f"{len(data['states']):,} transitions, gamma = {GAMMA}")
ax.legend(fontsize=8)
plt.show()
print("learned V:", learned.round(3))

# %% [markdown]
# ## 1. The measurement
#
# Are those values right? For this task the exact answer can be computed, because the transition
# probabilities are known: V(s) = r(s) + γ Σ_s' P(s, s') V(s'), with V = 0 at a terminal state (the episode is
# over there). Write `exact_values`; `P` is (n, n), `rewards` and `terminal` are (n,).

# %%
def exact_values(P: np.ndarray, rewards: np.ndarray, terminal: np.ndarray, gamma: float) -> np.ndarray:
    """The value of every state under the policy whose transition matrix is P."""
    ### BEGIN SOLUTION
    ### HINT: the Bellman equation is linear in V: write it as A V = b and let np.linalg.solve do the rest
    live = np.where(terminal[:, None], 0.0, P)
    return np.linalg.solve(np.eye(len(rewards)) - gamma * live, np.where(terminal, 0.0, rewards))
    ### END SOLUTION


# %%
checks.check_exact_values(exact_values, cases=CASES)

# %%
exact = exact_values(P, REWARDS, TERMINAL, GAMMA)
print("exact V:  ", exact.round(3))
print("learned V:", learned.round(3))
print("gap:      ", (learned - exact).round(3))

# %% [markdown]
# ## 2. The hunt
#
# The learner has plenty of data and has converged, so the gap is not noise. Find where it comes from:
# look at what `collect` records at each step, and at what the targets do with each field. Measure before
# you edit: which states are off, by how much, and which of their transitions differ from the others? The
# check in §3 gives one more hint with each failed try.

# %%
ended_by_cap = data["truncated"]
print(f"{int(data['terminated'].sum()):,} transitions end an episode at state {N - 1}; "
      f"{int(ended_by_cap.sum()):,} end one at the {TIME_LIMIT}-step cap")

# %% [markdown]
# ## 3. The fix
#
# Write the targets the learner should use. You get every field `collect` records; `final_states` is the
# real last state of each transition (equal to `next_states` except where the env reset itself).

# %%
def td_targets(rewards, next_states, final_states, terminated, truncated, values, gamma):
    """One-step TD targets that converge to the exact values."""
    ### BEGIN SOLUTION
    ### HINT: targets whose fixed point is the exact values of the task; each failed check shows one more hint
    return rewards + gamma * values[final_states] * (1.0 - terminated)
    ### END SOLUTION


# %%
checks.check_td_targets(td_targets, cases=CASES)

# %%
fixed = fit_values(data, td_targets)
fig, ax = plt.subplots(figsize=(6, 2.6))
ax.plot(range(N), exact, "k--", label="exact V(s)")
ax.plot(range(N), learned, "o-", label="as written")
ax.plot(range(N), fixed, "s-", label="your targets")
ax.set(xlabel="state s", ylabel="value")
ax.legend(fontsize=8)
plt.show()
print(f"largest gap to the exact values: as written {abs(learned - exact).max():.3f}, yours {abs(fixed - exact).max():.3f}")

# %% [markdown]
# ## Try this
#
# - Which states were hurt most by the bug, and why those? (Count how often each state is visited at the
#   last step before the cap.)
# - The library's replay (`lsrl_lab/replay.py`) stores `terminated` and `truncated` separately and keeps
#   the real last frame of an episode. Find where, and check that its n-step targets bootstrap at a cap.

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. Counting the full-budget data (20,000 episodes, 114,957 transitions): the share of each state's
#    transitions that end at the cap is 1.6% for state 0, 8.9% for state 1, 23.2% for state 2 and
#    22.7% for state 3, so the bug cuts the bootstrap most often at states 2 and 3 (reaching step 6
#    without finishing means having moved right only two or three times in the first five steps). The
#    values show that plus propagation: the gaps to the exact values are −1.15, −1.29, −1.08, −0.50
#    for states 0–3, i.e. 21%, 28%, 33% and 27% of the exact 5.52, 4.52, 3.31, 1.82. State 2 loses the
#    largest share; states 0 and 1 are cut rarely but inherit the underestimates of the states they
#    bootstrap from.
#
# 2. In `ReplayRing.end_episode(final_frame, terminated)` the episode's real last frame is written as
#    an extra marker entry, with `terminal` set only when the episode terminated; a truncated episode
#    gets a marker with `terminal=False` (so "truncated" is a marker that is not terminal).
#    `ReplayRing.get` computes `done = is_marker[nxt] & terminal[nxt]` and the discount 0 only then,
#    and `stacked(nxt)` rebuilds the next observation from the marker's frame. Checked on a 5-step
#    episode ending in a cap: the last two transitions get discounts 0.81 and 0.9 (γ^m, bootstrapping
#    from the final frame); with `terminated=True` they get 0.
