"""SimHash random projections shared by the count bonus, visitation and info criteria (paper Sec. 4.4).

phi(x) = sign(A g(x)) with A a fixed k x D matrix of N(0, 1) entries and g the flatten function
(Sec. 4.4, "Visitation-based Switching"; Tang et al. 2017 for the count bonus).
Taught in notebooks/01_low_switching_cost_rl.
"""

from __future__ import annotations

import numpy as np


class SimHash:
    """A fixed random projection x -> sign(A g(x)), with the k signs packed into one integer key.

    Args:
        input_dim: D, the length of the flattened input g(x).
        hash_dim: k, the number of random hyperplanes (the paper uses k = 32).
        rng: the generator that draws A once; the projection never changes afterwards.
    """

    def __init__(self, input_dim: int, hash_dim: int, rng: np.random.Generator):
        if hash_dim < 1 or hash_dim > 63:
            raise ValueError(f"hash_dim must be between 1 and 63 bits, got {hash_dim}")
        self.input_dim = int(input_dim)
        self.hash_dim = int(hash_dim)
        self.A = rng.standard_normal((self.hash_dim, self.input_dim)).astype(np.float32)
        self._bit_values = (1 << np.arange(self.hash_dim, dtype=np.int64))

    def project(self, x: np.ndarray) -> np.ndarray:
        """A g(x) (no sign): the raw projection, shape (k,)."""
        return self.A @ np.asarray(x, dtype=np.float32).reshape(-1)

    def signs(self, x: np.ndarray) -> np.ndarray:
        """phi(x) = sign(A g(x)) as a vector of +1/-1 (a zero projection counts as +1)."""
        return np.where(self.project(x) >= 0, 1.0, -1.0).astype(np.float32)

    def key(self, x: np.ndarray) -> int:
        """phi(x) packed into one integer, for counting visits in a dict."""
        return int(self._bit_values[self.project(x) >= 0].sum())


class CountTable:
    """Visit counts n(key) in a dict; `visit` increments and returns the count after incrementing."""

    def __init__(self):
        self.counts: dict = {}

    def visit(self, key) -> int:
        n = self.counts.get(key, 0) + 1
        self.counts[key] = n
        return n

    def __len__(self) -> int:
        return len(self.counts)

    def state_dict(self) -> dict:
        """The counts as arrays: keys (n,) or (n, m) for tuple keys, counts (n,), for a checkpoint."""
        keys = np.array(list(self.counts), dtype=np.int64)
        return {"keys": keys, "counts": np.array(list(self.counts.values()), dtype=np.int64)}

    def load_state_dict(self, state: dict) -> None:
        keys, counts = state["keys"], state["counts"].tolist()
        as_key = (lambda k: tuple(k)) if keys.ndim == 2 else (lambda k: k)
        self.counts = {as_key(k): n for k, n in zip(keys.tolist(), counts)}
