"""Tests of lsrl_lab.replay against hand-worked values (App. B.1: PER, n-step returns, frame ring).

Every expected number below is worked out on paper in the comment next to it.
"""

import numpy as np
import pytest

from lsrl_lab.replay import PrioritizedReplay, SumTree, UniformReplay, n_step_returns


def _internal_nodes_consistent(tree: SumTree) -> bool:
    """Every internal node equals the sum of its two children."""
    t, leaves = tree.tree, tree._leaves
    nodes = np.arange(1, leaves)
    return bool(np.allclose(t[nodes], t[2 * nodes] + t[2 * nodes + 1]))


# ============================================================================================ SumTree


def test_sumtree_total_and_get():
    tree = SumTree(4)
    tree.update([0, 1, 2, 3], [1.0, 2.0, 3.0, 4.0])
    assert tree.total == 10.0  # 1 + 2 + 3 + 4
    np.testing.assert_array_equal(tree.get([3, 0]), [4.0, 1.0])
    assert _internal_nodes_consistent(tree)


def test_sumtree_find_at_prefix_boundaries():
    # leaves [1, 2, 3, 4]: intervals [0,1) -> 0, [1,3) -> 1, [3,6) -> 2, [6,10) -> 3
    tree = SumTree(4)
    tree.update([0, 1, 2, 3], [1.0, 2.0, 3.0, 4.0])
    values = np.array([0.0, 0.999, 1.0, 2.999, 3.0, 5.999, 6.0, 9.999])
    np.testing.assert_array_equal(tree.find(values), [0, 0, 1, 1, 2, 2, 3, 3])
    # a value equal to the total still lands on the last non-empty leaf, never past it
    np.testing.assert_array_equal(tree.find(np.array([10.0])), [3])


def test_sumtree_find_skips_empty_leaves():
    # leaves [0, 3, 0, 1]: interval [0,3) -> 1, [3,4) -> 3; leaves 0 and 2 have no mass
    tree = SumTree(4)
    tree.update([0, 1, 2, 3], [0.0, 3.0, 0.0, 1.0])
    np.testing.assert_array_equal(tree.find(np.array([0.0, 2.999, 3.0, 3.999, 4.0])), [1, 1, 3, 3, 3])


def test_sumtree_non_power_of_two_capacity():
    # capacity 5 -> 8 leaves, 3 of them padding that must never be returned
    tree = SumTree(5)
    assert tree._leaves == 8
    tree.update(np.arange(5), [1.0, 2.0, 3.0, 4.0, 5.0])
    assert tree.total == 15.0
    # prefix sums 0 | 1 | 3 | 6 | 10 | 15
    values = np.array([0.0, 0.999, 1.0, 2.999, 3.0, 5.999, 6.0, 9.999, 10.0, 14.999, 15.0])
    np.testing.assert_array_equal(tree.find(values), [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4])
    rng = np.random.default_rng(0)
    drawn = np.concatenate([tree.sample(64, rng) for _ in range(200)])
    assert drawn.min() >= 0 and drawn.max() <= 4
    with pytest.raises(IndexError):
        tree.update([5], 1.0)  # a padding leaf is not a valid index
    with pytest.raises(IndexError):
        tree.update([-1], 1.0)


def test_sumtree_capacity_one():
    tree = SumTree(1)
    tree.update([0], 2.5)
    assert tree.total == 2.5
    np.testing.assert_array_equal(tree.sample(8, np.random.default_rng(0)), np.zeros(8))


def test_sumtree_duplicate_indices_last_wins_small_path():
    # <= 4 indices take the scalar path: leaf 2 gets 5 then 7 -> 7; total 1 + 7 = 8
    tree = SumTree(4)
    tree.update([0], 1.0)
    tree.update([2, 2], [5.0, 7.0])
    assert tree.get(2) == 7.0
    assert tree.total == 8.0
    assert _internal_nodes_consistent(tree)


def test_sumtree_duplicate_indices_last_wins_batched_path():
    # 6 indices take the vectorised path: leaf 0 gets 1 then 4, leaf 2 gets 1 then 9
    # -> leaves [4, 1, 9, 1, 0, 0, 0, 0]; total 15
    tree = SumTree(8)
    tree.update([0, 1, 2, 3, 2, 0], [1.0, 1.0, 1.0, 1.0, 9.0, 4.0])
    np.testing.assert_array_equal(tree.get(np.arange(8)), [4, 1, 9, 1, 0, 0, 0, 0])
    assert tree.total == 15.0
    assert _internal_nodes_consistent(tree)


