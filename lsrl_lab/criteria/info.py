"""Information-matrix switching: deploy when lambda_min(Lambda_h) doubles (Sec. 4.4, Alg. 2; protocol §2).

Lambda_h = lambda I + sum psi psi^T over the visits at episode timestep h, psi(x, a) = [phi(x), a] with
phi(x) = sign(A g(x)). The reference for h is its value at the previous switch. Lambda_h only changes
when h is visited, so the reference is taken lazily: on the first visit of h after a switch, the
value cached at h's last visit is the value it had at that switch. An h never visited before the
previous switch had Lambda_h = lambda I then, so its reference is stat(lambda I).

The authors' code differs (offered as options): raw projection without the sign (signed=False),
no lambda I (lam=0), buckets of 10 timesteps (bucket=10), a switch on every newly reached h
(new_bucket_switch=True), and, in the final MuJoCo runs, det(sum psi psi^T + I) doubling (statistic="det",
which does not use lambda) with psi the projection of [x; a] jointly (joint=True).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import is_count, require
from ..hashing import SimHash
from .base import Criterion, Decision, StepInfo, Threshold
from .functional import NEAR_ZERO, doubled, log_det_plus_identity, min_eigenvalue
from .registry import register

STATISTICS = {"min_eig": min_eigenvalue, "det": log_det_plus_identity}


@register
@dataclass
class Info(Criterion):
    """The statistic traced is the growth factor since the reference: value/ref (min_eig) or det ratio."""

    name = "info"
    label = "Info"
    order = 5
    color = "#9467bd"
    threshold = Threshold("ge", fixed=2.0)  # the traced growth factor doubles
    lam: float = 1.0
    """lambda of the lambda I regulariser."""
    bucket: int = 1
    """Episode timesteps per Lambda_h (1: one matrix per timestep)."""
    statistic: str = "min_eig"
    """"min_eig" (the paper: lambda_min(Lambda_h) doubles) or "det" (the authors': log det(sum psi psi^T + I)
    rises by ln 2, whatever lam)."""
    hash_dim: int = 32
    """k, the length of phi(x)."""
    signed: bool = True
    """phi = sign(A g(x)) (the paper); False uses the raw projection A g(x) (the authors' code)."""
    new_bucket_switch: bool = False
    """Also switch whenever a never-seen h is reached (the authors' code)."""
    joint: bool = False
    """psi = phi([x; a]), one projection of state and action together (the authors' SAC code), instead of
    [phi(x), a]."""

    def __post_init__(self):
        require(self.lam >= 0, f"lam must be >= 0, got {self.lam}")
        require(is_count(self.bucket), f"bucket must be a positive integer number of timesteps, got {self.bucket!r}")
        require(self.statistic in STATISTICS,
                f"statistic must be one of {', '.join(STATISTICS)}, got {self.statistic!r}")
        require(is_count(self.hash_dim) and self.hash_dim <= 63, f"hash_dim must be an integer from 1 to 63, got {self.hash_dim!r}")

    def bind(self, view, rng) -> None:
        super().bind(view, rng)
        self.hash = SimHash(view.obs_dim + (view.action_dim if self.joint else 0), self.hash_dim, rng)
        self.reset_matrices(self.hash_dim + (0 if self.joint else view.action_dim))

    def reset_matrices(self, dim: int) -> None:
        """Start every h from Lambda_h = lambda I (min_eig) or from an empty sum (det); also used by the
        lessons without an agent."""
        self.dim = dim
        self.matrices: dict[int, np.ndarray] = {}
        self.value: dict[int, float] = {}      # stat(Lambda_h) as of h's last visit
        self.reference: dict[int, float] = {}  # stat(Lambda_h) at the previous switch
        self.seen_at: dict[int, int] = {}      # switches counted when h was last visited
        self.switches = 0
        self._fn = STATISTICS[self.statistic]
        self._start = self.lam * np.eye(dim) if self.statistic == "min_eig" else np.zeros((dim, dim))
        self._initial = self._fn(self._start)

    def psi(self, obs, action) -> np.ndarray:
        a = self.view.action_vector(action)
        x = np.concatenate([np.ravel(obs), a]) if self.joint else obs
        phi = self.hash.signs(x) if self.signed else self.hash.project(x)
        return (phi if self.joint else np.concatenate([phi, a])).astype(np.float64)

    def observe_psi(self, h: int, psi: np.ndarray) -> Decision:
        """Add psi psi^T to Lambda_h's bucket and apply the doubling rule against its lazy reference."""
        b = h // self.bucket
        new = b not in self.matrices
        if new:
            self.matrices[b] = self._start.copy()
            self.value[b] = self.reference[b] = self._initial
        elif self.seen_at[b] < self.switches:  # a switch since h's last visit: Lambda_h is as it was then
            self.reference[b] = self.value[b]
        self.seen_at[b] = self.switches
        m = self.matrices[b]
        m += np.outer(psi, psi)
        v = self.value[b] = self._fn(m)
        ref = self.reference[b]
        if self.statistic == "min_eig":
            growth = v / ref if ref > NEAR_ZERO else float("inf")
        else:
            growth = float(np.exp(v - ref))
        return Decision(doubled(v, ref, self.statistic) or (new and self.new_bucket_switch), statistic=growth)

    _STATE = ("matrices", "value", "reference", "seen_at", "switches")

    def state_dict(self) -> dict:
        return {name: getattr(self, name) for name in self._STATE}

    def load_state_dict(self, state: dict) -> None:
        for name in self._STATE:
            setattr(self, name, state[name])

    def decide(self, t: StepInfo) -> Decision:
        return self.observe_psi(t.h, self.psi(t.obs, t.action))

    def on_switch(self, step: int) -> None:
        self.switches += 1
