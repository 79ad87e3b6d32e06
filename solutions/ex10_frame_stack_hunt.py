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
# # Exercise 10 — A silent-bug hunt: the observations the replay trains on
#
# **From the paper:** App. B: every agent acts on a stack of its last 4 observations (GYMIC: 4 states of
# 46 features; Atari: 4 frames), and learns from transitions sampled from a replay. **Wall time:** about 10 s.
#
# **Objectives**
# 1. Build a measurement that tells whether stacked observations are what the agent saw.
# 2. Use it to find, in code that runs without an error, where the replay's observations go wrong.
# 3. Fix it completely: the check below tells a partial fix from a full one.
#
# An agent plays GYMIC and, while it acts, stacks its last 4 states with the library's `FrameStack`. To save
# memory its replay stores every state once and rebuilds the stacks when it samples, with
# `stacks_as_written` below. Training runs and its curves look ordinary. One log line is odd.

# %% tags=["parameters"]
import os

LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"
CASES = 20 if LSRL_SMOKE else 200  # random cases for the checks (edge cases are always run)
EPISODES = 100 if LSRL_SMOKE else 1_000

# %%
import matplotlib.pyplot as plt
import numpy as np

import lsrl_lab
from lsrl_lab import checks
from lsrl_lab.replay import FrameStack

K = 4
env = lsrl_lab.envs.make_env("gymic")
env.action_space.seed(0)
stacker = FrameStack(K, env.observation_space.shape)
frames, starts, acted = [], [], []
for episode in range(EPISODES):
    state, _ = env.reset(seed=episode)
    obs, done = stacker.reset(state), False
    frames.append(state), starts.append(True), acted.append(obs)
    while not done:
        state, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
        if not done:
            obs = stacker.push(state)
            frames.append(state), starts.append(False), acted.append(obs)
frames, starts, acted = np.array(frames, np.float32), np.array(starts), np.array(acted)


def stacks_as_written(frames: np.ndarray, episode_starts: np.ndarray, k: int) -> np.ndarray:
    """The replay's stacks: for each stored step t, the k newest states up to t, zeros before an episode."""
    out = np.zeros((len(frames), k, *frames.shape[1:]), frames.dtype)
    begin = 0
    for t in range(len(frames)):
        if t > 0 and episode_starts[t - 1]:   # a new episode: nothing before it belongs to this stack
            begin = t
        for i, j in enumerate(range(t - k + 1, t + 1)):
            if j >= begin:
                out[t, i] = frames[j]
    return out


rebuilt = stacks_as_written(frames, starts, K)
differ = (rebuilt != acted).reshape(len(frames), -1).any(axis=1)
print(f"{len(frames):,} stored steps of {EPISODES} episodes; rebuilt != acted on {differ.mean():.1%} of them")

# %% [markdown]
# ## 1. The measurement
#
# Which stacks are wrong, and how? Comparing values says *that* they differ, not *why*. A sharper
# instrument: run the stacker on episode ids instead of states (frame t carries the id of its episode,
# 1, 2, 3, …), so that every rebuilt stack shows which episodes its entries came from (0 is padding).
# Write `leaky_rows`: given such a (T, k) array of ids, mark each row that holds an entry of another
# episode than its newest one.

# %%
def leaky_rows(stacked_ids: np.ndarray) -> np.ndarray:
    """(T,) bool: rows that hold an entry (other than padding) of another episode than their newest one."""
    ### BEGIN SOLUTION
    ### HINT: compare every entry of a row with the row's newest entry, and leave the padding out
    ids = np.asarray(stacked_ids)
    return ((ids != 0) & (ids != ids[:, -1:])).any(axis=1)
    ### END SOLUTION


# %%
checks.check_leak_detector(leaky_rows, cases=CASES)

# %%
episode_ids = np.cumsum(starts).astype(np.float32)[:, None]
leaks = leaky_rows(stacks_as_written(episode_ids, starts, K)[:, :, 0])
print(f"leaky rows: {int(leaks.sum())} of {len(leaks)}; at steps {np.flatnonzero(leaks)[:8].tolist()} ...")
print(f"of the rows that differ from what the agent saw, {np.mean(leaks[differ]):.0%} leak")

