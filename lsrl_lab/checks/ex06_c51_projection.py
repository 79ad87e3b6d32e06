"""Exercise 6's check (`exercises/ex06_c51_projection.py`, solved in `solutions/`): the C51 projection of
distributional Rainbow (Bellemare et al. 2017; App. B.1), with its catalogue of known mistakes."""

from __future__ import annotations

import numpy as np
import torch

from .engine import _catalogued, compare, register_mistakes


def _projection_cases(rng: np.random.Generator):
    atoms = int(rng.choice([5, 11, 51]))
    v_min, v_max = [(-10.0, 10.0), (-1.0, 3.0), (0.0, 5.0)][int(rng.integers(3))]
    batch = int(rng.integers(1, 33))
    logits = rng.normal(0, 2, (batch, atoms))
    probs = np.exp(logits - logits.max(-1, keepdims=True))
    width = v_max - v_min
    returns = torch.as_tensor(rng.uniform(v_min - 0.5 * width, v_max + 0.5 * width, batch), dtype=torch.float32)
    discounts = torch.as_tensor(rng.choice([0.0, 0.99 ** 3, 0.99, float(rng.random())], batch), dtype=torch.float32)
    return {"next_probs": torch.as_tensor(probs / probs.sum(-1, keepdims=True), dtype=torch.float32),
            "returns": returns, "discounts": discounts,
            "support": torch.linspace(v_min, v_max, atoms)}


def _projection_edges():
    support = torch.linspace(-10.0, 10.0, 51)
    uniform = torch.full((1, 51), 1 / 51)
    peaked = torch.zeros(2, 51)
    peaked[:, 25] = 1.0
    return [
        {"next_probs": uniform, "returns": torch.tensor([2.0]), "discounts": torch.tensor([0.0]),
         "support": support},                                      # terminal, G exactly on an atom: l == u
        {"next_probs": peaked, "returns": torch.tensor([0.3, -0.3]), "discounts": torch.tensor([0.99, 0.99]),
         "support": support},                                      # between two atoms
        {"next_probs": uniform, "returns": torch.tensor([25.0]), "discounts": torch.tensor([0.99]),
         "support": support},                                      # beyond v_max: clamped
        {"next_probs": uniform, "returns": torch.tensor([-25.0]), "discounts": torch.tensor([0.5]),
         "support": support},                                      # beyond v_min
    ]


@_catalogued
def check_c51_projection(project, cases: int = 50, seed=None) -> None:
    """`project(next_probs, returns, discounts, support)` -> (B, atoms): the target distribution of C51.

    The atoms T z_j = G + discount z_j, clamped to [v_min, v_max], split their probability between the two
    neighbouring support points in proportion to closeness; an atom that lands exactly on a support point
    gives it all of its mass. Compared within 1e-5 with `agents.rainbow.project_distribution`.
    """
    from ..agents.rainbow import project_distribution
    compare(project, project_distribution, _projection_cases, edge_cases=_projection_edges(), draws=cases,
            invariants=[_a_distribution_per_row], name="project", label="C51 projection (project)", seed=seed,
            rel_tol=1e-5, abs_tol=1e-6)


def _a_distribution_per_row(case, got) -> str:
    """Invariant of the projection: each row of the target is a distribution (mass 1, nothing negative)."""
    sums, notes = got.sum(-1), []
    row = int(np.argmax(np.abs(sums - 1)))
    if abs(sums[row] - 1) > 1e-4:
        notes.append(f"row {row} of your target sums to {sums[row]:.6g}: a projection moves probability, it never "
                     f"loses or adds any (every row sums to 1)")
    if got.min() < -1e-6:
        notes.append(f"your target holds a negative probability ({got.min():.4g})")
    return "; ".join(notes)


def _c51_with(*, clamp=True, exact=True, swapped=False, discounted=True, scaled=True, accumulate=True,
              nearest=False, next_atom=None):
    """A wrong C51 projection for the catalogue: Alg. 1 of Bellemare et al. with one piece changed."""
    def wrong(next_probs, returns, discounts, support):
        atoms = support.numel()
        v_min, v_max = float(support[0]), float(support[-1])
        dz = (v_max - v_min) / (atoms - 1)
        tz = returns[:, None] + (discounts[:, None] if discounted else 1.0) * support[None, :]
        if clamp:
            tz = tz.clamp(v_min, v_max)
        b = (tz - v_min) / (dz if scaled else 1.0)
        b = b.clamp(0, atoms - 1) if clamp else b
        lower, upper = (b.round(), b.round()) if nearest else (b.floor(), b.ceil())
        whole = exact
        if next_atom:  # u = l + 1 (then l == u never happens inside the support, and no l == u term is written)
            upper, whole = (lower + 1).clamp(max=atoms - 1) if next_atom == "clamped" else lower + 1, False
        w_lower = (upper - b) + ((lower == upper).to(b.dtype) if whole else 0)
        w_upper = b - lower
        if swapped:
            w_lower, w_upper = w_upper + ((lower == upper).to(b.dtype) if exact else 0), upper - b
        offset = (torch.arange(len(b)) * atoms)[:, None]
        target = torch.zeros(len(b) * atoms)
        for index, weight in ((lower, w_lower), (upper, w_upper)):
            flat_index, flat_mass = (index.long() + offset).flatten(), (next_probs * weight).flatten()
            if accumulate:
                target.index_add_(0, flat_index, flat_mass)
            else:
                target[flat_index] = flat_mass
        return target.view(len(b), atoms)
    return wrong


register_mistakes(check_c51_projection, "project", {
    "clamp T z = G + discount z to [v_min, v_max] first: atoms beyond the support belong on its end points":
        _c51_with(clamp=False),
    "when T z lands exactly on a support point, l == u and both weights (u - b, b - l) are 0: give that point "
    "the whole mass": _c51_with(exact=False),
    "the nearer support point gets more of the mass: l gets (u - b) and u gets (b - l), not the other way round":
        _c51_with(swapped=True),
    "T z = G + discount z: scale the support by the discount (gamma^n, or 0 at a terminal state)":
        _c51_with(discounted=False),
    "b = (T z - v_min) / delta_z is a position counted in atoms: divide by the spacing delta_z":
        _c51_with(scaled=False),
    "several atoms can land between the same two support points: accumulate their mass (index_add_), do not "
    "overwrite it": _c51_with(accumulate=False),
    "split each atom's mass between its two neighbours in proportion to closeness, not all to the nearest one":
        _c51_with(nearest=True),
    "u = l + 1, clamped to N - 1, loses the mass at v_max: there b = N - 1, so l = u = N - 1 and both weights "
    "(u - b, b - l) are 0; take u = ceil(b) and give l the whole mass when l == u":
        _c51_with(next_atom="clamped"),
    "u = l + 1 runs off the support at v_max (b = N - 1 gives u = N): take u = ceil(b) and give l the whole "
    "mass when l == u": _c51_with(next_atom="unclamped"),
})
