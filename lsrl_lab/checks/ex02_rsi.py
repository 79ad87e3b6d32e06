"""Exercise 2's check (`exercises/ex02_rsi.py`, solved in `solutions/`): RSI, the benchmark's score (Sec. 5.2,
Eq. 2), with its catalogue of known mistakes."""

from __future__ import annotations

import math

import numpy as np

from ..metrics import rsi as _ref_rsi
from .engine import _catalogued, compare, register_mistakes


@_catalogued
def check_rsi(rsi, cases: int = 200, seed=None) -> None:
    """RSI (Eq. 2): `rsi(reward, cost, ref_reward, ref_cost, sigma=0.2)`, natural log, strict reward test.

    Costs here are always >= 1 switch; rewards may be negative or zero.
    """
    # (reward, cost, ref_reward, ref_cost, sigma or None for the default)
    edge = [(13.0, 1.0, 13.0, 15152.0, None), (13.0, 1.0, 13.0, 64.0, None), (13.0, 1.0, 13.0, 7210.0, None),
            (13.0, 1.0, 13.0, 1000.0, None),                      # the paper's GYMIC row (Table 1)
            (9.0, 1.0, 13.0, 1000.0, None),                       # reward dropped by more than sigma
            (13.0, 2000.0, 13.0, 1000.0, None),                   # costlier than the reference: ratio < 1
            (13.0, 1000.0, 13.0, 1000.0, None),                   # no improvement: ln 1 = 0
            (7.5, 10.0, 10.0, 1000.0, 0.25),                      # exactly at the threshold: strict >
            (7.5000001, 10.0, 10.0, 1000.0, 0.25),
            (-110.0, 5.0, -100.0, 5000.0, None),                  # negative R^: threshold (1 + sigma) R^
            (-130.0, 5.0, -100.0, 5000.0, None),
            (-15.0, 3.0, -10.0, 300.0, 0.5), (-14.0, 3.0, -10.0, 300.0, 0.5),
            (0.0, 10.0, 0.0, 100.0, None), (0.5, 10.0, 0.0, 100.0, None), (-0.5, 10.0, 0.0, 100.0, None),
            (21.0, 50.0, 20.0, 50_000.0, 0.0), (20.0, 50.0, 20.0, 50_000.0, 0.0),
            (100.0, 1.0, 20.0, 2.5, 0.9), (8.5, 10.0, 10.0, 1000.0, None)]
    names = ("reward", "cost", "ref_reward", "ref_cost", "sigma")

    def case(values):
        return {k: v for k, v in zip(names, values) if v is not None}

    def draw(rng):
        ref_reward = float(rng.choice([-1, 1, 1])) * float(10 ** rng.uniform(-1, 3))
        if rng.random() < 0.05:
            ref_reward = 0.0
        reward = ref_reward * (1 + float(rng.uniform(-0.6, 0.6))) + float(rng.normal(0, 0.1))
        ref_cost = float(np.round(10 ** rng.uniform(0, 6)))
        cost = float(max(1.0, np.round(ref_cost * 10 ** rng.uniform(-5, 0.5))))
        sigma = None if rng.random() < 0.5 else float(rng.choice([0.0, 0.1, 0.2, 0.5, rng.uniform(0, 0.9)]))
        return case((reward, cost, ref_reward, ref_cost, sigma))

    compare(rsi, _ref_rsi, draw, edge_cases=[case(e) for e in edge], draws=cases, invariants=[_rsi_values],
            name="rsi", label="RSI (rsi)", seed=seed)


def _rsi_values(case, got) -> str:
    """Invariant of Eq. 2: an indicator times ln(max(C^/C, 1)), so RSI is 0 or that log, never negative."""
    top = math.log(max(case["ref_cost"] / case["cost"], 1.0))
    if got < 0:
        return "RSI is never negative: ln(max(C^/C, 1)) >= 0"
    if math.isclose(got, 0.0, abs_tol=1e-9) or math.isclose(got, top, rel_tol=1e-7, abs_tol=1e-9):
        return ""
    return (f"Eq. 2 is an indicator times ln(max(C^/C, 1)), so RSI is 0 or {top:.6g} here (costs are counts of "
            f"switches, C >= 1); yours is neither")


def _rsi_with(*, log=math.log, strict=True, signed=True, floor=True, inverted=False, indicator=True,
              threshold=None, default_sigma=0.2):
    """A wrong RSI for the catalogue: Eq. 2 with one of its pieces changed."""
    def wrong(reward, cost, ref_reward, ref_cost, sigma=default_sigma):
        bar = threshold(ref_reward, sigma) if threshold else \
            (1 - (float(np.sign(ref_reward)) if signed else 1.0) * sigma) * ref_reward
        passed = reward > bar if strict else reward >= bar
        ratio = cost / ref_cost if inverted else ref_cost / cost
        value = log(max(ratio, 1.0) if floor else ratio)
        return value if (passed or not indicator) else 0.0
    return wrong


register_mistakes(check_rsi, "rsi", {
    "Eq. 2 uses the natural log: math.log, not math.log10 (ln 15152 = 9.63)": _rsi_with(log=math.log10),
    "the reward test is strict: R > (1 - sign(R^) sigma) R^, and a reward exactly at the threshold fails":
        _rsi_with(strict=False),
    "with a negative R^ the threshold is (1 + sigma) R^: multiply sigma by sign(R^)": _rsi_with(signed=False),
    "RSI is never negative: ln(max(C^/C, 1)), so a criterion costlier than the reference scores 0":
        _rsi_with(floor=False),
    "the ratio is C^/C, the reference cost over the criterion's: fewer switches give a higher RSI":
        _rsi_with(inverted=True),
    "RSI is 0 when the reward drops by more than sigma: multiply by the indicator 1[R > (1 - sign(R^) sigma) R^]":
        _rsi_with(indicator=False),
    "the threshold is (1 - sign(R^) sigma) R^ (the reward may lose a fraction sigma), not sigma R^":
        _rsi_with(threshold=lambda r, s: s * r),
    "the paper's sigma_RSI is 0.2: keep it as the default": _rsi_with(default_sigma=0.1),
})
