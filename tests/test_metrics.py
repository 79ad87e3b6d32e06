"""Tests of lsrl_lab.metrics against hand-worked values and the paper's tables (Eq. 2, appendix C)."""

import doctest
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from lsrl_lab import metrics
from lsrl_lab.metrics import (
    DEFAULT_SIGMAS,
    atari_games,
    atari_reference,
    domain_average,
    fluctuation,
    human_normalized_score,
    last_fraction_mean,
    rsi,
    rsi_table,
    sigma_sweep,
    welch_pvalues,
)

# Paper, GYMIC: Table rsi_variant (no log, = Ĉ/C_J) and Table 1 (log RSI, sigma = 0.2).
GYMIC_RATIOS = {"feature": 15152.0, "policy": 64.0, "info": 7210.0, "fix": 1000.0}
GYMIC_LOG_RSI = {"feature": 9.63, "policy": 4.16, "info": 8.88, "fix": 6.91}


# ---------------------------------------------------------------------------------------------- RSI


@pytest.mark.parametrize("crit", sorted(GYMIC_RATIOS))
def test_rsi_reproduces_gymic_row_log(crit):
    ratio = GYMIC_RATIOS[crit]
    # same ratio, two scales of the costs: only Ĉ/C matters
    assert round(rsi(13.0, 1.0, 13.0, ratio), 2) == GYMIC_LOG_RSI[crit]
    assert round(rsi(13.0, 7.0, 13.0, 7.0 * ratio), 2) == GYMIC_LOG_RSI[crit]


@pytest.mark.parametrize("crit", sorted(GYMIC_RATIOS))
def test_rsi_reproduces_gymic_row_nolog(crit):
    ratio = GYMIC_RATIOS[crit]
    assert rsi(13.0, 3.0, 13.0, 3.0 * ratio, log=False) == pytest.approx(ratio)


def test_visitation_gymic_log_zero_nolog_one():
    # Visitation switched slightly more often than None (ratio < 1) but kept the reward:
    # Table 1 gives 0.0, Table rsi_variant gives 1.
    assert rsi(13.0, 15300.0, 13.0, 15152.0) == 0.0
    assert rsi(13.0, 15300.0, 13.0, 15152.0, log=False) == 1.0


def test_nolog_variant_applies_the_indicator():
    # reward 9 < 0.8 * 13 = 10.4: the reward test fails, so 0 in both forms (not 1000 / not 1)
    assert rsi(9.0, 1.0, 13.0, 1000.0, log=False) == 0.0
    assert rsi(9.0, 1.0, 13.0, 1000.0, log=True) == 0.0
    # ... and a failing reward with no cost improvement is 0, below the 1 of a passing one
    assert rsi(9.0, 20000.0, 13.0, 15152.0, log=False) == 0.0


def test_ratio_below_one_gives_zero():
    assert rsi(20.0, 200.0, 10.0, 100.0) == 0.0
    assert rsi(20.0, 200.0, 10.0, 100.0, log=False) == 1.0
    assert rsi(20.0, 100.0, 10.0, 100.0) == 0.0  # ratio exactly 1


def test_sigma_threshold_positive_reward():
    # R̂ = 10, sigma = 0.2: need R > 8 (strict, as in Eq. 2)
    assert rsi(8.01, 1.0, 10.0, math.e**2) == pytest.approx(2.0)
    assert rsi(8.0, 1.0, 10.0, math.e**2) == 0.0
    assert rsi(7.99, 1.0, 10.0, math.e**2) == 0.0


def test_negative_reference_reward_uses_sign():
    # R̂ = -10, sigma = 0.2: threshold (1 + 0.2) * -10 = -12
    assert rsi(-11.9, 1.0, -10.0, 1000.0) == pytest.approx(math.log(1000.0))
    assert rsi(-12.0, 1.0, -10.0, 1000.0) == 0.0
    assert rsi(-12.1, 1.0, -10.0, 1000.0) == 0.0
    # sigma = 0: must beat R̂ itself
    assert rsi(-10.5, 1.0, -10.0, 1000.0, sigma=0.0) == 0.0
    assert rsi(-9.5, 1.0, -10.0, 1000.0, sigma=0.0) == pytest.approx(math.log(1000.0))