def test_sumtree_random_updates_keep_sums_right():
    rng = np.random.default_rng(3)
    tree = SumTree(37)
    shadow = np.zeros(37)
    for _ in range(300):
        k = int(rng.integers(1, 12))
        idx = rng.integers(0, 37, size=k)
        p = rng.random(k)
        tree.update(idx, p)
        for i, v in zip(idx, p):  # last wins, as a loop would do it
            shadow[i] = v
        assert tree.total == pytest.approx(shadow.sum(), rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(tree.get(np.arange(37)), shadow)
    assert _internal_nodes_consistent(tree)


def test_sumtree_rejects_bad_priorities():
    tree = SumTree(4)
    with pytest.raises(ValueError):
        tree.update([0], -1.0)
    with pytest.raises(ValueError):
        tree.update([0], np.nan)
    with pytest.raises(ValueError):
        SumTree(0)


def test_sumtree_stratified_sampling_proportions_one_batch():
    # leaves [1, 0, 3, 4, 2] (total 10): 10000 strata of width 1e-3 each -> counts exactly
    # [1000, 0, 3000, 4000, 2000] up to one stratum per boundary.
    tree = SumTree(5)
    tree.update(np.arange(5), [1.0, 0.0, 3.0, 4.0, 2.0])
    counts = np.bincount(tree.sample(10_000, np.random.default_rng(1)), minlength=5)
    np.testing.assert_allclose(counts, [1000, 0, 3000, 4000, 2000], atol=2)


def test_sumtree_sampling_proportions_many_small_batches():
    # P = p / sum p = [0.1, 0.0, 0.3, 0.4, 0.2]; 2000 batches of 32 = 64000 draws.
    # Any descent bug (wrong child, stale parent) moves a frequency by far more than 0.01.
    tree = SumTree(5)
    tree.update(np.arange(5), [1.0, 0.0, 3.0, 4.0, 2.0])
    rng = np.random.default_rng(7)
    drawn = np.concatenate([tree.sample(32, rng) for _ in range(2000)])
    freq = np.bincount(drawn, minlength=5) / len(drawn)
    np.testing.assert_allclose(freq, [0.1, 0.0, 0.3, 0.4, 0.2], atol=0.01)
    assert freq[1] == 0.0  # a zero-priority leaf is never drawn


def test_sumtree_proportions_follow_updates():
    # after raising leaf 0 from 1 to 6: leaves [6, 0, 3, 4, 2], total 15 -> P = [.4, 0, .2, .2667, .1333]
    tree = SumTree(5)
    tree.update(np.arange(5), [1.0, 0.0, 3.0, 4.0, 2.0])
    tree.update([0], 6.0)
    counts = np.bincount(tree.sample(15_000, np.random.default_rng(2)), minlength=5)
    np.testing.assert_allclose(counts, [6000, 0, 3000, 4000, 2000], atol=2)


def test_sumtree_nearly_empty_buffer():
    tree = SumTree(8)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError):
        tree.sample(4, rng)  # all zero
    tree.update([5], 0.7)  # the only leaf with mass
    np.testing.assert_array_equal(tree.sample(64, rng), np.full(64, 5))
    tree.update([5], 0.0)
    assert tree.total == 0.0
    with pytest.raises(ValueError):
        tree.sample(4, rng)


def test_sumtree_tiny_priority_next_to_huge():
    # float round-off must not land on the empty leaf beside a tiny one
    tree = SumTree(4)
    tree.update([0, 1], [1e12, 1e-6])
    drawn = tree.sample(1000, np.random.default_rng(0))
    assert set(np.unique(drawn).tolist()) <= {0, 1}


# ====================================================================================== n-step returns


