"""The Atari replay layout against what the agent actually saw: uint8 frames, stack 4, n = 3 (App. B.1).

The replay is driven exactly as `loop.run` and `RainbowAgent.observe` drive it: `FrameStack` builds the
observation, `add(obs[-1], a, r, h)` stores it, and at an episode end `end_episode(next_frame, terminated)`
stores the final frame. Beside it an independent record keeps every observation the agent acted from
(checked against stacks built straight from the env's frames), every action and reward, and from those
the n-step targets worked out by hand: G = sum_{j<m} gamma^j r_{t+j}, m = min(n, steps left), the next
state is the observation m steps on (the final next-state at an episode end), and the bootstrap weight
is gamma^m, or 0 when that state is terminal (a truncated episode still bootstraps).

Every frame is random and distinct (a serial number in its first bytes), so a stack rebuilt from the wrong
ring entries can never match by chance. The rings are small (61 and 100 entries) and thousands of entries
are written, so the write pointer wraps many times, through episodes of length 1, shorter than the stack,
and longer than the ring.
"""

import numpy as np
import pytest

from lsrl_lab.replay import FrameStack, PrioritizedReplay, UniformReplay

STACK, N, GAMMA = 4, 3, 0.9
NUM_ACTIONS = 6


# ===================================================================================== the simulation


class _ScriptedEnv:
    """Plays episodes of planned (length, terminates) with random distinct uint8 frames and rewards.

    `frames` holds this episode's frames: frames[0] from reset, frames[t] after the t-th step.
    """

    def __init__(self, plan, frame_shape, seed):
        self.plan, self.shape = list(plan), tuple(frame_shape)
        self.rng = np.random.default_rng(seed)
        self.serial, self.episode = 0, -1

    def _frame(self) -> np.ndarray:
        f = self.rng.integers(0, 256, size=self.shape, dtype=np.uint8)
        s = self.serial
        self.serial += 1
        f.reshape(-1)[:3] = (s & 0xFF, (s >> 8) & 0xFF, (s >> 16) & 0xFF)  # no two frames are equal
        self.frames.append(f.copy())
        return f

    def reset(self):
        self.episode += 1
        self.length, self.terminates = self.plan[self.episode]
        self.t, self.frames = 0, []
        return self._frame(), {}

    def step(self, action):
        assert 0 <= action < NUM_ACTIONS
        self.t += 1
        reward = float(self.rng.integers(-4, 5)) / 2  # exact in float32
        end = self.t == self.length
        return self._frame(), reward, end and self.terminates, end and not self.terminates, {}


def _plan(rng, episodes: int, capacity: int, repeats: int = 3):
    """Mostly short episodes (so boundaries are everywhere), every edge case, two longer than the ring."""
    plan = []
    for _ in range(episodes):
        length = int(rng.integers(1, 6)) if rng.random() < 0.5 else int(rng.integers(6, 30))
        plan.append((length, bool(rng.random() < 0.5)))
    edges = [(length, term) for length in (1, 2, 3, 4, 5) for term in (True, False)]
    edges += [(2 * capacity + 5, False), (capacity + 3, True)]
    for e in edges * repeats:  # each edge case at random places: early, and after the ring has wrapped
        plan.insert(int(rng.integers(0, len(plan) + 1)), e)
    return plan


def _stack_from_frames(frames, t) -> np.ndarray:
    """The observation at episode time t built straight from the env's frames: zeros before frame 0."""
    out = np.zeros((STACK, *frames[0].shape), dtype=np.uint8)
    for back in range(STACK):
        if t - back >= 0:
            out[STACK - 1 - back] = frames[t - back]
    return out


