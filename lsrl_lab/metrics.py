"""Evaluation metrics of the benchmark (paper Sec. 5.2, Eq. 2; Appendix C).

Everything here is a small pure function on already-collected numbers (numpy/scipy only):

* :func:`rsi` -- Reward-threshold Switching Improvement of one criterion on one task (Eq. 2), and the
  no-log variant of appendix C.1.
* :func:`rsi_table`, :func:`domain_average`, :func:`sigma_sweep` -- RSI per task and per criterion
  against a reference criterion, averaged over a domain's tasks (Table 1, Table ``rsi_variant``,
  Table ``different_sigma``).
* :func:`last_fraction_mean` -- "R is the mean evaluation return over the last 10% of training"
  (protocol §5).
* :func:`welch_pvalues` -- pairwise Welch t-tests on final switching costs (Sec. 5.2, protocol §5).
* :func:`iqm`, :func:`stratified_bootstrap` -- the interquartile mean and stratified-bootstrap confidence
  intervals over runs (Agarwal et al. 2021, the `rliable` library's method; beyond the paper).
* :func:`human_normalized_score`, :func:`atari_games` -- Atari human-normalised score with the table in
  ``lsrl_lab/data/atari_human_random.csv``.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import warnings
from importlib import resources
from typing import Callable, Hashable, Iterable, Mapping, Sequence

import numpy as np

from .names import name_key

__all__ = [
    "rsi",
    "rsi_table",
    "domain_average",
    "sigma_sweep",
    "DEFAULT_SIGMAS",
    "last_fraction_mean",
    "fluctuation",
    "atari_reference",
    "welch_pvalues",
    "iqm",
    "stratified_bootstrap",
    "human_normalized_score",
    "atari_games",
]

#: The sigma_RSI grid of appendix C.2 (Table ``different_sigma``).
DEFAULT_SIGMAS: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


# --------------------------------------------------------------------------------------------------
# RSI (Eq. 2) and its no-log variant (appendix C.1)
# --------------------------------------------------------------------------------------------------


def _finite(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def _check_sigma(sigma: float) -> float:
    s = _finite("sigma", sigma)
    if not 0.0 <= s < 1.0:
        raise ValueError(f"sigma (the reward tolerance sigma_RSI) must lie in [0, 1), got {sigma!r}")
    return s


def _switch_count(name: str, value: float) -> float:
    """A switching cost, validated and floored at one switch (see :func:`rsi`)."""
    c = _finite(name, value)
    if c < 0:
        raise ValueError(f"{name} is a switching cost (a count of switches) and cannot be negative, got {value!r}")
    return max(c, 1.0)


def rsi(
    reward: float,
    cost: float,
    ref_reward: float,
    ref_cost: float,
    sigma: float = 0.2,
    log: bool = True,
) -> float:
    r"""Reward-threshold Switching Improvement of a criterion J (paper Eq. 2).

    .. math::

        RSI(J) = \mathbb{1}\left[R_J > (1 - \mathrm{sign}(\hat R)\,\sigma)\,\hat R\right]
                 \cdot \ln\left(\max\left(\hat C / C_J,\ 1\right)\right)

    and, with ``log=False``, the variant of appendix C.1 that drops the logarithm but keeps the
    indicator: ``1[...] * max(Ĉ / C_J, 1)``.

    Args:
        reward: R_J, the criterion's mean evaluation return (last 10% of training, averaged over seeds;
            see :func:`last_fraction_mean`).
        cost: C_J, its final switching cost (Eq. 1), averaged over seeds.
        ref_reward: R̂, the reward of the reference run (unconstrained RL, "None"). May be negative:
            the ``sign(R̂)`` term makes the threshold ``(1 + σ)·R̂`` then, i.e. still "at most a
            fraction σ worse". For R̂ = 0 the threshold is 0 (``R_J > 0`` is required).
        ref_cost: Ĉ, the reference switching cost. Callers choose the convention (protocol §1):
            the measured cost of the None run, or the number of env steps after learning starts.
        sigma: σ_RSI in [0, 1), the maximum tolerated relative reward drop (paper: 0.2).
        log: natural log (Eq. 2, the paper's main metric) or the no-log variant (appendix C.1).

    Returns:
        The RSI as a float. Log form: 0 when the reward test fails *or* the cost did not improve.
        No-log form: 0 when the reward test fails, otherwise ``max(Ĉ/C_J, 1) >= 1``.

    Zero costs are floored at one switch, the indicator is strict, and the no-log form keeps it: the
    reasons (and what the paper's tables imply) are in docs/rsi.md.

    Examples:
        >>> round(rsi(13.0, 1.0, 13.0, 15152.0), 2)        # Table 1, GYMIC Feature
        9.63
        >>> rsi(13.0, 1.0, 13.0, 15152.0, log=False)       # Table rsi_variant, GYMIC Feature
        15152.0
        >>> rsi(9.0, 1.0, 13.0, 1000.0)                    # reward drop of 31% > sigma = 20%
        0.0
    """
    r = _finite("reward", reward)
    r_hat = _finite("ref_reward", ref_reward)
    s = _check_sigma(sigma)
    c = _switch_count("cost", cost)
    c_hat = _switch_count("ref_cost", ref_cost)

    threshold = (1.0 - float(np.sign(r_hat)) * s) * r_hat
    if not r > threshold:
        return 0.0
    ratio = max(c_hat / c, 1.0)
    return float(math.log(ratio)) if log else float(ratio)


# --------------------------------------------------------------------------------------------------
# Tables over a domain (Table 1, Table rsi_variant, Table different_sigma)
# --------------------------------------------------------------------------------------------------


def domain_average(values: Mapping[str, float] | Iterable[float]) -> float:
    """Mean of per-task values over a domain's tasks (how Table 1 averages RSI over tasks).

    Accepts a mapping task -> value (the values are averaged) or any iterable of numbers.
    Raises ``ValueError`` on an empty input.
    """
    vals = list(values.values()) if isinstance(values, Mapping) else list(values)
    if not vals:
        raise ValueError("domain_average needs at least one task value")
    return float(np.mean(np.asarray(vals, dtype=float)))


def rsi_table(
    results: Mapping[str, Mapping[str, tuple[float, float]]],
    reference: str = "none",
    sigma: float = 0.2,
    log: bool = True,
    ref_cost: Mapping[str, float] | None = None,
) -> dict[str, dict]:
    """RSI (Eq. 2) per task and criterion, and its domain average (Table 1).

    Args:
        results: ``{task: {criterion: (mean_reward, mean_cost)}}``, already averaged over seeds.
            Every task must contain the ``reference`` criterion and the same set of criteria (a
            domain average over different task sets would not be comparable; subset first).
        reference: name of the reference criterion; its entry gives R̂ and, unless overridden, Ĉ
            (the "none-run" convention of protocol §1).
        sigma: σ_RSI, see :func:`rsi`.
        log: Eq. 2 (True) or the appendix C.1 no-log variant (False).
        ref_cost: optional ``{task: Ĉ}`` overriding the reference cost of every task, e.g. the number
            of env steps after learning starts (the "env-steps" convention). If given it must
            name exactly the tasks of ``results``. R̂ still comes from the reference criterion.

    Returns:
        ``{criterion: {"per_task": {task: rsi}, "average": domain_average}}`` for every criterion,
        the reference included (its log RSI is 0 by construction).

    Example:
        >>> res = {"gymic": {"none": (13.0, 15152.0), "feature": (13.1, 1.0)}}
        >>> round(rsi_table(res)["feature"]["average"], 2)
        9.63
    """
    if not results:
        raise ValueError("results is empty: expected {task: {criterion: (mean_reward, mean_cost)}}")
    tasks = list(results)
    criteria = list(dict.fromkeys(c for t in tasks for c in results[t]))
    for t in tasks:
        if reference not in results[t]:
            raise ValueError(f"task {t!r} has no entry for the reference criterion {reference!r}")
        missing = [c for c in criteria if c not in results[t]]
        if missing:
            raise ValueError(f"task {t!r} lacks criteria {missing}; every task needs the same criteria")
    if ref_cost is not None:
        absent = [t for t in tasks if t not in ref_cost]
        extra = [t for t in ref_cost if t not in results]
        if absent or extra:
            raise ValueError(f"ref_cost must name exactly the tasks of results (missing {absent}, unknown {extra})")

    table: dict[str, dict] = {}
    for crit in criteria:
        per_task = {}
        for t in tasks:
            ref_r, ref_c = results[t][reference]
            c_hat = ref_cost[t] if ref_cost is not None else ref_c
            r, c = results[t][crit]
            per_task[t] = rsi(r, c, ref_r, c_hat, sigma=sigma, log=log)
        table[crit] = {"per_task": per_task, "average": domain_average(per_task)}
    return table


def sigma_sweep(
    results: Mapping[str, Mapping[str, tuple[float, float]]],
    sigmas: Sequence[float] = DEFAULT_SIGMAS,
    reference: str = "none",
    log: bool = True,
    ref_cost: Mapping[str, float] | None = None,
) -> dict[str, dict[float, float]]:
    """Domain-average RSI for each σ_RSI (appendix C.2, Table ``different_sigma``).

    Same inputs as :func:`rsi_table`. Returns ``{criterion: {sigma: domain_average_rsi}}``, i.e. one
    row of the paper's table per criterion, one column per σ.
    """
    out: dict[str, dict[float, float]] = {}
    for s in sigmas:
        table = rsi_table(results, reference=reference, sigma=s, log=log, ref_cost=ref_cost)
        for crit, entry in table.items():
            out.setdefault(crit, {})[float(s)] = entry["average"]
    return out


# --------------------------------------------------------------------------------------------------
# R: mean evaluation return over the last 10% of training
# --------------------------------------------------------------------------------------------------


def last_fraction_mean(
    steps: Sequence[float],
    values: Sequence[float],
    fraction: float = 0.1,
    total_steps: float | None = None,
) -> float:
    """Mean of the evaluation points in the last ``fraction`` of training (the R of Eq. 2).

    protocol §5: "R is the mean evaluation return over the last 10% of training". The window is the
    half-open interval ``((1 - fraction) * T, T']`` of env steps, with ``T = total_steps`` (the training
    budget) or ``max(steps)`` when ``total_steps`` is None; points are selected by ``step > (1 - fraction)
    * T`` (points past ``T`` are kept). The strict bound means evenly spaced evaluations at
    ``T/N, 2T/N, ..., T`` contribute exactly ``fraction * N`` points (e.g. eval every 10K over 1M steps:
    the 10 points 910K..1M), and an evaluation at step 0 never counts as "late". If no point falls in
    the window (sparse or truncated curves), the value at the latest step is returned instead.

    Args:
        steps: env step of each evaluation point (any order).
        values: evaluation return at each point (same length).
        fraction: size of the window as a fraction of the budget, in (0, 1].
        total_steps: the training budget K; None means ``max(steps)``.
    """
    st = np.asarray(steps, dtype=float)
    va = np.asarray(values, dtype=float)
    if st.ndim != 1 or va.ndim != 1 or st.shape != va.shape:
        raise ValueError(f"steps and values must be 1-D of equal length, got shapes {st.shape} and {va.shape}")
    if st.size == 0:
        raise ValueError("last_fraction_mean needs at least one evaluation point")
    if not (np.all(np.isfinite(st)) and np.all(np.isfinite(va))):
        raise ValueError("steps and values must be finite")
    f = _finite("fraction", fraction)
    if not 0.0 < f <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction!r}")
    total = float(st.max()) if total_steps is None else _finite("total_steps", total_steps)
    in_window = st > (1.0 - f) * total
    if not in_window.any():
        latest = np.flatnonzero(st == st.max())[-1]
        return float(va[latest])
    return float(va[in_window].mean())


def fluctuation(values: Sequence[float]) -> float:
    """Mean absolute change between consecutive evaluations, mean |R_{k+1} - R_k|, in return units.

    The paper judges "training fluctuations" by eye from its curves (Sec. 5.3, MuJoCo: the policy
    criterion "produces the most unstable training", FIX_n has "less training fluctuations"); this is
    the library's number for it (docs/protocol.md §5), not the paper's. It needs at least two points.
    """
    va = np.asarray(values, dtype=float)
    if va.ndim != 1 or va.size < 2:
        raise ValueError(f"fluctuation needs a 1-D curve of at least 2 evaluations, got shape {va.shape}")
    if not np.all(np.isfinite(va)):
        raise ValueError("values must be finite")
    return float(np.abs(np.diff(va)).mean())


# --------------------------------------------------------------------------------------------------
# Welch t-tests on switching costs
# --------------------------------------------------------------------------------------------------


def _welch_p(x: np.ndarray, y: np.ndarray) -> float:
    from scipy import stats  # here, not at the top: scipy.stats costs every training process ~2 s of import

    x_const = np.all(x == x[0])
    y_const = np.all(y == y[0])
    if x_const and y_const:
        # Both samples have zero variance: the t statistic is 0/0 (scipy returns NaN with a warning).
        # Identical constants cannot differ; two different constants differ with certainty.
        return 1.0 if x[0] == y[0] else 0.0
    with warnings.catch_warnings():
        if x_const or y_const:
            # scipy flags an exactly constant sample as "catastrophic cancellation"; its variance is
            # exactly 0 here, so the Welch statistic (which then uses only the other sample) is exact.
            warnings.filterwarnings("ignore", message="Precision loss occurred", category=RuntimeWarning)
        return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def welch_pvalues(costs: Mapping[str, Sequence[float]]) -> tuple[list[str], np.ndarray]:
    """Pairwise two-sample Welch t-test p-values on final switching costs (Sec. 5.2; protocol §5).

    The paper tests, for each pair of criteria, whether their switching costs differ, pooling "all the
    experiment trials across all the environments and seeds" of a domain. Pass that pool:

    Args:
        costs: ``{criterion: [final switching cost of each (task, seed) run]}``; each needs >= 2 runs.

    Returns:
        ``(names, P)`` with ``names`` the criteria in the mapping's order and ``P[i, j]`` the two-sided
        p-value of ``scipy.stats.ttest_ind(costs[names[i]], costs[names[j]], equal_var=False)``.
        ``P`` is symmetric with a unit diagonal.

    Constant samples: if *both* samples of a pair have zero variance the Welch statistic is 0/0;
    the p-value is then defined as 1.0 when the two constants are equal and 0.0 when they differ
    (no NaN, no warning). One constant sample against a varying one is an ordinary Welch test (the
    constant sample contributes zero variance; scipy's spurious precision-loss warning is silenced).
    """
    names = list(costs)
    samples = []
    for name in names:
        x = np.asarray(costs[name], dtype=float).ravel()
        if x.size < 2:
            raise ValueError(f"criterion {name!r} has {x.size} run(s); a t-test needs at least 2")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"criterion {name!r} has non-finite switching costs")
        samples.append(x)
    n = len(names)
    p = np.ones((n, n), dtype=float)
    for i in range(n):
        for j in range(i + 1, n):
            p[i, j] = p[j, i] = _welch_p(samples[i], samples[j])
    return names, p


# --------------------------------------------------------------------------------------------------
# Uncertainty over runs: the interquartile mean and stratified-bootstrap intervals (beyond the paper)
# --------------------------------------------------------------------------------------------------

def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the mean of the values left after dropping the lowest and highest
    ``floor(n / 4)`` (``scipy.stats.trim_mean(values, 0.25)``, as `rliable` computes it). Robust to one
    outlying run; with fewer than 4 runs nothing is dropped and it is the plain mean.

    >>> iqm([1.0, 2.0, 3.0, 100.0])
    2.5
    """
    x = np.sort(np.asarray(values, dtype=np.float64).ravel())
    if x.size == 0:
        raise ValueError("iqm of no values")
    cut = x.size // 4
    return float(x[cut:x.size - cut].mean())


def stratified_bootstrap(strata: Mapping[Hashable, Sequence], statistic: Callable[[dict], float],
                         reps: int = 2_000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """Point value and percentile confidence interval of `statistic` over runs, by stratified bootstrap.

    `strata` maps each stratum (a task x criterion) to its runs (any per-run records, e.g. (R, C) pairs);
    every replicate resamples each stratum's runs with replacement, keeping its size, and evaluates
    ``statistic({stratum: resampled runs})``. The interval holds the central `level` of the `reps`
    replicates (the percentile method, `rliable`'s default). Deterministic for a given `seed`. With 2-3
    runs per stratum an interval can only show the spread among those runs: read it as a range, not as
    a calibrated 95%.

    Returns:
        (statistic on the runs themselves, lower bound, upper bound).
    """
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    data = {k: np.asarray(v, dtype=np.float64) for k, v in strata.items()}
    if not data or any(len(v) == 0 for v in data.values()):
        raise ValueError("every stratum needs at least one run")
    rng = np.random.default_rng(seed)
    point = float(statistic(data))
    draws = np.empty(reps)
    for i in range(reps):
        draws[i] = statistic({k: v[rng.integers(0, len(v), len(v))] for k, v in data.items()})
    lo, hi = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2])
    return point, float(lo), float(hi)


# --------------------------------------------------------------------------------------------------
# Atari human-normalised score
# --------------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _atari_table() -> tuple[tuple[str, float, float, bool], ...]:
    text = resources.files("lsrl_lab").joinpath("data").joinpath("atari_human_random.csv").read_text(encoding="utf-8")
    rows = []
    for row in csv.DictReader(io.StringIO(text)):
        rows.append((row["game"], float(row["random"]), float(row["human"]), row["in_benchmark"].strip() == "1"))
    return tuple(rows)


@functools.lru_cache(maxsize=1)
def _atari_index() -> dict[str, tuple[float, float]]:
    return {name_key(g): (rnd, hum) for g, rnd, hum, _ in _atari_table()}


def atari_games(benchmark_only: bool = True) -> list[str]:
    """Atari game names as spelled in ``data/atari_human_random.csv`` (e.g. ``"montezuma_revenge"``).

    ``benchmark_only=True`` gives the paper's 56 games (the 57 of the table minus ``surround``, which
    atari-py did not support); ``False`` gives all 57.
    """
    return [g for g, _, _, in_bench in _atari_table() if in_bench or not benchmark_only]


def atari_reference(game: str) -> tuple[float, float]:
    """The game's (random, human) reference scores, from ``lsrl_lab/data/atari_human_random.csv``.

    ``game`` is matched case-insensitively with underscores ignored, so ``"montezuma_revenge"``,
    ``"MontezumaRevenge"`` (ALE spelling) and ``"Pong"`` all work. Unknown games raise ``ValueError``.
    """
    key = name_key(game)
    index = _atari_index()
    if key not in index:
        raise ValueError(
            f"unknown Atari game {game!r}; lsrl_lab.metrics.atari_games(benchmark_only=False) lists the known names"
        )
    return index[key]


def human_normalized_score(game: str, score):
    """Human-normalised score ``(score - random) / (human - random)`` (protocol §4), with the scores of
    :func:`atari_reference`. ``score`` may be a number (a float is returned) or array-like (an ndarray
    is returned). Unknown games raise ``ValueError``.
    """
    random_score, human_score = atari_reference(game)
    hns = (np.asarray(score, dtype=float) - random_score) / (human_score - random_score)
    return float(hns) if hns.ndim == 0 else hns


def hns_summary(scores: Mapping[str, float]) -> dict:
    """Human-normalised score per game and its mean and median across games (how Atari results are reported).

    ``scores`` maps a game (any spelling ``human_normalized_score`` accepts) to its raw score, e.g.
    the final reward R of a criterion on that game. Returns ``{"per_game": {game: hns}, "mean": ...,
    "median": ...}``. Raises ``ValueError`` on an empty mapping or an unknown game.
    """
    if not scores:
        raise ValueError("hns_summary needs at least one game")
    per_game = {game: human_normalized_score(game, _finite(f"score of {game}", s)) for game, s in scores.items()}
    values = np.fromiter(per_game.values(), dtype=float)
    return {"per_game": per_game, "mean": float(values.mean()), "median": float(np.median(values))}