def test_n_step_returns_hand_cases():
    gamma = 0.5
    rewards = np.array([[1.0, 2.0, 3.0]] * 5)
    ended = np.array([
        [False, False, False],  # G = 1 + .5*2 + .25*3 = 2.75, m = 3
        [False, True, False],   # ends after reward 1: G = 1 + .5*2 = 2, m = 2
        [True, False, False],   # ends after reward 0: G = 1, m = 1
        [True, True, True],     # later flags do not matter once ended: G = 1, m = 1
        [False, False, True],   # ends after the last reward: G = 2.75, m = 3
    ])
    G, m = n_step_returns(rewards, ended, gamma)
    np.testing.assert_allclose(G, [2.75, 2.0, 1.0, 1.0, 2.75])
    np.testing.assert_array_equal(m, [3, 2, 1, 1, 3])


def test_n_step_returns_negative_and_n1():
    # n = 1: G = r, m = 1 whatever the flag
    G, m = n_step_returns(np.array([[-4.0], [7.0]]), np.array([[True], [False]]), 0.99)
    np.testing.assert_allclose(G, [-4.0, 7.0])
    np.testing.assert_array_equal(m, [1, 1])
    # gamma 0.9, rewards [-1, 10, 10, 10], ends after reward 2: G = -1 + 9 + 8.1 = 16.1, m = 3
    G, m = n_step_returns(np.array([[-1.0, 10.0, 10.0, 10.0]]), np.array([[False, False, True, False]]), 0.9)
    assert G[0] == pytest.approx(16.1)
    assert m[0] == 3


# ================================================================== PrioritizedReplay: a hand-built ring


def _hand_ring():
    """capacity 20, frames (1,), stack 4, n 3, gamma 0.5.

    pos 0: A h0 frame 10 a0 r1  | pos 1: A h1 frame 11 a1 r2 | pos 2: marker frame 12, terminated
    pos 3..7: B h0..h4 frames 20..24, actions 2..6, rewards 1, 2, 4, 8, 16 | pos 8: marker frame 25, truncated
    """
    rb = PrioritizedReplay(20, (1,), np.float32, stack=4, multi_step=3, gamma=0.5, seed=0)
    rb.add([10.0], 0, 1.0, 0)
    rb.add([11.0], 1, 2.0, 1)
    rb.end_episode([12.0], terminated=True)
    for h, r in enumerate([1.0, 2.0, 4.0, 8.0, 16.0]):
        rb.add([20.0 + h], 2 + h, r, h)
    rb.end_episode([25.0], terminated=False)
    return rb


def test_ring_layout_and_markers():
    rb = _hand_ring()
    assert len(rb) == 9
    np.testing.assert_array_equal(np.flatnonzero(rb.is_marker[:9]), [2, 8])
    np.testing.assert_array_equal(rb.timestep[:9], [0, 1, 2, 0, 1, 2, 3, 4, 5])  # marker h = last h + 1
    assert rb.terminal[2] and not rb.terminal[8]
    # every transition is sampleable (at max priority 1), markers never
    np.testing.assert_array_equal(rb.tree.get(np.arange(9)), [1, 1, 0, 1, 1, 1, 1, 1, 0])


def test_ring_get_returns_discounts_and_frames():
    rb = _hand_ring()
    b = rb.get(np.array([0, 1, 3, 5, 6, 7]))
    # pos 0: rewards 1, 2 then the marker: G = 1 + .5*2 = 2, m = 2, terminal -> discount 0
    # pos 1: G = 2, m = 1, terminal -> 0
    # pos 3: 1 + .5*2 + .25*4 = 3, m = 3, next = pos 6 (not a marker) -> .5^3 = .125
    # pos 5: 4 + .5*8 + .25*16 = 12, m = 3, next = marker pos 8, truncated -> .125
    # pos 6: 8 + .5*16 = 16, m = 2, truncated -> .25
    # pos 7: 16, m = 1, truncated -> .5
    np.testing.assert_allclose(b.returns, [2, 2, 3, 12, 16, 16])
    np.testing.assert_allclose(b.discount, [0, 0, 0.125, 0.125, 0.25, 0.5])
    np.testing.assert_array_equal(b.action, [0, 1, 2, 4, 5, 6])
    # stacked obs, oldest first, zeros before the episode's first frame
    np.testing.assert_array_equal(b.obs[..., 0], [
        [0, 0, 0, 10],
        [0, 0, 10, 11],
        [0, 0, 0, 20],     # not A's frames 11, 12 before it: B starts here
        [0, 20, 21, 22],
        [20, 21, 22, 23],
        [21, 22, 23, 24],
    ])
    np.testing.assert_array_equal(b.next_obs[..., 0], [
        [0, 10, 11, 12],   # A's final state (the marker, h = 2)
        [0, 10, 11, 12],
        [20, 21, 22, 23],  # x_{3} of B (pos 6)
        [22, 23, 24, 25],  # B's final state (marker pos 8, h = 5)
        [22, 23, 24, 25],
        [22, 23, 24, 25],
    ])
    np.testing.assert_array_equal(b.weights, np.ones(6))


