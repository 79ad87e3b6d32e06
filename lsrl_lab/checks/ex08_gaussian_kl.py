"""Exercise 8's check (`exercises/ex08_gaussian_kl.py`, solved in `solutions/`): the KL of two diagonal
Gaussians, the policy criterion's delta for SAC (Sec. 4.2; docs/protocol.md §2), with its catalogue of known
mistakes."""

from __future__ import annotations

import numpy as np
import torch

from .engine import _catalogued, _name, compare, register_mistakes


def _kl_cases(rng: np.random.Generator):
    shape = (int(rng.integers(1, 33)), int(rng.integers(1, 7)))
    mean_p = rng.normal(0, 1, shape)
    mean_q = mean_p + rng.normal(0, float(rng.choice([0.01, 0.3, 2.0])), shape)
    log_std_p = rng.uniform(-3, 1, shape)
    log_std_q = log_std_p + rng.normal(0, float(rng.choice([0.01, 0.5])), shape)
    return {k: torch.as_tensor(v, dtype=torch.float32) for k, v in
            (("mean_p", mean_p), ("log_std_p", log_std_p), ("mean_q", mean_q), ("log_std_q", log_std_q))}


@_catalogued
def check_gaussian_kl(kl, cases: int = 50, seed=None) -> None:
    """`kl(mean_p, log_std_p, mean_q, log_std_q)` -> KL(N_p || N_q) per dimension, the shape of its inputs.

    Compared within 1e-5 with `criteria.functional.gaussian_kl` (the policy criterion averages it).
    """
    z = torch.zeros(1, 1)
    edge = [{"mean_p": z, "log_std_p": z, "mean_q": z, "log_std_q": z},                       # equal: 0
            {"mean_p": torch.tensor([[1.0]]), "log_std_p": z, "mean_q": z, "log_std_q": z},     # mean shift: 1/2
            {"mean_p": z, "log_std_p": torch.tensor([[0.5]]), "mean_q": z, "log_std_q": z},     # p wider than q
            {"mean_p": z, "log_std_p": z, "mean_q": z, "log_std_q": torch.tensor([[0.5]])}]     # q wider than p
    from ..criteria.functional import gaussian_kl
    compare(kl, gaussian_kl, _kl_cases, edge_cases=edge, draws=cases, invariants=[_kl_not_negative], name="kl",
            label=f"KL of diagonal Gaussians ({_name(kl)})", seed=seed, rel_tol=1e-5, abs_tol=1e-5)


def _kl_not_negative(case, got) -> str:
    """Invariant of a KL divergence: it is >= 0 (0 where the two Gaussians are equal)."""
    if not np.nanmin(got) < -1e-6:
        return ""
    index = tuple(int(i) for i in np.unravel_index(np.nanargmin(got), got.shape))
    return f"your KL is negative at index {index} ({got[index]:.4g}): a KL divergence is never negative"


def _kl_with(*, reverse=False, std_ratio=False, half=True, log_sign=1.0, mean_scaled=True, summed=False):
    def wrong(mean_p, log_std_p, mean_q, log_std_q):
        if reverse:
            mean_p, log_std_p, mean_q, log_std_q = mean_q, log_std_q, mean_p, log_std_p
        power = 1 if std_ratio else 2
        var_p, var_q = torch.exp(power * log_std_p), torch.exp(power * log_std_q)
        shift = (mean_p - mean_q) ** 2 / ((2 * var_q) if mean_scaled else 2.0)
        out = log_sign * (log_std_q - log_std_p) + var_p / (2 * var_q) + shift - (0.5 if half else 0.0)
        return out.sum(-1) if summed else out
    return wrong


register_mistakes(check_gaussian_kl, "kl", {
    "the KL is not symmetric: KL(p || q) has p's variance over q's (var_p / var_q), not the reverse":
        _kl_with(reverse=True),
    "the ratio uses variances, sigma^2 = exp(2 log_std), not standard deviations": _kl_with(std_ratio=True),
    "the KL of two equal Gaussians is 0: each dimension ends with - 1/2": _kl_with(half=False),
    "the log term is log(sigma_q / sigma_p) = log_std_q - log_std_p, not its negative": _kl_with(log_sign=-1.0),
    "the mean difference counts in q's variance: (mean_p - mean_q)^2 / (2 sigma_q^2)": _kl_with(mean_scaled=False),
    "return the KL per dimension, the shape of the inputs: the policy criterion averages it itself":
        _kl_with(summed=True),
})