class _Record:
    """What the agent saw, kept apart from the replay.

    Global entry g is the g-th write (one per `add`, one marker per `end_episode`, the ring's documented
    layout); it lives at ring position g % capacity until overwritten. `expected[g]` is filled in once
    transition g is complete (n later steps seen, or its episode over).
    """

    def __init__(self):
        self.entries = []   # per global entry: (episode, t), t = episode length for the marker
        self.obs = []       # per episode: the observations acted from, then the final next-state
        self.rewards = []
        self.first = []     # per episode: global index of its first entry
        self.actions = {}   # per global entry of a transition
        self.expected = {}

    def step(self, obs, action, reward, next_frame, h, terminated, truncated, env_frames):
        assert obs.dtype == np.uint8 and obs.shape == (STACK, *env_frames[0].shape)
        _assert_equal(obs, _stack_from_frames(env_frames, h), "FrameStack")  # the loop's obs, as we think
        if h == 0:
            self.obs.append([])
            self.rewards.append([])
            self.first.append(len(self.entries))
        e = len(self.obs) - 1
        assert len(self.obs[e]) == h
        self.obs[e].append(obs.copy())
        self.rewards[e].append(float(reward))
        self.actions[len(self.entries)] = action
        self.entries.append((e, h))
        if h >= N:  # transition h - N now has its n successors: m = n, next state x_h
            self._complete(e, h - N, N, final=False, terminal=False)
        if terminated or truncated:
            final = np.concatenate([obs[1:], next_frame[None]])  # the next observation the agent would see
            _assert_equal(final, _stack_from_frames(env_frames, h + 1), "final next-state")
            self.obs[e].append(final)
            self.entries.append((e, h + 1))
            length = h + 1
            for k in range(max(0, length - N), length):  # the waiting ones bootstrap from the final state
                self._complete(e, k, length - k, final=True, terminal=terminated)

    def _complete(self, e, k, m, final, terminal):
        g = self.first[e] + k
        assert g not in self.expected
        G = sum(GAMMA ** j * self.rewards[e][k + j] for j in range(m))
        self.expected[g] = dict(obs=self.obs[e][k], action=self.actions[g], G=G,
                                discount=0.0 if terminal else GAMMA ** m, next_obs=self.obs[e][k + m],
                                h=k, m=m, next_is_final=final, terminal=terminal)


def _simulate(frame_shape, capacity, episodes, seed, prioritized=True, repeats=3):
    """Generator: drives the replay like loop.run + RainbowAgent.observe, yielding after every env step."""
    rng = np.random.default_rng(seed)
    plan = _plan(rng, episodes, capacity, repeats)
    env = _ScriptedEnv(plan, frame_shape, seed + 1)
    kind = PrioritizedReplay if prioritized else UniformReplay
    rb = kind(capacity, frame_shape, np.uint8, stack=STACK, multi_step=N, gamma=GAMMA, seed=seed + 2)
    rec = _Record()
    stacker = FrameStack(STACK, frame_shape, np.uint8)
    for _ in plan:
        frame, _ = env.reset()
        obs, h = stacker.reset(frame), 0
        while True:
            action = int(rng.integers(NUM_ACTIONS))
            frame, reward, terminated, truncated, _ = env.step(action)
            # RainbowAgent.observe: the replay calls, verbatim
            rb.add(obs[-1], action, reward, h)
            if terminated or truncated:
                rb.end_episode(frame, terminated)
            rec.step(obs, action, reward, frame, h, terminated, truncated, env.frames)
            yield rb, rec, rng
            if terminated or truncated:
                break
            obs, h = stacker.push(frame), h + 1


# ========================================================================================= the checks