def test_ring_markers_never_sampled():
    rb = _hand_ring()
    for _ in range(200):
        b = rb.sample(16)
        assert not rb.is_marker[b.idx].any()
        assert set(b.idx.tolist()) <= {0, 1, 3, 4, 5, 6, 7}


def test_sampleable_only_once_n_successors_or_end_exist():
    rb = PrioritizedReplay(20, (1,), np.float32, stack=4, multi_step=3, gamma=0.5, seed=0)
    rb.add([10.0], 0, 1.0, 0)
    rb.add([11.0], 1, 2.0, 1)
    assert rb.tree.total == 0.0  # pos 0 has 1 successor of 3
    with pytest.raises(ValueError):
        rb.sample(4)
    rb.end_episode([12.0], terminated=True)
    np.testing.assert_array_equal(rb.tree.get([0, 1, 2]), [1, 1, 0])  # the episode end completes both
    for h in range(3):
        rb.add([20.0 + h], 0, 1.0, h)  # pos 3, 4, 5
    assert rb.tree.get(3) == 0.0       # pos 3 has 2 successors: not yet
    rb.add([23.0], 0, 1.0, 3)          # pos 6: pos 3 now has its 3 successors
    np.testing.assert_array_equal(rb.tree.get([3, 4, 5, 6]), [1, 0, 0, 0])
    rb.add([24.0], 0, 1.0, 4)          # pos 7
    np.testing.assert_array_equal(rb.tree.get([3, 4, 5, 6, 7]), [1, 1, 0, 0, 0])


def test_wraparound_overwrite_hand_case():
    """capacity 6, stack 2, n 2, gamma 0.5.

    Episode A: pos 0..3 frames a0..a3 = 0..3, rewards 1..4, marker pos 4 frame 4 (terminated).
    Episode B: b0 = 10 at pos 5; b1 = 11 overwrites pos 0 (zeroes 0, 1); b2 = 12 overwrites pos 1
    (zeroes 1, 2); b3 = 13 overwrites pos 2 (zeroes 2, 3).
    """
    rb = PrioritizedReplay(6, (1,), np.float32, stack=2, multi_step=2, gamma=0.5, seed=0)
    for h in range(4):
        rb.add([float(h)], h, float(h + 1), h)
    rb.end_episode([4.0], terminated=True)
    np.testing.assert_array_equal(rb.tree.get(np.arange(6)), [1, 1, 1, 1, 0, 0])
    rb.add([10.0], 0, 1.0, 0)    # pos 5, ring now full
    rb.add([11.0], 1, 2.0, 1)    # pos 0: a0 gone; a1 (pos 1) stacked on a0 -> both out of the tree
    np.testing.assert_array_equal(rb.tree.get(np.arange(6)), [0, 0, 1, 1, 0, 0])
    rb.add([12.0], 2, 4.0, 2)    # pos 1: a2 (pos 2) stacked on a1 -> out; b0 (pos 5) has 2 successors
    np.testing.assert_array_equal(rb.tree.get(np.arange(6)), [0, 0, 0, 1, 0, 1])
    # a3 at pos 3: stack [a2, a3], 1 reward then the terminal marker: G = 4, discount 0, next [a3, a4]
    b = rb.get(np.array([3, 5]))
    np.testing.assert_allclose(b.returns, [4.0, 1.0 + 0.5 * 2.0])  # b0: r 1 + .5 * r 2 = 2
    np.testing.assert_allclose(b.discount, [0.0, 0.25])             # b0: not ended, .5^2
    np.testing.assert_array_equal(b.obs[..., 0], [[2, 3], [0, 10]])
    np.testing.assert_array_equal(b.next_obs[..., 0], [[3, 4], [11, 12]])  # b0 -> b2 at pos 1 reads pos 0, 1
    rb.add([13.0], 3, 8.0, 3)    # pos 2: a3 (pos 3) loses a2 -> out; b1 (pos 0) complete
    np.testing.assert_array_equal(rb.tree.get(np.arange(6)), [1, 0, 0, 0, 0, 1])
    b = rb.get(np.array([0]))
    np.testing.assert_array_equal(b.obs[0, :, 0], [10, 11])   # stack wraps from pos 0 back to pos 5
    assert b.returns[0] == pytest.approx(2.0 + 0.5 * 4.0)   # 4
    np.testing.assert_array_equal(b.next_obs[0, :, 0], [12, 13])
    for _ in range(50):
        assert set(rb.sample(8).idx.tolist()) <= {0, 5}   # stale entries are never drawn


