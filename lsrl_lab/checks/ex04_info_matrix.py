"""Exercise 4's check (`exercises/ex04_info_matrix.py`, solved in `solutions/`): switching when the
information matrix doubles (Sec. 4.4, Alg. 2), with its catalogue of known mistakes."""

from __future__ import annotations

import numpy as np

from ..criteria.info import Info
from .engine import _as_bool, _catalogued, _name, _Run, _short, register_mistakes


def _psi_streams(rng: np.random.Generator, cases: int):
    # (phi bits k, actions, max episode length, episodes, lam)
    fixed = [(0, 3, 1, 40, 1.0), (2, 2, 1, 120, 1.0), (4, 4, 3, 60, 1.0), (0, 1, 2, 20, 1.0),
             (8, 4, 6, 150, 2.0), (3, 3, 4, 100, 0.5)]
    drawn = [(int(rng.choice([1, 2, 4, 8])), int(rng.choice([1, 2, 4, 25])), int(rng.choice([1, 3, 8])),
              int(rng.integers(20, 150)), float(rng.choice([1.0, 1.0, 0.5, 2.0]))) for _ in range(cases)]
    yield ("dim=1, lam=1.0, psi = [0] at every step (Lambda_h never grows: no switch)", 1, 1.0,
           [(e, 0, np.array([0.0])) for e in range(5)])
    for i, (bits, actions, max_len, episodes, lam) in enumerate(fixed + drawn):
        if i == len(fixed):
            yield ("dim=1, lam=1.0, psi = [1] at every step (lambda_min = 1 + visits: exact ties at 2, 4 and 8)",
                   1, 1.0, [(e, 0, np.array([1.0])) for e in range(8)])
        patterns = rng.choice([-1.0, 1.0], size=(int(rng.integers(1, 6)), bits))  # repeated hashed states
        stream = []
        for e in range(episodes):
            for h in range(int(rng.integers(1, max_len + 1))):
                phi = patterns[rng.integers(len(patterns))] if rng.random() < 0.7 else rng.choice([-1.0, 1.0], bits)
                stream.append((e, h, np.concatenate([phi, [float(rng.integers(actions))]])))
        yield (f"dim={bits + 1} (k={bits} signs + action index), lam={lam}, episodes up to {max_len} steps",
               bits + 1, lam, stream)


@_catalogued
def check_info(info_class, cases: int = 20, seed=None) -> None:
    """Info: `info_class(dim, lam)` with `.observe(h, psi) -> bool` and `.on_switch()`, step by step.

    Lambda_h = lam I + sum psi psi^T over the visits at episode timestep h; observe switches when
    lambda_min(Lambda_h) >= 2 x lambda_min(Lambda_h) as it stood at the previous switch (lam I for an
    h not visited before it). The check calls on_switch() after every True, as the loop does.
    """
    run = _Run(f"info criterion ({_name(info_class)})", seed)
    for desc, dim, lam, stream in _psi_streams(run.rng, cases):
        with run.case():
            reference = Info(lam=lam)
            reference.reset_matrices(dim)
            student = run.call(info_class, f"{_name(info_class)}(dim={dim}, lam={lam})", dim, lam)
            switches = 0
            for k, (episode, h, psi) in enumerate(stream, start=1):
                decision = reference.observe_psi(h, psi)
                what = lambda: (  # noqa: E731  (written out only for a failure, in this step: most steps pass)
                    f"observe(h={h}, psi={_short(psi, 9)}) at step {k} (episode {episode}, switches so far: "
                    f"{switches}) of a stream with {desc}; lambda_min(Lambda_h) is now "
                    f"{reference.value[h]:.6g}, its reference {reference.reference[h]:.6g}")
                got = _as_bool(run, what, run.call(student.observe, what, h, psi.copy()))
                # lambda_min exactly at 2 x reference: for dim > 1 the eigen-solver's round-off may fall either
                # side, so either answer is right there and the reference follows the student's choice; for
                # dim = 1, lambda_min = lam + sum psi^2 is exact and a tie must switch (the test is >=).
                v, ref = reference.value[h], reference.reference[h]
                tie = dim > 1 and abs(v - 2 * ref) <= 1e-9 * max(1.0, abs(ref))
                if got != decision.switch and not tie:
                    run.fail(what, decision.switch, got)
                if got if tie else decision.switch:
                    reference.on_switch(k)
                    run.call(student.on_switch, f"on_switch() after step {k} of a stream with {desc}")
                    switches += 1
    run.passed()


def _info(strict=False, own_bucket_only=False, never=False, shared=False, zeros=False, largest=False,
          first_visit=False):
    """A wrong InfoSwitch for the catalogue: the doubling rule with one piece changed."""
    class InfoSwitch:
        def __init__(self, dim, lam=1.0):
            self.dim, self.lam = dim, lam
            self.matrices, self.value, self.reference, self.seen_at, self.switches = {}, {}, {}, {}, 0

        def _stat(self, m):
            values = np.linalg.eigvalsh(m)
            return float(values[-1] if largest else values[0])

        def observe(self, h, psi):
            h = 0 if shared else h
            new = h not in self.matrices
            if new:
                self.matrices[h] = (0.0 if zeros else self.lam) * np.eye(self.dim)
                self.value[h] = self.reference[h] = self._stat(self.matrices[h])
            elif self.seen_at[h] < self.switches and not (never or own_bucket_only):
                self.reference[h] = self.value[h]
            self.seen_at[h] = self.switches
            self.matrices[h] += np.outer(psi, psi)
            self.value[h] = self._stat(self.matrices[h])
            if new and first_visit:
                self.reference[h] = self.value[h]
            fired = self.value[h] > 2 * self.reference[h] if strict else self.value[h] >= 2 * self.reference[h]
            if fired and own_bucket_only:
                self.reference[h] = self.value[h]
            return fired

        def on_switch(self):
            self.switches += 1
    return InfoSwitch


register_mistakes(check_info, "info_class", {
    "the doubling test is inclusive: lambda_min >= 2 x reference (with one-entry psi the tie is exact)":
        _info(strict=True),
    "a switch resets the reference of every h (Lambda_h as it stood then), not only of the h that fired":
        _info(own_bucket_only=True),
    "after a switch the reference is lambda_min(Lambda_h) at that switch, not the starting lam":
        _info(never=True),
    "keep one matrix Lambda_h per episode timestep h, not one for all steps":
        _info(shared=True),
    "Lambda_h starts at lam x I, so lambda_min starts at lam, not 0":
        _info(zeros=True),
    "the criterion tracks the smallest eigenvalue (the least explored direction), not the largest":
        _info(largest=True),
    "an h first visited since the previous switch had Lambda_h = lam I at that switch: its reference is lam, "
    "not lambda_min after this first visit": _info(first_visit=True),
})
