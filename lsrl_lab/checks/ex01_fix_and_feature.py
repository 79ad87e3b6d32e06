"""Exercise 1's checks (`exercises/ex01_fix_and_feature.py`, solved in `solutions/`): FIX_n, sim(B) and the
feature criterion (Sec. 4.1, 4.3, Eqs. 3-4), each with its catalogue of known mistakes."""

from __future__ import annotations

import math

import numpy as np
import torch

from ..criteria.base import StepInfo
from ..criteria.feature import Feature
from ..criteria.fix import Fix
from ..criteria.functional import batch_similarity as _ref_batch_similarity
from .engine import _as_float, _catalogued, _Run, _short, compare, register_mistakes


@_catalogued
def check_fix(should_switch, cases: int = 100, seed=None) -> None:
    """FIX_n: `should_switch(k, n)` is True exactly when env step k is a multiple of n (Alg. 2).

    k is the 1-based env step counter, n the switching interval in env steps (n = 1 is "None").
    """
    edge = [(1, 1), (2, 4), (2, 1), (1, 1000), (999, 1000), (1000, 1000), (1001, 1000), (2000, 1000),
            (7, 7), (12, 5), (5, 12), (3_000_000, 1000), (3_000_001, 1000)]

    def draw(rng):
        n = int(rng.choice([1, 2, 3, 10, 32, 100, 1000, int(rng.integers(1, 5000))]))
        k = n * int(rng.integers(1, 2000)) + int(rng.choice([0, 0, 1, -1, int(rng.integers(0, n))]))
        return {"k": max(k, 1), "n": n}

    def reference(k, n):
        return Fix(n=n).decide(StepInfo(k, 0, False, None, 0, 1)).switch

    compare(should_switch, reference, draw, edge_cases=[{"k": k, "n": n} for k, n in edge], draws=cases,
            name="should_switch", label="FIX_n (should_switch)", seed=seed)


register_mistakes(check_fix, "should_switch", {
    "k is 1-based (the first env step is k = 1): FIX_n switches at k = n, 2n, 3n, ..., not at k = 1":
        lambda k, n: (k - 1) % n == 0,
    "the arguments are (k, n), the step and the interval: test k % n, not n % k":
        lambda k, n: n % k == 0,
    "FIX_n switches only at the multiples of n, not at every step once k reaches n":
        lambda k, n: k >= n,
    "FIX_n switches every n steps, at every multiple of n, not only at k = n":
        lambda k, n: k == n,
    "k % n is the remainder, not the test: return k % n == 0, a bool":
        lambda k, n: k % n,
    "the switch comes at the step that completes n steps (k % n == 0), not at the one after it":
        lambda k, n: k % n == 1,
})


def _feature_cases(rng: np.random.Generator, cases: int):
    """(description, f_dep, f_onl) pairs: edge cases first, then ReLU-like features at drifting distances."""
    def t(a):
        return torch.as_tensor(np.asarray(a, dtype=np.float32))

    base = rng.standard_normal((6, 5)).astype(np.float32)
    zero_dep = base.copy()
    zero_dep[2] = 0.0
    both_zero = np.maximum(base, 0)
    both_zero[[1, 4]] = 0.0
    yield "identical features", t(base), t(base)
    yield "f_onl = -f_dep", t(base), t(-base)
    yield "f_onl = 3 * f_dep (similarity ignores scale)", t(base), t(3 * base)
    yield "orthogonal rows", t([[1, 0], [0, 1]]), t([[0, 1], [1, 0]])
    yield "a batch of one state", t(base[:1]), t(base[1:2])
    yield "one-dimensional features", t(base[:, :1]), t(base[:, 1:2])
    yield "row 2 of f_dep all zeros (sim 0 there)", t(zero_dep), t(base)
    yield "rows 1 and 4 all zeros in both (sim 1 there)", t(both_zero), t(both_zero)
    big = np.maximum(rng.standard_normal((512, 3136)), 0).astype(np.float32)
    yield "Atari-sized batch 512 x 3136", t(big), t(np.maximum(big + 0.3 * rng.standard_normal(big.shape), 0))
    for _ in range(cases):
        b, d = int(rng.integers(1, 65)), int(rng.integers(1, 257))
        f_dep = rng.standard_normal((b, d))
        f_onl = f_dep + float(rng.choice([0.01, 0.1, 0.5, 2.0])) * rng.standard_normal((b, d))
        relu = rng.random() < 0.5  # post-ReLU features, the encoder outputs the criterion sees
        if relu:
            f_dep, f_onl = np.maximum(f_dep, 0), np.maximum(f_onl, 0)
        yield f"random {'ReLU ' if relu else ''}features {b} x {d}", t(f_dep), t(f_onl)