def _reference_transition(log, g, stack, n, gamma):
    """An independent model of one stored transition, from the linear (never overwritten) history."""
    def stack_at(j):
        out = np.zeros(stack)
        for back in range(stack):
            if log[j]["h"] - back >= 0:
                out[stack - 1 - back] = log[j - back]["frame"]
        return out

    G, m = 0.0, 0
    while m < n:
        G += gamma ** m * log[g + m]["reward"]
        m += 1
        if log[g + m]["marker"]:
            break
    nxt = g + m
    discount = 0.0 if (log[nxt]["marker"] and log[nxt]["terminal"]) else gamma ** m
    return stack_at(g), log[g]["action"], G, discount, stack_at(nxt)


def test_wraparound_every_sampleable_entry_matches_the_history():
    """Stream random episodes through a small ring; every entry the tree can draw must be the true one."""
    capacity, stack, n, gamma = 13, 3, 2, 0.5
    rb = PrioritizedReplay(capacity, (1,), np.float32, stack=stack, multi_step=n, gamma=gamma, seed=0)
    rng = np.random.default_rng(11)
    log = []  # global entry g lives at ring position g % capacity
    frame = 0.0
    checked = 0
    for _ in range(60):
        length = int(rng.integers(1, 7))
        for h in range(length):
            frame += 1
            r = float(rng.integers(-3, 4))
            rb.add([frame], h, r, h)
            log.append(dict(frame=frame, action=h, reward=r, h=h, marker=False, terminal=False))
            checked += _check_ring(rb, log, capacity, stack, n, gamma)
        frame += 1
        term = bool(rng.integers(0, 2))
        rb.end_episode([frame], terminated=term)
        log.append(dict(frame=frame, action=0, reward=0.0, h=length, marker=True, terminal=term))
        checked += _check_ring(rb, log, capacity, stack, n, gamma)
    assert len(log) > 10 * capacity  # the ring wrapped many times
    assert checked > 1000            # and many live entries were compared


def _check_ring(rb, log, capacity, stack, n, gamma):
    live = np.flatnonzero(rb.tree.get(np.arange(capacity)) > 0)
    first = max(0, len(log) - capacity)  # oldest global entry still in the ring
    for pos in live:
        g = max(gg for gg in range(first, len(log)) if gg % capacity == pos)
        assert not log[g]["marker"]
        assert g + n < len(log) or any(log[j]["marker"] for j in range(g + 1, len(log)))
        obs, action, G, discount, next_obs = _reference_transition(log, g, stack, n, gamma)
        b = rb.get(np.array([pos]))
        np.testing.assert_array_equal(b.obs[0, :, 0], obs)
        assert b.action[0] == action
        assert b.returns[0] == pytest.approx(G)
        assert b.discount[0] == pytest.approx(discount)
        np.testing.assert_array_equal(b.next_obs[0, :, 0], next_obs)
    return len(live)


# ============================================================ priorities, IS weights, uniform, recent


def _four_step_replay(kind=PrioritizedReplay):
    rb = kind(20, (1,), np.float32, stack=2, multi_step=1, gamma=0.9, seed=0)
    for h in range(4):
        rb.add([float(h)], h, 0.0, h)
    rb.end_episode([4.0], terminated=True)
    return rb


