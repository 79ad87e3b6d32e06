"""Replay memory: frames stored once, stacks rebuilt at sampling time, a batched sum tree (paper App. B.1).

`UniformReplay` (SAC) and `PrioritizedReplay` (Rainbow) share one ring (`ReplayRing`); `FrameStack` builds
the agent's observation while acting, and must agree with `ReplayRing.stacked`, which rebuilds it.

Prioritised experience replay (Schaul et al. 2016), proportional variant with exponent omega = 0.5 and
importance-sampling exponent beta annealed 0.4 -> 1 (Table "basic hyper-parameters of Rainbow"); n-step
returns (n = 3). Each env frame is written once; the agent's stacked observation (the last `stack` frames,
zeros before the episode's first frame) is rebuilt from the frame ring when a batch is drawn, which is what
makes a 1M-transition buffer fit in memory (the Kaixhin/Rainbow layout).

Layout of the ring: one entry per env step holding the *newest* frame of the state acted from, the action,
the reward and the episode timestep h; when an episode ends one extra *marker* entry holds the final
frame (the last next-state) and whether the episode terminated or was truncated. Markers are never
sampled as transitions; they are what n-step targets bootstrap from at episode ends.
Taught in notebooks/02_gymic.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


class SumTree:
    """A binary sum tree over `capacity` leaves; samples a whole batch in one vectorised descent.

    Leaves hold priorities (already raised to omega); internal nodes hold the sum of their children;
    the root, `total`, is the sum of all priorities.
    """

    def __init__(self, capacity: int):
        if capacity < 1:
            raise ValueError(f"capacity must be positive, got {capacity}")
        self.capacity = int(capacity)
        self._leaves = 1 << max(0, (self.capacity - 1).bit_length())  # next power of two
        self._depth = self._leaves.bit_length() - 1
        self.tree = np.zeros(2 * self._leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def get(self, idx) -> np.ndarray:
        return self.tree[np.asarray(idx) + self._leaves]

    def update(self, idx, priorities) -> None:
        """Set leaf priorities; repeated indices are allowed (the last value given wins)."""
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        priorities = np.broadcast_to(np.asarray(priorities, dtype=np.float64), idx.shape)
        if np.any(priorities < 0) or not np.all(np.isfinite(priorities)):
            raise ValueError("priorities must be finite and non-negative")
        if np.any((idx < 0) | (idx >= self.capacity)):
            raise IndexError("sum-tree index out of range")
        tree = self.tree
        nodes = idx + self._leaves
        tree[nodes] = priorities
        if len(nodes) <= 4:  # the per-env-step path: scalar walks are cheaper than numpy calls
            for node in set(nodes.tolist()):
                node >>= 1
                while node:
                    tree[node] = tree[2 * node] + tree[2 * node + 1]
                    node >>= 1
            return
        for _ in range(self._depth):
            # Duplicate parents just write the same sum twice, so no np.unique is needed.
            nodes >>= 1
            tree[nodes] = tree[2 * nodes] + tree[2 * nodes + 1]

    def find(self, values: np.ndarray) -> np.ndarray:
        """Leaf index for each value in [0, total): the leaf whose prefix-sum interval holds it."""
        tree = self.tree
        nodes = np.ones(len(values), dtype=np.int64)
        values = np.asarray(values, dtype=np.float64).copy()
        for _ in range(self._depth):
            left = 2 * nodes
            left_sum = tree[left]
            # Going right needs mass there: float round-off must never land on an empty leaf.
            right = (values >= left_sum) & (tree[left + 1] > 0)
            right |= left_sum <= 0
            values = np.where(right, values - left_sum, values)
            nodes = np.where(right, left + 1, left)
        return nodes - self._leaves

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Stratified sampling: one uniform draw in each of `batch_size` equal slices of the total."""
        total = self.total
        if total <= 0:
            raise ValueError("cannot sample from a sum tree whose priorities are all zero")
        bounds = (np.arange(batch_size) + rng.random(batch_size)) * (total / batch_size)
        return self.find(np.minimum(bounds, np.nextafter(total, 0)))