@_catalogued
def check_feature_similarity(batch_similarity, cases: int = 50, seed=None, tol: float = 1e-5) -> None:
    """sim(B): `batch_similarity(f_dep, f_onl)` is the mean over rows of the cosine similarity (Eqs. 3-4).

    Inputs are float32 torch tensors of shape (batch, feature_dim), one row per state, as
    `agent.features(...)` returns them. A row that is all zeros has no direction: its similarity is
    0 with a non-zero row and 1 with another zero row. Compared within `tol`.
    """
    run = _Run("sim(B) (batch_similarity)", seed)
    for desc, f_dep, f_onl in _feature_cases(run.rng, cases):
        with run.case():
            what = f"batch_similarity on {desc} (f_dep {tuple(f_dep.shape)}: {_short(f_dep)})"
            expected = _ref_batch_similarity(f_dep, f_onl)
            dep_in, onl_in = f_dep.clone(), f_onl.clone()
            got = _as_float(run, what, run.call(batch_similarity, what, dep_in, onl_in))
            if not (torch.equal(dep_in, f_dep) and torch.equal(onl_in, f_onl)):
                run.fail(what, "inputs left unchanged", "an input was modified in place",
                         why="the criterion reuses the features; compute on copies")
            if not (math.isfinite(got) and abs(got - expected) <= tol):
                why = "a zero row has no direction: its similarity is 0, or 1 against another zero row" \
                    if "zeros" in desc else "a mean of cosines lies in [-1, 1]" if abs(got) > 1 + tol else ""
                run.fail(what, round(expected, 6), got, why=why)
    run.passed()


@_catalogued
def check_feature_criterion(feature_switch, cases: int = 100, seed=None) -> None:
    """The feature criterion's test: `feature_switch(sim, sigma_f)` is True when sim <= sigma_f (inclusive)."""
    edge = [(0.97, 0.97), (0.5, 0.97), (0.98, 0.98), (0.9, 0.9), (1.0, 1.0), (0.0, 0.0), (-0.3, 0.5), (1.0, 0.97),
            (float(np.nextafter(0.97, 1.0)), 0.97), (float(np.nextafter(0.97, 0.0)), 0.97), (0.5, 0.0),
            (-0.99, 0.97)]

    def draw(rng):
        sigma_f = float(rng.choice([0.9, 0.97, 0.98, rng.random()]))
        sim = float(np.clip(sigma_f + rng.normal(0, 0.02), -1, 1)) if rng.random() < 0.7 \
            else float(rng.uniform(-1, 1))
        return {"sim": sim, "sigma_f": sigma_f}

    def reference(sim, sigma_f):
        return Feature(sigma_f=sigma_f).triggered(sim)

    def why(case):
        return "the paper's test is inclusive: sim(B) <= sigma_f switches" if case["sim"] == case["sigma_f"] else ""

    compare(feature_switch, reference, draw, edge_cases=[{"sim": a, "sigma_f": b} for a, b in edge], draws=cases,
            name="feature_switch", label="feature criterion (feature_switch)",
            seed=seed, why=why)


register_mistakes(check_feature_criterion, "feature_switch", {
    "the test is inclusive: sim(B) <= sigma_f switches, so a strict < misses the exact ties":
        lambda sim, sigma_f: sim < sigma_f,
    "switch when the networks have drifted apart, at low similarity (sim <= sigma_f), not at high similarity":
        lambda sim, sigma_f: sim >= sigma_f,
    "the test is sim(B) <= sigma_f: both the direction (low similarity switches) and the tie are reversed here":
        lambda sim, sigma_f: sim > sigma_f,
    "sigma_f is the threshold: a similarity just below 1 is not enough to switch":
        lambda sim, sigma_f: sim < 1.0,
    "sigma_f is a threshold on the similarity itself, not on the distance 1 - sim":
        lambda sim, sigma_f: 1.0 - sim <= sigma_f,
    "a negative similarity (features pointing apart) is below every sigma_f: do not take abs(sim)":
        lambda sim, sigma_f: abs(sim) <= sigma_f,
})


def _cos_rows(a, b):
    return (a * b).sum(-1) / (a.norm(dim=-1) * b.norm(dim=-1))


def _inplace_similarity(f_dep, f_onl):
    f_dep /= f_dep.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    f_onl /= f_onl.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    both_zero = (f_dep == 0).all(-1) & (f_onl == 0).all(-1)
    return float(torch.where(both_zero, torch.ones(len(f_dep)), (f_dep * f_onl).sum(-1)).mean())


register_mistakes(check_feature_similarity, "batch_similarity", {
    "sim(B) is the mean of one cosine per state (Eq. 4): take it row by row (dim=-1), not on the flattened batch":
        lambda a, b: float(torch.nn.functional.cosine_similarity(a.flatten(), b.flatten(), dim=0)),
    "Eq. 4 averages the per-state similarities over the batch: mean, not sum":
        lambda a, b: float(_cos_rows(a, b).sum()),
    "the cosine divides the dot product by both norms (Eq. 3): a plain dot product depends on the scale":
        lambda a, b: float((a * b).sum(-1).mean()),
    "each row is one state: take the cosine along the feature dimension (dim=-1), then the mean over states":
        lambda a, b: float(torch.nn.functional.cosine_similarity(a, b, dim=0).mean()),
    "guard the division: an all-zero feature row (every ReLU off) has norm 0, and 0 / 0 is nan":
        lambda a, b: float(_cos_rows(a, b).mean()),
    "torch's cosine_similarity scores two all-zero rows 0; two zero vectors are identical, similarity 1":
        lambda a, b: float(torch.nn.functional.cosine_similarity(a, b, dim=-1).mean()),
    "normalise copies (a / a.norm(...)), not the inputs in place (/=): the criterion reuses the features":
        _inplace_similarity,
})