def test_zero_reference_reward_threshold_is_zero():
    assert rsi(0.1, 1.0, 0.0, 100.0) == pytest.approx(math.log(100.0))
    assert rsi(0.0, 1.0, 0.0, 100.0) == 0.0
    assert rsi(-0.1, 1.0, 0.0, 100.0, sigma=0.9) == 0.0


def test_zero_cost_is_floored_at_one_switch():
    assert rsi(13.0, 0.0, 13.0, 1000.0) == pytest.approx(math.log(1000.0))
    assert rsi(13.0, 0.0, 13.0, 1000.0) == rsi(13.0, 1.0, 13.0, 1000.0)
    assert rsi(13.0, 0.3, 13.0, 1000.0, log=False) == pytest.approx(1000.0)
    assert rsi(13.0, 5.0, 13.0, 0.0) == 0.0  # a reference that never switched: nothing to improve


@pytest.mark.parametrize("sigma", [-0.1, 1.0, 1.5, float("nan"), float("inf")])
def test_invalid_sigma_raises(sigma):
    with pytest.raises(ValueError, match="sigma"):
        rsi(13.0, 1.0, 13.0, 100.0, sigma=sigma)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(cost=-1.0), "cost"),
        (dict(ref_cost=-5.0), "ref_cost"),
        (dict(cost=float("nan")), "cost"),
        (dict(reward=float("nan")), "reward"),
        (dict(ref_reward="abc"), "ref_reward"),
    ],
)
def test_invalid_inputs_raise(kwargs, match):
    args = dict(reward=13.0, cost=1.0, ref_reward=13.0, ref_cost=100.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        rsi(**args)


# --------------------------------------------------------------------------------- tables and sweep

C_HAT = 1.0e6


def _gymic_results():
    """Rewards chosen to reproduce Table different_sigma's GYMIC block (None: R̂ = 13.0)."""
    return {
        "gymic": {
            "none": (13.0, C_HAT),
            "feature": (12.9, C_HAT / 15152.0),  # slightly below R̂: 0 at sigma = 0 only
            "policy": (13.2, C_HAT / 64.0),  # above R̂: 4.16 at every sigma
            "info": (12.95, C_HAT / 7210.0),  # slightly below R̂
            "visitation": (13.05, 1.01 * C_HAT),  # no cost improvement
            "fix": (13.1, C_HAT / 1000.0),
        }
    }


def test_rsi_table_gymic_table1_and_nolog():
    res = _gymic_results()
    tab = rsi_table(res)
    got = {c: round(v["average"], 2) for c, v in tab.items()}
    assert got == {"none": 0.0, "feature": 9.63, "policy": 4.16, "info": 8.88, "visitation": 0.0, "fix": 6.91}
    nolog = rsi_table(res, log=False)
    got = {c: round(v["average"]) for c, v in nolog.items() if c != "none"}
    assert got == {"feature": 15152, "policy": 64, "info": 7210, "visitation": 1, "fix": 1000}
    assert set(tab["feature"]["per_task"]) == {"gymic"}


def test_sigma_sweep_gymic_table_different_sigma():
    sweep = sigma_sweep(_gymic_results())
    assert list(sweep["feature"]) == list(DEFAULT_SIGMAS)
    assert len(DEFAULT_SIGMAS) == 10 and DEFAULT_SIGMAS[0] == 0.0 and DEFAULT_SIGMAS[-1] == 0.9
    at0 = {c: round(row[0.0], 2) for c, row in sweep.items()}
    assert at0 == {"none": 0.0, "feature": 0.0, "policy": 4.16, "info": 0.0, "visitation": 0.0, "fix": 6.91}
    for s in DEFAULT_SIGMAS[1:]:
        row = {c: round(sweep[c][s], 2) for c in sweep}
        assert row == {"none": 0.0, "feature": 9.63, "policy": 4.16, "info": 8.88, "visitation": 0.0, "fix": 6.91}


def test_rsi_table_domain_average_and_ref_cost_override():
    res = {
        "a": {"none": (100.0, 1000.0), "fix": (95.0, 10.0)},  # ratio 100, reward ok
        "b": {"none": (50.0, 1000.0), "fix": (30.0, 10.0)},  # reward drop 40% > 20%: 0
    }
    tab = rsi_table(res, reference="none")
    assert tab["fix"]["per_task"]["a"] == pytest.approx(math.log(100.0))
    assert tab["fix"]["per_task"]["b"] == 0.0
    assert tab["fix"]["average"] == pytest.approx(math.log(100.0) / 2)
    assert tab["none"]["average"] == 0.0
    # env-steps convention: Ĉ = K per task, reward reference unchanged
    over = rsi_table(res, ref_cost={"a": 4000.0, "b": 4000.0})
    assert over["fix"]["per_task"]["a"] == pytest.approx(math.log(400.0))
    assert over["fix"]["per_task"]["b"] == 0.0
    assert over["none"]["per_task"]["a"] == pytest.approx(math.log(4.0))
    assert rsi_table(res, sigma=0.5)["fix"]["per_task"]["b"] == pytest.approx(math.log(100.0))


def test_rsi_table_validation():
    res = {"a": {"none": (1.0, 10.0), "fix": (1.0, 1.0)}, "b": {"none": (1.0, 10.0)}}
    with pytest.raises(ValueError, match="lacks criteria"):
        rsi_table(res)
    with pytest.raises(ValueError, match="reference"):
        rsi_table({"a": {"fix": (1.0, 1.0)}})
    good = {"a": {"none": (1.0, 10.0), "fix": (1.0, 1.0)}}
    with pytest.raises(ValueError, match="ref_cost"):
        rsi_table(good, ref_cost={"b": 5.0})
    with pytest.raises(ValueError):
        rsi_table({})


def test_domain_average():
    assert domain_average({"a": 1.0, "b": 2.0, "c": 6.0}) == pytest.approx(3.0)
    assert domain_average([4.0, 8.0]) == pytest.approx(6.0)
    with pytest.raises(ValueError):
        domain_average({})


# ----------------------------------------------------------------------------- last_fraction_mean


def test_last_fraction_mean_hand_case():
    steps = [0, 25, 50, 75, 100]
    values = [1.0, 2.0, 3.0, 4.0, 5.0]
    assert last_fraction_mean(steps, values) == 5.0  # window (90, 100]
    assert last_fraction_mean(steps, values, fraction=0.3) == 4.5  # window (70, 100]: 75, 100
    assert last_fraction_mean(steps, values, fraction=0.25) == 5.0  # strict: 75 is not > 75
    assert last_fraction_mean(steps, values, fraction=1.0) == 3.5  # step 0 excluded
    # budget 200 but curve stops at 100: empty window (180, 200] -> latest point
    assert last_fraction_mean(steps, values, total_steps=200) == 5.0
    assert last_fraction_mean(steps, values, fraction=0.5, total_steps=160) == 5.0  # (80, 160]


def test_last_fraction_mean_unsorted_and_fallback_uses_latest_step():
    steps = [100, 0, 75, 50, 25]
    values = [5.0, 1.0, 4.0, 3.0, 2.0]
    assert last_fraction_mean(steps, values, fraction=0.3) == 4.5
    assert last_fraction_mean(steps, values, total_steps=1000) == 5.0  # latest step, not last element
    evals = np.arange(10_000, 1_000_001, 10_000)
    assert last_fraction_mean(evals, evals / 1000.0) == pytest.approx(np.mean(np.arange(910, 1001, 10)))


def test_last_fraction_mean_validation():
    with pytest.raises(ValueError):
        last_fraction_mean([1, 2], [1.0])
    with pytest.raises(ValueError):
        last_fraction_mean([], [])
    with pytest.raises(ValueError, match="fraction"):
        last_fraction_mean([1, 2], [1.0, 2.0], fraction=0.0)


# ------------------------------------------------------------------------------------------ Welch


def test_welch_pvalues_matrix_properties_and_scipy():
    rng = np.random.default_rng(0)
    costs = {
        "none": rng.normal(15000, 300, size=12),
        "visitation": rng.normal(14800, 600, size=7),
        "fix": rng.normal(1000, 5, size=12),
        "feature": rng.normal(2, 1, size=9),
    }
    names, p = welch_pvalues(costs)
    assert names == ["none", "visitation", "fix", "feature"]
    assert p.shape == (4, 4)
    np.testing.assert_array_equal(p, p.T)
    np.testing.assert_array_equal(np.diag(p), np.ones(4))
    assert np.all((p >= 0) & (p <= 1))
    expected = stats.ttest_ind(costs["none"], costs["visitation"], equal_var=False).pvalue
    assert p[0, 1] == pytest.approx(expected, rel=1e-12, abs=0)
    student = stats.ttest_ind(costs["none"], costs["visitation"], equal_var=True).pvalue
    assert expected != pytest.approx(student, rel=1e-3, abs=0)  # the pair tells Welch from Student
    far = stats.ttest_ind(costs["none"], costs["feature"], equal_var=False).pvalue
    assert p[3, 0] == pytest.approx(far, rel=1e-12, abs=0)
    assert p[0, 2] < 1e-6 and p[0, 1] > p[0, 2]


def test_welch_pvalues_constant_samples():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        names, p = welch_pvalues({"a": [5, 5, 5], "b": [5, 5, 5, 5], "c": [7, 7], "d": [4.0, 6.0, 5.0]})
    assert not np.any(np.isnan(p))
    assert p[0, 1] == 1.0  # same constant
    assert p[0, 2] == 0.0 and p[1, 2] == 0.0  # different constants
    # one constant sample against a varying one: an ordinary Welch test (t = 2 / sqrt(1/3), df = 2)
    assert p[2, 3] == pytest.approx(2 * stats.t.sf(2 / math.sqrt(1 / 3), df=2), rel=1e-12, abs=0)
    assert 0.0 < p[2, 3] < 1.0


def test_welch_pvalues_needs_two_runs():
    with pytest.raises(ValueError, match="at least 2"):
        welch_pvalues({"a": [1.0], "b": [1.0, 2.0]})


# --------------------------------------------------------------------------------------------- HNS


def test_hns_hand_values():
    # pong: random -17.95, human 15.46
    assert human_normalized_score("pong", 21.0) == pytest.approx((21.0 + 17.95) / (15.46 + 17.95))
    assert human_normalized_score("Pong", -17.95) == pytest.approx(0.0)
    # montezuma_revenge: random 25, human 4182 -- ALE CamelCase spelling
    assert human_normalized_score("MontezumaRevenge", 4182.0) == pytest.approx(1.0)
    assert human_normalized_score("montezuma_revenge", 25.0) == pytest.approx(0.0)
    # ms_pacman: random 197.80, human 15375.05 -> midpoint 7786.425 is 0.5
    assert human_normalized_score("MsPacman", 7786.425) == pytest.approx(0.5)
    # skiing: both references negative (random -15287.35, human -3686.58)
    assert human_normalized_score("skiing", -9486.965) == pytest.approx(0.5)
    arr = human_normalized_score("UpNDown", [707.2, 9896.1])
    np.testing.assert_allclose(arr, [0.0, 1.0])
    assert isinstance(human_normalized_score("alien", 1000), float)
    assert atari_reference("Pong") == (-17.95, 15.46) and atari_reference("ms_pacman") == (197.80, 15375.05)
    with pytest.raises(ValueError, match="unknown Atari game 'Pongg'"):
        atari_reference("Pongg")


def test_hns_summary_mean_and_median():
    # HNS: pong 1.0 (human), montezuma 0.0 (random), ms_pacman 0.5 -> mean .5, median .5;
    # with skiing at human (1.0) added: mean 2.5 / 4 = .625, median (.5 + 1) / 2 = .75
    scores = {"Pong": 15.46, "MontezumaRevenge": 25.0, "ms_pacman": 7786.425}
    out = metrics.hns_summary(scores)
    assert out["per_game"] == pytest.approx({"Pong": 1.0, "MontezumaRevenge": 0.0, "ms_pacman": 0.5})
    assert (out["mean"], out["median"]) == pytest.approx((0.5, 0.5))
    out = metrics.hns_summary({**scores, "skiing": -3686.58})
    assert (out["mean"], out["median"]) == pytest.approx((0.625, 0.75))
    with pytest.raises(ValueError, match="at least one"):
        metrics.hns_summary({})
    with pytest.raises(ValueError, match="finite"):
        metrics.hns_summary({"Pong": float("nan")})


def test_hns_unknown_game():
    with pytest.raises(ValueError, match="atari_games"):
        human_normalized_score("not_a_game", 1.0)


def test_atari_games_56_benchmark():
    games = atari_games()
    assert len(games) == 56 and len(set(games)) == 56
    assert "surround" not in games
    assert "montezuma_revenge" in games and "pong" in games
    everything = atari_games(benchmark_only=False)
    assert len(everything) == 57 and "surround" in everything
    # normalisation (lowercase, no underscores) keeps the names distinct
    assert len({g.replace("_", "") for g in everything}) == 57


def test_docstring_examples():
    failures, _ = doctest.testmod(metrics)
    assert failures == 0


def test_fluctuation_is_the_mean_absolute_change_between_evaluations():
    assert fluctuation([0.0, 10.0, 4.0, 4.0]) == pytest.approx((10 + 6 + 0) / 3)
    assert fluctuation([5.0, 5.0]) == 0.0
    assert fluctuation([1.0, -2.0]) == 3.0                       # a drop counts as much as a rise
    assert fluctuation(np.arange(10.0)) == fluctuation(np.arange(10.0) + 1e6)   # shift-invariant
    for bad in ([1.0], [[1.0, 2.0]], [1.0, np.nan]):
        with pytest.raises(ValueError):
            fluctuation(bad)


# --- uncertainty over runs: IQM and stratified bootstrap (beyond the paper) -------------------------

def test_iqm_is_scipys_quarter_trimmed_mean_and_drops_an_outlier():
    from scipy import stats
    for n in range(1, 12):
        x = np.random.default_rng(n).normal(size=n)
        assert metrics.iqm(x) == pytest.approx(stats.trim_mean(x, 0.25), abs=1e-12)
    assert metrics.iqm([1, 2, 3, 4, 5, 6, 7, 1000]) == pytest.approx(4.5)  # (3+4+5+6)/4
    with pytest.raises(ValueError):
        metrics.iqm([])


def test_bootstrap_by_hand():
    """One stratum [0, 10]: a resample's mean is 0, 5 or 10 with chances 1/4, 1/2, 1/4, so the central 95%
    spans [0, 10] and the central 40% is the single value 5; a constant stratum has no spread at all."""
    mean = lambda d: d["a"].mean()  # noqa: E731
    assert metrics.stratified_bootstrap({"a": [0.0, 10.0]}, mean, reps=4_000) == (5.0, 0.0, 10.0)
    assert metrics.stratified_bootstrap({"a": [0.0, 10.0]}, mean, reps=4_000, level=0.4) == (5.0, 5.0, 5.0)
    assert metrics.stratified_bootstrap({"a": [3.0, 3.0, 3.0]}, mean) == (3.0, 3.0, 3.0)
    # strata are resampled separately, each keeping its size: a difference of two constant strata is exact
    diff = lambda d: d["a"].mean() - d["b"].mean()  # noqa: E731
    assert metrics.stratified_bootstrap({"a": [5.0] * 3, "b": [2.0]}, diff) == (3.0, 3.0, 3.0)
    one = metrics.stratified_bootstrap({"a": [1.0, 2.0, 4.0]}, mean, seed=7)
    assert one == metrics.stratified_bootstrap({"a": [1.0, 2.0, 4.0]}, mean, seed=7)  # deterministic
    assert 1.0 <= one[1] < one[0] < one[2] <= 4.0
    with pytest.raises(ValueError, match="at least one run"):
        metrics.stratified_bootstrap({"a": []}, mean)
