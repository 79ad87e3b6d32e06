"""The maths of the switching criteria as pure functions (paper Sec. 4, Alg. 2; protocol §2).

Tests and exercises call these directly; the criterion classes only decide when to call them.
Taught in notebooks/01_low_switching_cost_rl (and 05_representation_theorem for the cosine similarity).
"""

from __future__ import annotations

import numpy as np
import torch


def action_mismatch(actions_a, actions_b) -> float:
    """delta of the discrete policy criterion: the fraction of states whose greedy actions differ."""
    a, b = torch.as_tensor(actions_a), torch.as_tensor(actions_b)
    if a.shape != b.shape or a.numel() == 0:
        raise ValueError(f"need two equal, non-empty action batches, got {tuple(a.shape)} and {tuple(b.shape)}")
    return float((a != b).float().mean())


def cosine_similarity(f_a, f_b, eps: float = 1e-8) -> torch.Tensor:
    """sim(x) = <f_a(x), f_b(x)> / (||f_a(x)|| ||f_b(x)||) for each row (Eq. 3).

    A zero feature vector (all ReLUs off) has no direction; eps keeps it finite and makes its
    similarity 0 with anything but itself, and 1 with itself (two zero vectors are identical).
    """
    f_a, f_b = torch.as_tensor(f_a, dtype=torch.float32), torch.as_tensor(f_b, dtype=torch.float32)
    dot = (f_a * f_b).sum(-1)
    norms = f_a.norm(dim=-1) * f_b.norm(dim=-1)
    both_zero = (norms == 0) & (f_a == f_b).all(-1)
    return torch.where(both_zero, torch.ones_like(dot), dot / norms.clamp_min(eps))


def batch_similarity(f_a, f_b) -> float:
    """sim(B): the mean cosine similarity over a batch of states (Eq. 4)."""
    return float(cosine_similarity(f_a, f_b).mean())


def gaussian_kl(mean_p, log_std_p, mean_q, log_std_q) -> torch.Tensor:
    """KL(N(mean_p, std_p^2) || N(mean_q, std_q^2)) per dimension, for diagonal Gaussians (protocol §2)."""
    var_p, var_q = torch.exp(2 * log_std_p), torch.exp(2 * log_std_q)
    return log_std_q - log_std_p + (var_p + (mean_p - mean_q) ** 2) / (2 * var_q) - 0.5


def is_power_of(count: int, eta: int = 2) -> bool:
    """True when count is in {1, eta, eta^2, ...}: the visitation criterion's trigger (Alg. 2)."""
    if count < 1:
        return False
    while count % eta == 0:
        count //= eta
    return count == 1


def min_eigenvalue(matrix: np.ndarray, terms: int = 1) -> float:
    """lambda_min of a symmetric positive semi-definite matrix by the symmetric eigen-solver (Sec. 4.4).

    For such a matrix lambda_min is also min |eig| (the form the authors' Rainbow code takes). A value
    within round-off of 0 is returned as exactly 0: summing `terms` outer products and solving leave
    errors of up to about eps (dim + terms) lambda_max, so a rank-deficient Lambda reads 0 on every CPU
    instead of a tiny number of either sign that would decide a doubling test at random.
    """
    values = np.linalg.eigvalsh(matrix)
    tol = np.finfo(np.float64).eps * (len(matrix) + terms) * float(np.abs(values).max(initial=0.0))
    return 0.0 if abs(values[0]) <= tol else float(values[0])


def log_det_plus_identity(matrix: np.ndarray) -> float:
    """log det(matrix + I), the `statistic="det"` form of the info criterion."""
    sign, logdet = np.linalg.slogdet(matrix + np.eye(len(matrix)))
    if sign <= 0:
        raise ValueError("matrix + I is not positive definite")
    return float(logdet)


DOUBLING_TOL = 1e-12  # relative slack so that an exact doubling counts despite solver round-off
NEAR_ZERO = 1e-12


def doubled(value: float, reference: float | None, statistic: str = "min_eig") -> bool:
    """The (inclusive) doubling rule: lambda_min >= 2 x reference, or log det rising by >= ln 2.

    No reference (None: a bucket that has never flagged, in the authors' forms) counts as doubled, and
    so does a min-eigenvalue reference of 0 (lam = 0): the literal test v >= 2 x 0 holds for every v.
    """
    if reference is None:
        return True
    if statistic == "min_eig":
        if reference <= NEAR_ZERO:
            return True
        return bool(value >= 2.0 * reference * (1 - DOUBLING_TOL))
    return bool(value - reference >= np.log(2.0) - DOUBLING_TOL)


def growth(value: float, reference: float | None, statistic: str = "min_eig") -> float:
    """The info criterion's traced statistic: value / reference (min_eig) or the det ratio (det); inf
    where `doubled` fires by definition (no reference, or a zero min-eigenvalue one)."""
    if reference is None or (statistic == "min_eig" and reference <= NEAR_ZERO):
        return float("inf")
    return value / reference if statistic == "min_eig" else float(np.exp(value - reference))


def bucket_check_due(h: int, episode_end: bool, bucket: int) -> bool:
    """Whether the authors' info forms look at the current bucket after the step at episode timestep h
    (counted from 0): at the bucket's last timestep, or at an episode end. Both released codes check
    there (Rainbow at bucket ends; SAC when the 1-based episode step count is a multiple of 10).
    """
    return episode_end or (h + 1) % bucket == 0
