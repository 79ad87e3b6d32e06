"""Wrong answers that are in no catalogue of lsrl_lab/checks/, several per check: each fails with the check's own
message (an AssertionError that says what differs, never a crash of the checker) and is told no known mistake,
since it is none of them. Some mix two catalogued mistakes, some break the expected type or shape, some crash;
the first is the answer that once crashed `checks.compare` (issue 26: ex06 with u = (l + 1).clamp(max=N - 1),
now catalogued, so it is tested in tests/test_mistakes.py and here only for its message's values)."""

import math

import numpy as np
import pytest
import torch

from lsrl_lab import checks
from lsrl_lab.agents.rainbow import project_distribution
from lsrl_lab.agents.sac import tanh_gaussian_log_prob
from lsrl_lab.checks.ex03_visitation import _signs
from lsrl_lab.checks.ex09_truncation_hunt import _sweeps
from lsrl_lab.checks.ex10_frame_stack_hunt import _reference_leaks
from lsrl_lab.criteria.functional import gaussian_kl, min_eigenvalue
from lsrl_lab.metrics import rsi


def _projection(next_probs, returns, discounts, support, *, dz_atoms=False, normalise=False, transpose=False):
    atoms = support.numel()
    v_min, v_max = float(support[0]), float(support[-1])
    dz = (v_max - v_min) / (atoms if dz_atoms else atoms - 1)
    tz = (returns[:, None] + discounts[:, None] * support[None, :]).clamp(v_min, v_max)
    b = ((tz - v_min) / dz).clamp(0, atoms - 1)
    lower, upper = b.floor().long(), b.ceil().long()
    m = torch.zeros_like(next_probs)
    m.scatter_add_(1, lower, next_probs * (upper - b))          # no l == u term: mass lost on exact landings
    m.scatter_add_(1, upper, next_probs * (b - lower))
    if normalise:                                               # ... hidden by renormalising each row
        m = m / m.sum(-1, keepdim=True).clamp_min(1e-12)
    return m.T if transpose else m


def _info_switch(*, every_visit=False, det=False, forget=False, ignore_lam=False, returns_ratio=False):
    class InfoSwitch:
        def __init__(self, dim, lam=1.0):
            self.dim, self.lam = dim, 1.0 if ignore_lam else lam
            self.matrices, self.value, self.reference, self.seen_at, self.switches = {}, {}, {}, {}, 0

        def stat(self, m):
            return float(np.linalg.det(m)) if det else min_eigenvalue(m)

        def observe(self, h, psi):
            if h not in self.matrices:
                self.matrices[h] = self.lam * np.eye(self.dim)
                self.value[h] = self.reference[h] = self.stat(self.matrices[h])
            elif every_visit or self.seen_at[h] < self.switches:   # every_visit: the value after the last visit
                self.reference[h] = self.value[h]
            self.seen_at[h] = self.switches
            self.matrices[h] += np.outer(psi, psi)
            self.value[h] = self.stat(self.matrices[h])
            ratio = self.value[h] / self.reference[h]
            return ratio if returns_ratio else ratio >= 2

        def on_switch(self):
            self.switches += 1
            if forget:                      # forgets what was learnt: Lambda_h back to lam I at every switch
                self.matrices.clear()
    return InfoSwitch


def _counter(*, fires=lambda n: n > 0 and n & (n - 1) == 0, returns_count=False):
    class Counter:
        def __init__(self, A):
            self.A, self.counts = A, {}

        def visit(self, obs, action):
            key = (_signs(self.A, obs).tobytes(), int(action))
            self.counts[key] = self.counts.get(key, 0) + 1
            return self.counts[key] if returns_count else fires(self.counts[key])
    return Counter


def _deploy_first_layer(deployed, online):
    deployed[0].load_state_dict(online[0].state_dict())
    return deployed


def _deploy_returns_nothing(deployed, online):
    deployed.load_state_dict(online.state_dict())


def _deploy_noisy(deployed, online):
    with torch.no_grad():
        for d, o in zip(deployed.state_dict().values(), online.state_dict().values()):
            d.copy_(o + 1e-3)
    return deployed


def _deploy_assign(deployed, online):
    deployed.load_state_dict(online.state_dict(), assign=True)   # shares online's tensors
    return deployed


def _snapshot(net):
    return {k: t.clone() for k, t in net.state_dict().items()}


def _stacks(frames, episode_starts, k, *, late_by=1, window=None, squeeze=False):
    frames = np.asarray(frames)
    out = np.zeros((len(frames), window or k, *frames.shape[1:]), frames.dtype)
    begin = 0
    for t in range(len(frames)):
        if t >= late_by and episode_starts[t - late_by]:
            begin = t
        for i, j in enumerate(range(t - (window or k) + 1, t + 1)):
            if j >= begin:
                out[t, i] = frames[j]
    return out[..., 0] if squeeze and out.shape[-1] == 1 else out