def n_step_returns(rewards: np.ndarray, episode_ended: np.ndarray, gamma: float):
    """Truncated n-step returns G = sum_{j<m} gamma^j r_{t+j} (App. B.1, n-step returns).

    Args:
        rewards: (B, n) rewards r_t .. r_{t+n-1}.
        episode_ended: (B, n) True at column j when the episode ended right after reward j.
        gamma: discount factor.

    Returns:
        (G, m): the returns (B,) and the number of rewards used (B,); the target bootstraps from
        the state m steps ahead with discount gamma^m (times 0 if that state is terminal).
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    ended = np.asarray(episode_ended, dtype=bool)
    n = rewards.shape[1]
    # Reward j counts if the episode did not end after any earlier reward.
    counted = np.ones_like(ended)
    counted[:, 1:] = ~np.logical_or.accumulate(ended[:, :-1], axis=1)
    m = counted.sum(axis=1)
    G = (rewards * counted * gamma ** np.arange(n)).sum(axis=1)
    return G, m


class FrameStack:
    """The agent's observation: the last `stack` env frames, zeros before the episode's first frame.

    Must match `ReplayRing.stacked`, which rebuilds the same stacks from stored frames.
    """

    def __init__(self, stack: int, frame_shape, dtype=np.float32):
        self.obs = np.zeros((stack, *frame_shape), dtype=dtype)

    def reset(self, frame) -> np.ndarray:
        self.obs[:] = 0
        self.obs[-1] = frame
        return self.obs.copy()

    def push(self, frame) -> np.ndarray:
        self.obs[:-1] = self.obs[1:]
        self.obs[-1] = frame
        return self.obs.copy()


@dataclass
class Batch:
    """A sampled minibatch; `discount` is gamma^m times 0 at terminal states (the bootstrap weight)."""

    idx: np.ndarray
    obs: np.ndarray
    action: np.ndarray
    returns: np.ndarray
    next_obs: np.ndarray
    discount: np.ndarray
    weights: np.ndarray


class ReplayRing:
    """An n-step replay over a ring of frames; the sum tree marks (and, when prioritised, weighs) what
    can be sampled. Subclasses say how a batch is drawn.

    Args:
        capacity: entries in the ring (one per env step plus one per episode end).
        frame_shape, frame_dtype: one env frame (GYMIC: (46,) float32; Atari: (84, 84) uint8).
        stack: frames per agent observation (4 in the paper).
        multi_step: n of the n-step return.
        gamma: discount factor.
        action_shape, action_dtype: () int64 for discrete actions, (d,) float32 for continuous.
        seed: seeds the sampling generator.
    """

    def __init__(self, capacity: int, frame_shape, frame_dtype=np.float32, stack: int = 4,
                 multi_step: int = 3, gamma: float = 0.99, action_shape=(), action_dtype=np.int64,
                 seed: int = 0):
        if capacity <= stack + multi_step:
            raise ValueError(f"replay capacity {capacity} is too small for stack={stack}, n={multi_step}")
        self.capacity = int(capacity)
        self.stack, self.multi_step, self.gamma = int(stack), int(multi_step), float(gamma)
        self.frames = np.zeros((capacity, *frame_shape), dtype=frame_dtype)
        self.actions = np.zeros((capacity, *action_shape), dtype=action_dtype)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.timestep = np.zeros(capacity, dtype=np.int64)
        self.is_marker = np.zeros(capacity, dtype=bool)
        self.terminal = np.zeros(capacity, dtype=bool)
        self.tree = SumTree(capacity)
        self.max_priority = 1.0
        self.rng = np.random.default_rng(seed)
        self.pos = 0        # next write position
        self.size = 0       # entries written, capped at capacity
        self._pending: deque[int] = deque()  # this episode's entries still waiting for n successors

    def __len__(self) -> int:
        return self.size

    @property
    def ready(self) -> bool:
        """Whether a complete transition (one with its n successors, or its episode's end) is stored."""
        return self.tree.total > 0

    def _write(self, frame, action, reward, h: int, marker: bool, terminal: bool) -> int:
        w = self.pos
        if self.size == self.capacity:
            # The overwritten entry, and the oldest entries whose frame history held it, leave the tree.
            self.tree.update([(w + j) % self.capacity for j in range(self.stack)], 0.0)
        self.frames[w] = frame
        self.actions[w] = action
        self.rewards[w] = reward
        self.timestep[w] = h
        self.is_marker[w] = marker
        self.terminal[w] = terminal
        self.pos = (w + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        return w

    def _make_sampleable(self, w: int) -> None:
        self.tree.update([w], self.max_priority)  # new transitions enter at max priority

    def add(self, frame, action, reward: float, h: int) -> None:
        """Store the transition taken at episode timestep h from the state whose newest frame is `frame`."""
        w = self._write(frame, action, reward, h, marker=False, terminal=False)
        self._pending.append(w)
        if len(self._pending) > self.multi_step:  # its n successors now exist
            self._make_sampleable(self._pending.popleft())

    def end_episode(self, final_frame, terminated: bool) -> None:
        """Write the episode's final next-state frame; every waiting transition becomes sampleable."""
        h = int(self.timestep[(self.pos - 1) % self.capacity]) + 1
        self._write(final_frame, 0, 0.0, h, marker=True, terminal=terminated)
        while self._pending:
            self._make_sampleable(self._pending.popleft())

    def stacked(self, idx: np.ndarray) -> np.ndarray:
        """Rebuild the agent observations (B, stack, *frame) at ring positions idx, oldest frame first."""
        back = np.arange(self.stack - 1, -1, -1)
        pos = (idx[:, None] - back) % self.capacity
        obs = self.frames[pos]
        before_start = self.timestep[idx][:, None] < back  # frames from before the episode began
        if before_start.any():
            obs[before_start] = 0
        return obs

    def get(self, idx, weights=None) -> Batch:
        """The n-step transitions at ring positions idx (the deterministic half of `sample`)."""
        idx = np.asarray(idx, dtype=np.int64)
        n = self.multi_step
        ahead = (idx[:, None] + np.arange(n + 1)) % self.capacity
        G, m = n_step_returns(self.rewards[ahead[:, :n]], self.is_marker[ahead[:, 1:]], self.gamma)
        nxt = ahead[np.arange(len(idx)), m]
        done = self.is_marker[nxt] & self.terminal[nxt]
        discount = np.where(done, 0.0, self.gamma ** m)
        w = np.ones(len(idx), dtype=np.float32) if weights is None else weights
        return Batch(idx=idx, obs=self.stacked(idx), action=self.actions[idx],
                     returns=G.astype(np.float32), next_obs=self.stacked(nxt),
                     discount=discount.astype(np.float32), weights=w.astype(np.float32))

    _RING = ("frames", "actions", "rewards", "timestep", "is_marker", "terminal")

    def state_dict(self) -> dict:
        """What a checkpoint needs: the entries written so far, the sum tree, positions and the RNG."""
        n = self.size
        return {**{name: getattr(self, name)[:n] for name in self._RING}, "tree": self.tree.tree,
                "max_priority": self.max_priority, "rng": self.rng.bit_generator.state, "pos": self.pos,
                "size": n, "pending": list(self._pending)}

    def load_state_dict(self, state: dict) -> None:
        n = int(state["size"])
        for name in self._RING:
            getattr(self, name)[:n] = state[name]
        self.tree.tree[:] = state["tree"]
        self.max_priority = float(state["max_priority"])
        self.rng.bit_generator.state = state["rng"]
        self.pos, self.size, self._pending = int(state["pos"]), n, deque(state["pending"])

    def _require_ready(self) -> None:
        if not self.ready:
            raise ValueError("the replay holds no complete transition yet")

    def recent_states(self, batch_size: int, recent: int, rng: np.random.Generator) -> np.ndarray:
        """`batch_size` states drawn uniformly from the most recent `recent` transitions (Sec. 4.3)."""
        return self.stacked(self.recent_slots(batch_size, recent, rng))

    def recent_slots(self, batch_size: int, recent: int, rng: np.random.Generator) -> np.ndarray:
        """The ring positions of `recent_states` (the same draws from rng)."""
        if self.size == 0:
            raise ValueError("the replay is empty")
        # Once the ring has wrapped, its oldest stack-1 entries lost the frames of their history; one
        # more is left out because a marker drawn there is replaced by the (broken) entry before it.
        usable = self.size if self.size < self.capacity else self.capacity - self.stack
        window = min(recent, usable)
        idx = (self.pos - 1 - rng.integers(0, window, size=batch_size)) % self.capacity
        # A marker holds a final state, not a transition: use the transition just before it.
        return np.where(self.is_marker[idx], (idx - 1) % self.capacity, idx)


class UniformReplay(ReplayRing):
    """Uniform n-step replay over complete transitions (SAC: no prioritisation)."""

    def sample(self, batch_size: int) -> Batch:
        """`batch_size` complete transitions drawn uniformly, with replacement."""
        self._require_ready()
        idx = self.rng.integers(0, self.size, size=batch_size)
        bad = self.tree.get(idx) <= 0  # pending or overwritten entries: redraw the few that are
        while bad.any():
            idx[bad] = self.rng.integers(0, self.size, size=int(bad.sum()))
            bad = self.tree.get(idx) <= 0
        return self.get(idx)


class PrioritizedReplay(ReplayRing):
    """Proportional prioritised n-step replay (Schaul et al. 2016); new transitions enter at max priority.

    Args: those of `ReplayRing`, plus priority_exponent (omega; stored priorities are |TD|^omega).
    """

    def __init__(self, capacity: int, frame_shape, frame_dtype=np.float32, stack: int = 4,
                 multi_step: int = 3, gamma: float = 0.99, priority_exponent: float = 0.5,
                 action_shape=(), action_dtype=np.int64, seed: int = 0):
        super().__init__(capacity, frame_shape, frame_dtype, stack, multi_step, gamma, action_shape,
                         action_dtype, seed)
        self.priority_exponent = float(priority_exponent)

    def sample(self, batch_size: int, beta: float = 0.4) -> Batch:
        """A prioritised batch with importance-sampling weights (N P(i))^-beta / max."""
        self._require_ready()
        idx = self.tree.sample(batch_size, self.rng)
        probs = self.tree.get(idx) / self.tree.total
        weights = (self.size * probs) ** -beta
        return self.get(idx, weights / weights.max())

    def update_priorities(self, idx, td_errors) -> None:
        """Priorities p = |delta|^omega for the sampled transitions (duplicates allowed)."""
        p = np.power(np.abs(np.asarray(td_errors, dtype=np.float64)) + 1e-8, self.priority_exponent)
        self.tree.update(idx, p)
        self.max_priority = max(self.max_priority, float(p.max()))
