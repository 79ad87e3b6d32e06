"""Exercise 9's checks (`exercises/ex09_truncation_hunt.py`, solved in `solutions/`), the truncation hunt (a
time limit is not a terminal state; Sec. 5.1's episode caps): the measurement (exact values) and the fix (TD
targets), each with its catalogue of known mistakes, the fix with its HUNT_HINTS."""

from __future__ import annotations

import numpy as np

from .engine import HUNT_HINTS, _catalogued, _name, compare, register_mistakes

# --- section 1, the measurement: the exact values of a Markov chain ---------------------------------------

def _chain_cases(rng: np.random.Generator):
    n = int(rng.integers(2, 9))
    P = rng.random((n, n)) * (rng.random((n, n)) < 0.6)
    P[np.arange(n), rng.integers(0, n, n)] += 0.1                # every row has somewhere to go
    P /= P.sum(1, keepdims=True)
    terminal = rng.random(n) < 0.3
    return {"P": P, "rewards": rng.normal(0, 1, n), "terminal": terminal, "gamma": float(rng.choice([0.5, 0.9, 0.99]))}


def _exact_values(P, rewards, terminal, gamma):
    P, rewards, terminal = np.asarray(P, float), np.asarray(rewards, float), np.asarray(terminal, bool)
    live = np.where(terminal[:, None], 0.0, P)
    return np.linalg.solve(np.eye(len(rewards)) - gamma * live, np.where(terminal, 0.0, rewards))


@_catalogued
def check_exact_values(exact_values, cases: int = 50, seed=None) -> None:
    """`exact_values(P, rewards, terminal, gamma)` -> V with V(s) = r(s) + gamma sum_s' P(s, s') V(s') and V = 0 at
    terminal states (the episode is over there): the measuring device of the truncation hunt."""
    P = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]])
    edge = [{"P": P, "rewards": np.array([1.0, 1.0, 1.0]), "terminal": np.array([False, False, True]), "gamma": 0.9},
            {"P": np.array([[1.0]]), "rewards": np.array([1.0]), "terminal": np.array([False]), "gamma": 0.5}]
    compare(exact_values, _exact_values, _chain_cases, edge_cases=edge, draws=cases, name="exact_values",
            label=f"exact values ({_name(exact_values)})", seed=seed, rel_tol=1e-6, abs_tol=1e-8)


def _sweeps(P, rewards, terminal, gamma, sweeps=10):
    live, r = np.where(np.asarray(terminal)[:, None], 0.0, P), np.where(terminal, 0.0, rewards)
    v = np.zeros(len(rewards))
    for _ in range(sweeps):
        v = r + gamma * live @ v
    return v


register_mistakes(check_exact_values, "exact_values", {
    "a terminal state has value 0, the episode is over there: zero its row of P and its reward":
        lambda P, rewards, terminal, gamma: np.linalg.solve(np.eye(len(rewards)) - gamma * np.asarray(P), rewards),
    "P[s, s'] is the probability of going from s to s': V = r + gamma P V uses P itself, not P.T":
        lambda P, rewards, terminal, gamma: _exact_values(np.asarray(P).T, rewards, terminal, gamma),
    "V = r + gamma P V means (I - gamma P) V = r: the sign is minus":
        lambda P, rewards, terminal, gamma: _exact_values(P, rewards, terminal, -gamma),
    "10 Bellman sweeps give the 10-step value: solve the linear system, or iterate until it converges":
        _sweeps,
    "only the future is discounted: r + gamma P V, not gamma (r + P V)":
        lambda P, rewards, terminal, gamma: _exact_values(P, gamma * np.asarray(rewards, float), terminal, gamma),
    "V(s) starts with the reward of the step taken from s: r + gamma P V, not gamma P V alone":
        lambda P, rewards, terminal, gamma: _exact_values(P, rewards, terminal, gamma)
        - np.where(terminal, 0.0, rewards),
})


# --- section 3, the fix: TD targets that bootstrap through a truncation -----------------------------------

def _td_cases(rng: np.random.Generator):
    n, batch = int(rng.integers(3, 10)), int(rng.integers(1, 65))
    next_states = rng.integers(0, n, batch)
    ended = rng.random(batch) < 0.4
    terminated = ended & (rng.random(batch) < 0.5)
    truncated = ended & ~terminated
    final_states = np.where(ended, rng.integers(0, n, batch), next_states)  # the real last state of an episode
    next_states = np.where(ended, 0, next_states)                          # after an auto-reset: the start state
    return {"rewards": rng.normal(0, 1, batch), "next_states": next_states, "final_states": final_states,
            "terminated": terminated, "truncated": truncated, "values": rng.normal(5, 2, n),
            "gamma": float(rng.choice([0.9, 0.99]))}


def _td_reference(rewards, next_states, final_states, terminated, truncated, values, gamma):
    return np.asarray(rewards, float) + gamma * np.asarray(values)[final_states] * (1.0 - np.asarray(terminated, float))


@_catalogued
def check_td_targets(td_targets, cases: int = 50, seed=None) -> None:
    """`td_targets(rewards, next_states, final_states, terminated, truncated, values, gamma)` -> the one-step TD
    targets: bootstrap from the real last state of the transition (final_states, which differs from
    next_states after an auto-reset), everywhere except where the episode terminated."""
    compare(td_targets, _td_reference, _td_cases, draws=cases, name="td_targets",
            label=f"TD targets ({_name(td_targets)})", seed=seed, rel_tol=1e-9, abs_tol=1e-9)


def _targets_with(*, stop=("terminated", "truncated"), source="final_states", mask_reward=False, discount_reward=False):
    def wrong(rewards, next_states, final_states, terminated, truncated, values, gamma):
        flags = {"terminated": np.asarray(terminated, bool), "truncated": np.asarray(truncated, bool)}
        ended = np.zeros(len(rewards), bool)
        for name in stop:
            ended |= flags[name]
        states = final_states if source == "final_states" else next_states
        keep = 1.0 - ended
        future = gamma * np.asarray(values)[states] * keep
        reward = np.asarray(rewards, float) * (keep if mask_reward else 1.0)
        return gamma * reward + future if discount_reward else reward + future
    return wrong


register_mistakes(check_td_targets, "td_targets", {
    "not fixed: a time limit is not a terminal state, so a truncated step still has a future; stop bootstrapping "
    "only where terminated": _targets_with(source="next_states"),
    "partial fix: you bootstrap at truncation, but from next_states, which after the auto-reset is the next "
    "episode's first state; bootstrap from final_states": _targets_with(stop=("terminated",), source="next_states"),
    "over-fixed: a terminated step has no future, keep the (1 - terminated) mask": _targets_with(stop=()),
    "the flags are swapped: termination ends the return, truncation does not; mask with terminated":
        _targets_with(stop=("truncated",)),
    "the reward of the last step still counts: mask only the bootstrap term, not r":
        _targets_with(stop=("terminated",), mask_reward=True),
    "the reward of this step is not discounted: r + gamma V(s'), not gamma (r + V(s'))":
        _targets_with(stop=("terminated",), discount_reward=True),
})

HUNT_HINTS["check_td_targets"] = [
    "of the two flags, which one says that the task has no future after this transition? The step cap is a "
    "time limit of the collector, not part of the task",
    "at the last step of an episode the env has reset itself, so next_states holds the next episode's first "
    "state: which field says where the transition really went?",
    "bootstrap from values[final_states], everywhere except where terminated is set",
]