def _two_mistakes_rsi(reward, cost, ref_reward, ref_cost, sigma=0.2):
    return math.log(ref_cost / cost)                           # no indicator and no max(., 1)


WRONG = {  # check -> [(what the answer gets wrong, {parameter: answer}, more keyword arguments)]
    checks.check_fix: [
        ("skips the first switch", {"should_switch": lambda k, n: k % n == 0 and k > n}, {}),
        ("modulo n + 1", {"should_switch": lambda k, n: k % (n + 1) == 0}, {}),
        ("returns a 0-d array", {"should_switch": lambda k, n: np.array(k % n == 0)}, {}),
        ("returns a string", {"should_switch": lambda k, n: "yes" if k % n == 0 else "no"}, {}),
    ],
    checks.check_feature_similarity: [
        ("returns one similarity per row", {"batch_similarity": lambda a, b: torch.nn.functional.cosine_similarity(
            a, b, dim=-1)}, {"cases": 3}),
        ("a distance, 1 - sim", {"batch_similarity": lambda a, b: float(1 - torch.nn.functional.cosine_similarity(
            a, b, dim=-1).mean())}, {"cases": 3}),
        ("the median of the cosines", {"batch_similarity": lambda a, b: float(torch.nn.functional.cosine_similarity(
            a, b, dim=-1).median())}, {"cases": 3}),
        ("returns None", {"batch_similarity": lambda a, b: None}, {"cases": 3}),
    ],
    checks.check_feature_criterion: [
        ("hard-codes sigma_f = 0.97", {"feature_switch": lambda sim, sigma_f: sim <= 0.97}, {}),
        ("rounds sim to 2 decimals", {"feature_switch": lambda sim, sigma_f: round(sim, 2) <= sigma_f}, {}),
        ("a margin below sigma_f", {"feature_switch": lambda sim, sigma_f: sim <= sigma_f - 1e-9}, {}),
        ("returns a string", {"feature_switch": lambda sim, sigma_f: str(sim <= sigma_f)}, {}),
    ],
    checks.check_rsi: [
        ("neither the indicator nor the max(., 1)", {"rsi": _two_mistakes_rsi}, {}),
        ("log2", {"rsi": lambda reward, cost, ref_reward, ref_cost, sigma=0.2: math.log2(max(ref_cost / cost, 1))
                  if reward > (1 - np.sign(ref_reward) * sigma) * ref_reward else 0.0}, {}),
        ("ignores sigma", {"rsi": lambda reward, cost, ref_reward, ref_cost, sigma=0.2: math.log(
            max(ref_cost / cost, 1)) if reward > (1 - np.sign(ref_reward) * 0.2) * ref_reward else 0.0}, {}),
        ("returns None when the reward test fails", {"rsi": lambda reward, cost, ref_reward, ref_cost, sigma=0.2:
                                                     math.log(max(ref_cost / cost, 1)) if reward > (
                                                         1 - np.sign(ref_reward) * sigma) * ref_reward else None}, {}),
    ],
    checks.check_visitation: [
        ("phi: the signs flipped", {"phi": lambda A, x: np.where(A @ np.ravel(x) >= 0, -1.0, 1.0)}, {"cases": 3}),
        ("phi: one column of signs", {"phi": lambda A, x: np.where(A @ np.ravel(x) >= 0, 1.0, -1.0)[:, None]},
         {"cases": 3}),
        ("trigger: log2 without the n = 0 guard", {"is_switch_count": lambda n: math.log2(n) % 1 == 0}, {}),
        ("trigger: stops at 2**40", {"is_switch_count": lambda n: n > 0 and n & (n - 1) == 0 and n < 2 ** 40}, {}),
        ("trigger: n % 4 == 0 or n == 1", {"is_switch_count": lambda n: n % 4 == 0 or n == 1}, {}),
        ("counter: stops after 8 visits", {"counter": _counter(fires=lambda n: n in (1, 2, 4, 8))}, {"cases": 3}),
        ("counter: returns the count", {"counter": _counter(returns_count=True)}, {"cases": 3}),
    ],
    checks.check_info: [
        ("the reference is the value after the last visit", {"info_class": _info_switch(every_visit=True)},
         {"cases": 3}),
        ("det instead of lambda_min", {"info_class": _info_switch(det=True)}, {"cases": 3}),
        ("forgets Lambda_h at a switch", {"info_class": _info_switch(forget=True)}, {"cases": 3}),
        ("ignores lam", {"info_class": _info_switch(ignore_lam=True)}, {"cases": 3}),
        ("returns the ratio", {"info_class": _info_switch(returns_ratio=True)}, {"cases": 3}),
    ],
    checks.check_silent_bug: [
        ("copies the first layer only", {"deploy": _deploy_first_layer}, {}),
        ("returns nothing", {"deploy": _deploy_returns_nothing}, {}),
        ("load_state_dict(assign=True) shares online's tensors", {"deploy": _deploy_assign}, {}),
        ("copies online's values plus 1e-3", {"deploy": _deploy_noisy}, {}),
    ],
    checks.check_change_detector: [
        ("always True", {"snapshot": _snapshot, "changed": lambda before, net: True}, {}),
        ("returns the names that changed", {"snapshot": _snapshot, "changed": lambda before, net: [
            k for k, t in before.items() if not torch.equal(t, net.state_dict()[k])]}, {}),
        ("compares the last tensor only", {"snapshot": lambda net: list(net.state_dict().values())[-1].clone(),
                                           "changed": lambda before, net: not torch.equal(
                                               before, list(net.state_dict().values())[-1])}, {}),
        ("snapshot crashes", {"snapshot": lambda net: net.weights, "changed": lambda before, net: True}, {}),
    ],
    checks.check_c51_projection: [
        ("no l == u term, hidden by renormalising", {"project": lambda **kw: _projection(**kw, normalise=True)},
         {"cases": 10}),
        ("delta_z over N atoms, not N - 1", {"project": lambda **kw: _projection(**kw, dz_atoms=True)}, {"cases": 10}),
        ("the target transposed", {"project": lambda **kw: _projection(**kw, transpose=True)}, {"cases": 10}),
        ("a flat (B * N,) target", {"project": lambda **kw: project_distribution(**kw).flatten()}, {"cases": 10}),
    ],
    checks.check_tanh_log_prob: [
        ("eps = 1e-4 in the correction", {"log_prob": lambda u, mean, log_std: (
            torch.distributions.Normal(mean, log_std.exp()).log_prob(u) - torch.log(1 - u.tanh() ** 2 + 1e-4)).sum(-1)},
         {"cases": 10}),
        ("neither the constant nor the correction", {"log_prob": lambda u, mean, log_std: (
            -0.5 * ((u - mean) / log_std.exp()) ** 2 - log_std).sum(-1)}, {"cases": 10}),
        ("the mean over dimensions", {"log_prob": lambda u, mean, log_std: tanh_gaussian_log_prob(
            u, mean, log_std) / u.shape[-1]}, {"cases": 10}),
        ("returns a float", {"log_prob": lambda u, mean, log_std: float(
            tanh_gaussian_log_prob(u, mean, log_std).sum())},
         {"cases": 10}),
    ],
    checks.check_gaussian_kl: [
        ("the symmetrised KL", {"kl": lambda mean_p, log_std_p, mean_q, log_std_q: 0.5 * (
            gaussian_kl(mean_p, log_std_p, mean_q, log_std_q) + gaussian_kl(mean_q, log_std_q, mean_p, log_std_p))},
         {"cases": 10}),
        ("twice the KL", {"kl": lambda mean_p, log_std_p, mean_q, log_std_q: 2 * gaussian_kl(
            mean_p, log_std_p, mean_q, log_std_q)}, {"cases": 10}),
        ("the mean over dimensions", {"kl": lambda mean_p, log_std_p, mean_q, log_std_q: gaussian_kl(
            mean_p, log_std_p, mean_q, log_std_q).mean(-1)}, {"cases": 10}),
        ("a negative log term and no - 1/2", {"kl": lambda mean_p, log_std_p, mean_q, log_std_q: (
            log_std_p - log_std_q) + (2 * log_std_p).exp() / (2 * (2 * log_std_q).exp())}, {"cases": 10}),
    ],
    checks.check_exact_values: [
        ("1000 sweeps", {"exact_values": lambda P, rewards, terminal, gamma: _sweeps(
            P, rewards, terminal, gamma, sweeps=1000)}, {"cases": 10}),
        ("zeroes terminal rewards but keeps their rows of P", {"exact_values": lambda P, rewards, terminal, gamma:
                                                               np.linalg.solve(np.eye(len(rewards)) - gamma * P,
                                                                               np.where(terminal, 0.0, rewards))},
         {"cases": 10}),
        ("zeroes the columns into terminal states", {"exact_values": lambda P, rewards, terminal, gamma:
                                                     np.linalg.solve(np.eye(len(rewards)) - gamma * np.where(
                                                         terminal[None, :], 0.0, P), rewards)}, {"cases": 10}),
    ],
    checks.check_td_targets: [
        ("V(final) itself at a truncation", {"td_targets": lambda rewards, next_states, final_states, terminated,
                                             truncated, values, gamma: np.where(
            truncated, values[final_states], rewards + gamma * values[next_states] * (1 - terminated))}, {"cases": 10}),
        ("the - of a bool array", {"td_targets": lambda rewards, next_states, final_states, terminated, truncated,
                                   values, gamma: rewards + gamma * values[final_states] * (1 + -terminated)},
         {"cases": 10}),
        ("gamma squared", {"td_targets": lambda rewards, next_states, final_states, terminated, truncated, values,
                           gamma: rewards + gamma ** 2 * values[final_states] * ~terminated}, {"cases": 10}),
    ],
    checks.check_frame_stacks: [
        ("cut two steps late", {"stack_frames": lambda **kw: _stacks(**kw, late_by=2)}, {"cases": 10}),
        ("a window of k - 1 frames", {"stack_frames": lambda frames, episode_starts, k: _stacks(
            frames, episode_starts, k, late_by=0, window=k - 1)}, {"cases": 10}),
        ("one-dimensional frames squeezed", {"stack_frames": lambda **kw: _stacks(**kw, late_by=0, squeeze=True)},
         {"cases": 10}),
    ],
    checks.check_leak_detector: [
        ("the indices of the leaky rows", {"leaky_rows": lambda ids: np.flatnonzero(_reference_leaks(ids))},
         {"cases": 10}),
        ("padding taken for a leak", {"leaky_rows": lambda ids: (np.asarray(ids) == 0).any(axis=1)}, {"cases": 10}),
        ("how many rows leak", {"leaky_rows": lambda ids: int(_reference_leaks(ids).sum())}, {"cases": 10}),
        ("a mask per entry", {"leaky_rows": lambda ids: (np.asarray(ids) != 0) & (np.asarray(ids) != np.asarray(
            ids)[:, -1:])}, {"cases": 10}),
    ],
}
CASES = [(check, what, answer, extra) for check, answers in WRONG.items() for what, answer, extra in answers]