def test_priorities_and_importance_weights():
    rb = _four_step_replay()
    # omega = .5: p = sqrt(|delta|) = [1, 2, 3, 4] (+1e-8 inside the root), total 10
    rb.update_priorities([0, 1, 2, 3], [1.0, 4.0, 9.0, 16.0])
    np.testing.assert_allclose(rb.tree.get([0, 1, 2, 3]), [1, 2, 3, 4], rtol=1e-6)
    assert rb.max_priority == pytest.approx(4.0)
    # 10 strata of width 1 over prefix sums 0|1|3|6|10: one draw of 0, two of 1, three of 2, four of 3
    b = rb.sample(10, beta=1.0)
    np.testing.assert_array_equal(np.sort(b.idx), [0, 1, 1, 2, 2, 2, 3, 3, 3, 3])
    # w_i = (N P_i)^-beta / max_j w_j = (p_min / p_i)^beta = 1 / p_i for beta = 1 (p_min = 1 is in the batch)
    np.testing.assert_allclose(b.weights, 1.0 / (b.idx + 1.0), rtol=1e-5)
    b = rb.sample(10, beta=0.5)
    np.testing.assert_allclose(b.weights, (1.0 / (b.idx + 1.0)) ** 0.5, rtol=1e-5)


def test_new_transitions_enter_at_max_priority():
    rb = _four_step_replay()
    rb.update_priorities([0, 1], [16.0, 0.25])  # p = 4 and 0.5 -> max_priority 4
    rb.add([10.0], 0, 0.0, 0)   # pos 5
    rb.add([11.0], 0, 0.0, 1)   # pos 6: pos 5 complete (n = 1) -> enters at 4
    assert rb.tree.get(5) == pytest.approx(4.0)
    rb.update_priorities([0], [0.0])  # lowering priorities never lowers the max
    assert rb.max_priority == pytest.approx(4.0)


def test_uniform_replay_draws_only_complete_transitions():
    rb = _four_step_replay(UniformReplay)
    rb.add([10.0], 0, 0.0, 0)  # pos 5: pending, not drawable yet
    seen = set()
    for _ in range(100):
        b = rb.sample(8)
        np.testing.assert_array_equal(b.weights, np.ones(8))
        seen |= set(b.idx.tolist())
    assert seen == {0, 1, 2, 3}


def test_recent_states_replaces_markers_by_the_transition_before():
    rb = PrioritizedReplay(20, (1,), np.float32, stack=4, multi_step=3, gamma=0.5, seed=0)
    rb.add([10.0], 0, 1.0, 0)
    rb.add([11.0], 1, 2.0, 1)
    rb.end_episode([12.0], terminated=True)
    # window 3 = pos {2 (marker -> 1), 1, 0}: only the stacks of pos 0 and 1 can appear
    states = rb.recent_states(300, recent=3, rng=np.random.default_rng(0))[..., 0]
    rows = {tuple(r) for r in states.tolist()}
    assert rows == {(0, 0, 0, 10), (0, 0, 10, 11)}
    # pos 1 is drawn for 2 of 3 window slots
    frac = np.mean(states[:, -1] == 11)
    assert 0.55 < frac < 0.78


def test_replay_capacity_too_small():
    with pytest.raises(ValueError):
        PrioritizedReplay(7, (1,), stack=4, multi_step=3)  # needs > 4 + 3


def test_recent_states_never_returns_a_stack_broken_by_the_wrap():
    """Once the ring is full, the oldest stack-1 entries would rebuild their stacks from positions that
    now hold the newest frames (the tree already zeroes them); recent_states must not draw them even
    when `recent` reaches that far back.

    capacity 8, stack 2, one long episode with frames 1..20: the ring holds frames 13..20, the oldest
    (13, at pos 4) would stack on pos 3 = frame 20 -> [20, 13], which was never an observation.
    Every real observation here is [f - 1, f].
    """
    rb = PrioritizedReplay(8, (1,), np.float32, stack=2, multi_step=1, gamma=0.5, seed=0)
    for f in range(1, 21):
        rb.add([float(f)], 0, 0.0, f - 1)
    assert rb.tree.get(4) == 0.0  # the tree knows pos 4's stack is broken
    states = rb.recent_states(400, recent=8, rng=np.random.default_rng(0))[..., 0]
    assert np.all(states[:, 1] - states[:, 0] == 1), sorted({tuple(s) for s in states.tolist()})
