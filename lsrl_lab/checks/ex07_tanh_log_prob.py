"""Exercise 7's check (`exercises/ex07_tanh_log_prob.py`, solved in `solutions/`): the tanh-Gaussian
log-probability of SAC (App. B; Haarnoja et al. 2018, App. C), with its catalogue of known mistakes."""

from __future__ import annotations

import math

import numpy as np
import torch

from .engine import _catalogued, _name, compare, register_mistakes


def _log_prob_cases(rng: np.random.Generator):
    batch, dim = int(rng.integers(1, 17)), int(rng.integers(1, 7))
    mean = rng.normal(0, 1.5, (batch, dim))
    log_std = rng.uniform(-5, 2, (batch, dim))
    u = mean + np.exp(log_std) * rng.standard_normal((batch, dim))
    if rng.random() < 0.3:  # saturated tanh: |u| far beyond where tanh(u) rounds to +-1 in float32
        u[0, 0] = float(rng.choice([-1, 1])) * float(rng.uniform(10, 20))
    return {k: torch.as_tensor(v, dtype=torch.float32) for k, v in (("u", u), ("mean", mean), ("log_std", log_std))}


@_catalogued
def check_tanh_log_prob(log_prob, cases: int = 50, seed=None) -> None:
    """`log_prob(u, mean, log_std)` -> (B,): log pi(tanh(u)) for u ~ N(mean, exp(log_std)^2), summed over dims.

    Inputs are float32 tensors (B, d). Compared within 1e-4 with `agents.sac.tanh_gaussian_log_prob`,
    finite for every u (the cases include |u| up to 20, where tanh(u) is +-1 in float32).
    """
    from ..agents.sac import tanh_gaussian_log_prob
    edge = [{"u": torch.zeros(1, 1), "mean": torch.zeros(1, 1), "log_std": torch.zeros(1, 1)},
            {"u": torch.tensor([[0.5, -1.0]]), "mean": torch.tensor([[0.0, 0.3]]),
             "log_std": torch.tensor([[-1.0, 0.5]])},
            {"u": torch.tensor([[12.0]]), "mean": torch.tensor([[11.0]]), "log_std": torch.tensor([[0.0]])}]
    compare(lambda u, mean, log_std: log_prob(u, mean, log_std),
            lambda u, mean, log_std: tanh_gaussian_log_prob(u, mean, log_std), _log_prob_cases, edge_cases=edge,
            draws=cases, invariants=[_finite], name="log_prob", label=f"tanh-Gaussian log pi ({_name(log_prob)})",
            seed=seed, rel_tol=1e-4, abs_tol=1e-4)


def _finite(case, got) -> str:
    """Invariant of a log-density of a sampled action: a finite number."""
    if np.isfinite(got).all():
        return ""
    index = tuple(int(i) for i in np.argwhere(~np.isfinite(got))[0])
    return f"your value at index {index} is {got[index]}: the log-density of an action that was sampled is finite"


def _log_prob_with(*, correction=-1.0, stable=True, eps=0.0, summed=True, std_for_log_std=False, constant=True,
                   at_tanh=False):
    """A wrong tanh-Gaussian log-probability for the catalogue."""
    def wrong(u, mean, log_std):
        x = torch.tanh(u) if at_tanh else u
        std = log_std if std_for_log_std else torch.exp(log_std)
        gaussian = -0.5 * ((x - mean) / std) ** 2 - (torch.log(std) if std_for_log_std else log_std)
        gaussian = gaussian - (0.5 * math.log(2 * math.pi) if constant else 0.0)
        if stable and not eps:
            log_det = 2.0 * (math.log(2.0) - u - torch.nn.functional.softplus(-2.0 * u))
        else:
            log_det = torch.log(1 - torch.tanh(u) ** 2 + eps)
        out = gaussian + correction * log_det
        return out.sum(-1) if summed else out
    return wrong


register_mistakes(check_tanh_log_prob, "log_prob", {
    "a = tanh(u) changes the density: subtract log(1 - tanh(u)^2) per dimension (the change of variables)":
        _log_prob_with(correction=0.0),
    "the change of variables subtracts log |da/du| = log(1 - tanh(u)^2); adding it has the wrong sign":
        _log_prob_with(correction=+1.0),
    "log(1 - tanh(u)^2) is -inf once tanh(u) rounds to +-1 (|u| above about 9 in float32): use the exact "
    "2 (log 2 - u - softplus(-2u))": _log_prob_with(stable=False),
    "log(1 - tanh(u)^2 + eps) is biased by eps and caps the correction for large |u|: use the exact softplus form":
        _log_prob_with(stable=False, eps=1e-6),
    "log pi of a d-dimensional action is the sum over its dimensions: return one number per sample (sum(-1))":
        _log_prob_with(summed=False),
    "log_std is log sigma: sigma = exp(log_std), and the density's -log sigma term is -log_std":
        _log_prob_with(std_for_log_std=True),
    "the Gaussian log-density has the constant -0.5 log(2 pi) in each dimension": _log_prob_with(constant=False),
    "the Gaussian is over u, before the tanh: evaluate N(u; mean, sigma^2), then correct for the tanh":
        _log_prob_with(at_tanh=True),
})