def test_every_check_is_fed_several_uncatalogued_answers():
    shipped = {getattr(checks, name) for name in checks.__all__ if name.startswith("check_")}
    assert set(WRONG) == shipped
    assert all(len(answers) >= 3 for answers in WRONG.values())


@pytest.mark.parametrize("check, what, answer, extra", CASES, ids=[f"{c.__name__}: {w}" for c, w, _, _ in CASES])
def test_an_uncatalogued_answer_fails_clearly_and_is_told_no_mistake(check, what, answer, extra):
    with pytest.raises(AssertionError) as failure:  # any other exception fails this test: a crash of the check
        check(**answer, seed=0, **extra)
    message = str(failure.value)
    assert message.startswith("✗ ") and "internal error" not in message, message
    assert "known mistake" not in message, message
    assert "\n  expected " in message or " raised " in message, message
    assert "seed=0" in message, message


def test_an_array_failure_shows_the_values_where_it_first_differs():
    def lossy(next_probs, returns, discounts, support):   # the answer that once crashed the check (issue 26)
        atoms = support.numel()
        v_min, v_max = float(support[0]), float(support[-1])
        b = ((returns[:, None] + discounts[:, None] * support).clamp(v_min, v_max) - v_min) / ((v_max - v_min) /
                                                                                            (atoms - 1))
        lower = b.floor().long()
        upper = (lower + 1).clamp(max=atoms - 1)
        m = torch.zeros_like(next_probs)
        m.scatter_add_(1, lower, next_probs * (upper - b))
        m.scatter_add_(1, upper, next_probs * (b - lower))
        return m

    with pytest.raises(AssertionError) as failure:
        checks.check_c51_projection(lossy, seed=0, cases=5)
    message = str(failure.value)
    assert "first difference at index (0, 50): expected 1, got 0" in message, message
    assert "sums to 0" in message and "every row sums to 1" in message, message   # the invariant it breaks
    assert "known mistake: u = l + 1, clamped" in message, message


def test_invariant_hints_name_what_a_right_answer_always_has():
    with pytest.raises(AssertionError, match="a KL divergence is never negative"):
        checks.check_gaussian_kl(lambda mean_p, log_std_p, mean_q, log_std_q: -gaussian_kl(
            mean_p, log_std_p, mean_q, log_std_q), seed=0, cases=5)
    with pytest.raises(AssertionError, match=r"RSI is 0 or 9.6\d* here \(costs are counts"):
        checks.check_rsi(lambda *args, **kwargs: 0.5 * rsi(*args, **kwargs), seed=0)