def _global_at(rb, W):
    """Global entry now held at each written ring position (the newest g < W with g = pos mod capacity)."""
    cap = rb.capacity
    pos = np.arange(min(W, cap))
    return pos + cap * ((W - 1 - pos) // cap)


def _history_in_ring(exp, g, W, cap) -> bool:
    """Every ring entry that obs and next_obs read (stack history, n-step lookahead) is still g's own."""
    oldest = max(0, W - cap)
    return g - min(exp["h"], STACK - 1) >= oldest and g + exp["m"] < W


def _assert_equal(actual, expected, what):
    """Bit-exact comparison; np.array_equal first (assert_array_equal is slow on megabytes of uint8)."""
    if not np.array_equal(actual, expected):
        np.testing.assert_array_equal(actual, expected, err_msg=what)


def _assert_batch_matches(rb, rec, batch, W):
    g_at = _global_at(rb, W)
    assert batch.obs.dtype == np.uint8 and batch.next_obs.dtype == np.uint8  # never upcast
    assert batch.obs.shape == (len(batch.idx), STACK, *rb.frames.shape[1:])
    assert batch.next_obs.shape == batch.obs.shape
    exps = []
    for pos in batch.idx.tolist():
        assert pos < len(g_at), f"ring position {pos} was never written"
        g = int(g_at[pos])
        assert g in rec.expected, f"position {pos} (global {g}, {rec.entries[g]}) is a marker or incomplete"
        exp = rec.expected[g]
        assert _history_in_ring(exp, g, W, rb.capacity), f"position {pos}: its history was overwritten"
        exps.append(exp)
    _assert_equal(batch.obs, np.stack([e["obs"] for e in exps]), "obs")
    _assert_equal(batch.next_obs, np.stack([e["next_obs"] for e in exps]), "next_obs")
    np.testing.assert_array_equal(batch.action, [e["action"] for e in exps])
    np.testing.assert_allclose(batch.returns, [e["G"] for e in exps], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(batch.discount, [e["discount"] for e in exps], rtol=1e-6, atol=0)
    return exps


def _serials(stack) -> list:
    """The serial numbers of a stack's frames, '-' for a zero (before-the-episode) frame."""
    flat = stack.reshape(len(stack), -1).astype(np.int64)
    return ["-" if not f.any() else int(f[0] + (f[1] << 8) + (f[2] << 16)) for f in flat]


def _check_ring(rb, rec, coverage):
    """Every position the tree can draw is a true transition; every sound, complete one can be drawn."""
    cap, W = rb.capacity, len(rec.entries)
    assert len(rb) == min(W, cap)
    prio = rb.tree.get(np.arange(cap))
    assert np.all(prio[min(W, cap):] == 0)
    g_at = _global_at(rb, W)
    live = np.flatnonzero(prio > 0)
    if len(live):
        exps = _assert_batch_matches(rb, rec, rb.get(live), W)
        coverage["checked"] += len(exps)
        for pos, e in zip(live.tolist(), exps):
            coverage["terminal next"] += e["terminal"] and e["next_is_final"]
            coverage["truncated next"] += (not e["terminal"]) and e["next_is_final"]
            coverage["zero-padded obs"] += e["h"] < STACK - 1
            coverage["stack wraps the ring end"] += pos < STACK - 1 and e["h"] > pos
            coverage["after 3 wraps"] += W > 3 * cap
    # markers are never drawable; positions whose history was overwritten are never drawable
    for pos, g in enumerate(g_at.tolist()):
        e, t = rec.entries[g]
        if g not in rec.expected:
            assert prio[pos] == 0, f"position {pos} holds a marker or an incomplete transition"
            coverage["marker at 0"] += t == len(rec.rewards[e])
        elif not _history_in_ring(rec.expected[g], g, W, cap):
            assert prio[pos] == 0, f"position {pos}: stack history overwritten but still drawable"
            coverage["overwritten history at 0"] += 1
        elif W <= cap or g >= W - cap + STACK - 1:
            # Only the oldest stack-1 entries may be dropped conservatively when the ring wraps.
            assert prio[pos] > 0, f"position {pos} (global {g}) is a sound complete transition, never drawable"
    return coverage


def _coverage():
    return {k: 0 for k in ("checked", "terminal next", "truncated next", "zero-padded obs",
                           "stack wraps the ring end", "after 3 wraps", "marker at 0",
                           "overwritten history at 0", "sampled")}


def _sample_and_learn(rb, rec, rng, coverage, batch_size=32):
    """The agent's update: a batch, checked against the record, then new priorities from 'TD errors'."""
    prioritized = isinstance(rb, PrioritizedReplay)
    b = rb.sample(batch_size, beta=0.5) if prioritized else rb.sample(batch_size)
    _assert_batch_matches(rb, rec, b, len(rec.entries))
    assert np.all(np.isfinite(b.weights)) and np.all(b.weights > 0) and b.weights.max() == pytest.approx(1.0)
    if prioritized:
        rb.update_priorities(b.idx, rng.random(batch_size) * 4)
    coverage["sampled"] += batch_size


def _check_recent_states(rb, rec, recent, rng, batch_size=48):
    """Every state drawn is an observation the agent acted from among the last `recent` entries.

    (A marker drawn in the window stands for the transition just before it, hence one entry of slack.)
    """
    cap, W = rb.capacity, len(rec.entries)
    states = rb.recent_states(batch_size, recent, rng)
    assert states.dtype == np.uint8 and states.shape == (batch_size, STACK, *rb.frames.shape[1:])
    first = max(W - cap, W - min(recent, cap) - 1, 0)
    allowed = {rec.obs[e][t].tobytes() for e, t in rec.entries[first:]
               if t < len(rec.rewards[e])}  # observations acted from, not final next-states
    for s in states:
        assert s.tobytes() in allowed, (
            f"after {W} writes (pos {rb.pos}, ring full: {W > cap}): recent_states returned a stack "
            f"of frames {_serials(s)} (serial numbers, '-' a zero frame), never an observation in "
            f"the last {recent} entries")
    return batch_size


def _assert_covered(coverage, rb, rec):
    assert len(rec.entries) > 10 * rb.capacity  # the write pointer wrapped many times
    for key, count in coverage.items():
        assert count > 0, f"never exercised: {key} ({coverage})"


# ========================================================================================== the tests


@pytest.mark.parametrize("prioritized", [True, False])
def test_small_frames_every_sampleable_position_matches_what_the_agent_saw(prioritized):
    """(6, 7) uint8 frames, capacity 61: the whole ring is checked after every env step."""
    coverage = _coverage()
    for rb, rec, rng in _simulate((6, 7), 61, episodes=80, seed=5, prioritized=prioritized):
        _check_ring(rb, rec, coverage)
        if rb.tree.total > 0 and len(rec.entries) % 4 == 0:
            _sample_and_learn(rb, rec, rng, coverage)
    _assert_covered(coverage, rb, rec)
    assert coverage["after 3 wraps"] > 1000


def test_full_size_atari_frames_match_what_the_agent_saw():
    """(84, 84) uint8 frames, capacity 100: the ring checked every 7th step and at every episode end."""
    coverage = _coverage()
    for rb, rec, rng in _simulate((84, 84), 100, episodes=40, seed=9, repeats=2):
        ended = rec.entries[-1][1] == len(rec.rewards[rec.entries[-1][0]])
        if ended or len(rec.entries) % 7 == 0:
            _check_ring(rb, rec, coverage)
        if rb.tree.total > 0 and len(rec.entries) % 4 == 0:
            _sample_and_learn(rb, rec, rng, coverage)
            _check_recent_states(rb, rec, 32, rng, batch_size=16)  # a window clear of the ring's edge
    assert rb.frames.dtype == np.uint8 and rb.frames.shape == (100, 84, 84)
    _assert_covered(coverage, rb, rec)


@pytest.mark.parametrize("recent", [5, 30, 61, 1000])
def test_recent_states_are_observations_the_agent_saw(recent):
    """Every state recent_states returns, after every env step, is one the agent acted from lately.

    recent = 61 and 1000 reach the oldest edge of the wrapped ring (capacity 61).
    """
    drawn = 0
    for rb, rec, _ in _simulate((6, 7), 61, episodes=80, seed=13):
        drawn += _check_recent_states(rb, rec, recent, np.random.default_rng(len(rec.entries)))
    assert len(rec.entries) > 10 * rb.capacity and drawn > 50_000


def test_recent_states_marker_at_the_oldest_edge_of_a_wrapped_window():
    """Regression (replay.py `recent_states`, fixed by leaving one more entry out): once the ring has wrapped, the
    window is the newest capacity - (stack - 1) entries, but a marker drawn at its oldest edge is replaced by
    the entry just before it, which is one of the stack - 1 entries whose stack now reads the newest frames.
    capacity 8, stack 2, n 1. Episode A: frames 1, 2, 3 at pos 0..2, marker (frame 4) at pos 3. Episode B:
    frames 10..15 at pos 4..7, 0, 1; pos = 2. The window is pos 1 back to pos 3; pos 3 is A's marker -> pos 2
    (frame 3, h 2) -> stack [pos 1, pos 2] = [15, 3], never an observation (the agent acted from [2, 3] there,
    no longer rebuildable). The window's sound states are B's [0, 10] and [f - 1, f]."""
    rb = PrioritizedReplay(8, (1,), np.uint8, stack=2, multi_step=1, gamma=0.5, seed=0)
    for h, f in enumerate([1, 2, 3]):
        rb.add(np.array([f], np.uint8), 0, 0.0, h)
    rb.end_episode(np.array([4], np.uint8), terminated=True)
    for h in range(6):
        rb.add(np.array([10 + h], np.uint8), 0, 0.0, h)
    assert rb.pos == 2 and rb.tree.get(2) == 0.0  # the tree already knows pos 2's stack is broken
    states = rb.recent_states(400, recent=8, rng=np.random.default_rng(0))[..., 0]
    seen = {(0, 10)} | {(f - 1, f) for f in range(11, 16)}
    assert {tuple(s) for s in states.tolist()} <= seen