# %% [markdown]
# ## 2. The hunt
#
# Look at the leaky rows: at which step of their episode are they, and which episode do their extra entries
# come from? Are the leaky rows the only ones that differ from what the agent saw? Then read
# `stacks_as_written` again with those rows in mind. The check in §3 gives one more hint with each failed try.
#
# ## 3. The fix
#
# Write the stacker the replay should use: for each step, the k newest frames up to it, newest last, zeros
# before its episode's first frame (exactly what `FrameStack` gave the agent while it played).

# %%
def stack_frames(frames: np.ndarray, episode_starts: np.ndarray, k: int) -> np.ndarray:
    """(T, k, ...) stacks: for each stored step, what FrameStack gave the agent at that step."""
    ### BEGIN SOLUTION
    ### HINT: row t is exactly what FrameStack gave the agent at step t; each failed check shows one more hint
    frames = np.asarray(frames)
    out = np.zeros((len(frames), k, *frames.shape[1:]), frames.dtype)
    begin = 0
    for t in range(len(frames)):
        if episode_starts[t]:
            begin = t
        for i, j in enumerate(range(t - k + 1, t + 1)):
            if j >= begin:
                out[t, i] = frames[j]
    return out
    ### END SOLUTION


# %%
checks.check_frame_stacks(stack_frames, cases=CASES)

# %%
fixed = stack_frames(frames, starts, K)
print(f"your stacks: rebuilt != acted on {(fixed != acted).reshape(len(frames), -1).any(axis=1).mean():.1%} "
      f"of the steps; leaky rows: {int(leaky_rows(stack_frames(episode_ids, starts, K)[:, :, 0]).sum())}")
fig, axes = plt.subplots(1, 2, figsize=(9, 2.6), sharey=True)
for ax, stacks, title in ((axes[0], stacks_as_written, "as written"), (axes[1], stack_frames, "your stacks")):
    ids = stacks(episode_ids, starts, K)[:40, :, 0]
    ax.imshow(ids.T, aspect="auto", cmap="tab20", interpolation="nearest")
    leaking = np.flatnonzero(leaky_rows(ids))
    ax.plot(leaking, np.full(len(leaking), -0.8), "rv", clip_on=False, label="leaky rows")
    ax.set(title=f"{title}: {len(leaking)} leaky rows (red)", xlabel="stored step t")
axes[0].set(ylabel="stack slot (newest at the bottom)")
plt.show()

# %% [markdown]
# ## Try this
#
# - With episodes of about 9 GYMIC steps, what fraction of the replay's observations did the bug spoil,
#   and which ones? Why would an Atari agent (episodes of thousands of frames) barely notice, and a
#   GYMIC agent notice more?
# - `lsrl_lab/replay.py` rebuilds stacks in `ReplayRing.stacked` without a Python loop. How does it find
#   each stack's episode start, and where does it store the episode boundaries?

# %% [markdown] tags=["solution-only"]
# ## Worked answers (instructors)
#
# 1. The bug sets `begin` one step late, so the first 4 stored steps of every episode are wrong: step
#    0 holds the previous episode's last frames, steps 1–3 lose the episode's first frame to padding.
#    With episodes of 9.56 stored steps on average (1,000 episodes at the full budget) that is 39.4%
#    of the stored observations, as the notebook prints, and Σ min(length, 4) / Σ length = 39.6%
#    predicts it. An Atari episode of thousands of frames loses at most 4 stacks of them (below 0.4%
#    for 1,000 steps), while on GYMIC about two in five training inputs are wrong, among them every
#    stack of a stay's first four steps, so the agent learns its early decisions from corrupted
#    states.
#
# 2. `stacked(idx)` gathers, for each index, the positions idx − 3 … idx of the frame ring at once and
#    zeroes the slots whose offset back is larger than the entry's episode timestep, `timestep[idx] <
#    back`: an entry at timestep h has only h frames of its own episode before it. The boundaries are
#    therefore stored as the per-entry episode timestep h (`self.timestep`, 0 at an episode's first
#    step, written by `_write`), with the marker entries (`is_marker`) that `end_episode` writes
#    holding each episode's final frame.
