"""Every catalogued wrong answer (lsrl_lab/checks/) fails its check with its own hint, on several seeds, and
a correct answer passes; a failure's printed seed replays it exactly (check_visitation included); the
public `checks.compare` names a mistake only when the student's outputs are that mistake's."""

import re

import pytest
import torch

from lsrl_lab import checks
from lsrl_lab.checks.ex03_visitation import _signs
from lsrl_lab.checks.ex09_truncation_hunt import _exact_values, _td_reference
from lsrl_lab.checks.ex10_frame_stack_hunt import _reference_leaks, _reference_stacks
from lsrl_lab.criteria.functional import batch_similarity, is_power_of
from lsrl_lab.metrics import rsi

SEEDS = (0, 1, 2)
FEW = {"check_info": 5, "check_visitation": 5}  # random streams for the slow stateful checks (the smoke notebooks' own)
CHECKS = {name: getattr(checks, name) for name in checks.MISTAKES}
CASES = [(CHECKS[name], answer, hint) for name, catalogue in checks.MISTAKES.items()
         for hint, answer in catalogue.items()]
EXERCISES = {"ex01": ["check_fix", "check_feature_similarity", "check_feature_criterion"], "ex02": ["check_rsi"],
             "ex03": ["check_visitation"], "ex04": ["check_info"],
             "ex05": ["check_silent_bug", "check_change_detector"], "ex06": ["check_c51_projection"],
             "ex07": ["check_tanh_log_prob"], "ex08": ["check_gaussian_kl"],
             "ex09": ["check_exact_values", "check_td_targets"], "ex10": ["check_frame_stacks", "check_leak_detector"]}


def test_every_check_has_a_catalogue_and_every_exercise_at_least_six_mistakes():
    shipped = {name for name in checks.__all__ if name.startswith("check_")}
    assert set(checks.MISTAKES) == shipped == {name for names in EXERCISES.values() for name in names}
    per_exercise = {ex: sum(len(checks.MISTAKES[name]) for name in names) for ex, names in EXERCISES.items()}
    assert all(n >= 6 for n in per_exercise.values()), per_exercise
    hints = [hint for _, _, hint in CASES]
    assert len(hints) == len(set(hints)), "two mistakes share a hint"


def test_the_docstring_tables_every_check_in_its_exercises_module():
    """lsrl_lab/checks/__init__.py's table names every shipped check (plus compare and plugged_in), each with
    the exercise whose module of lsrl_lab/checks/ holds it."""
    rows = dict(re.findall(r"^\| (\w+) \| ([\w ,]+) \|", checks.__doc__, re.M)[1:])  # [1:]: the header row
    public = {name for name in checks.__all__ if name.startswith("check_")} | {"compare", "plugged_in"}
    assert set(rows) == public, set(rows) ^ public
    for ex, names in EXERCISES.items():
        for name in names:
            assert rows[name] == ex and getattr(checks, name).__module__.startswith(f"lsrl_lab.checks.{ex}_"), name


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("check, answer, hint", CASES, ids=[h[:60] for _, _, h in CASES])
def test_a_catalogued_mistake_fails_with_its_own_hint(check, answer, hint, seed):
    cases = {"cases": FEW[check.__name__]} if check.__name__ in FEW else {}
    with pytest.raises(AssertionError) as failure:
        check(**answer, seed=seed, **cases)
    message = str(failure.value)
    assert f"known mistake: {hint}" in message, message
    assert message.count("known mistake:") == 1 and "internal error" not in message


def _similarity(f_dep, f_onl):
    return batch_similarity(f_dep, f_onl)


class _Counter:
    def __init__(self, A):
        self.A, self.counts = A, {}

    def visit(self, obs, action):
        key = (_signs(self.A, obs).tobytes(), int(action))
        self.counts[key] = self.counts.get(key, 0) + 1
        return is_power_of(self.counts[key], 2)


def _deploy(deployed, online):
    deployed.load_state_dict(online.state_dict())
    return deployed


def test_correct_answers_pass_every_check(capsys):
    checks.check_fix(lambda k, n: k % n == 0, seed=0)
    checks.check_feature_criterion(lambda sim, sigma_f: sim <= sigma_f, seed=0)
    checks.check_rsi(rsi, seed=0)
    checks.check_feature_similarity(_similarity, seed=0)
    checks.check_visitation(phi=_signs, is_switch_count=lambda n: n >= 1 and n & (n - 1) == 0,
                            counter=_Counter, seed=0)
    checks.check_silent_bug(_deploy, seed=0)
    from lsrl_lab.agents.rainbow import project_distribution
    from lsrl_lab.agents.sac import tanh_gaussian_log_prob
    from lsrl_lab.criteria.functional import gaussian_kl
    checks.check_c51_projection(project_distribution, seed=0)
    checks.check_tanh_log_prob(tanh_gaussian_log_prob, seed=0)
    checks.check_gaussian_kl(gaussian_kl, seed=0)
    checks.check_exact_values(_exact_values, seed=0)
    checks.check_td_targets(_td_reference, seed=0)
    checks.check_change_detector(lambda net: {k: t.clone() for k, t in net.state_dict().items()},
                                 lambda before, net: any(not torch.equal(t, net.state_dict()[k])
                                                         for k, t in before.items()), seed=0)
    checks.check_frame_stacks(_reference_stacks, seed=0)
    checks.check_leak_detector(_reference_leaks, seed=0)
    assert capsys.readouterr().out.count("✓") == 16


def test_check_info_insists_on_inclusive_doubling_where_ties_are_exact():
    strict = checks.MISTAKES["check_info"][next(h for h in checks.MISTAKES["check_info"] if "inclusive" in h)]
    for seed in range(5):
        with pytest.raises(AssertionError, match="dim=1"):
            checks.check_info(**strict, seed=seed, cases=3)


def test_check_visitations_printed_seed_replays_the_same_case():
    wrong = next(iter(a for h, a in checks.MISTAKES["check_visitation"].items() if "another action" in h))
    with pytest.raises(AssertionError) as first:
        checks.check_visitation(phi=_signs, **wrong)          # a fresh seed, printed with the failure
    message = str(first.value)
    seed = int(message.rsplit("seed=", 1)[1].rstrip(")"))
    with pytest.raises(AssertionError) as again:
        checks.check_visitation(phi=_signs, **wrong, seed=seed)
    assert str(again.value) == message


def test_compare_names_a_mistake_only_when_the_outputs_are_that_mistakes():
    def reference(x):
        return x * x

    mistakes = {"squares, not doubles": lambda x: 2 * x, "cubes": lambda x: x ** 3}
    draw = lambda rng: {"x": float(rng.integers(-5, 6))}  # noqa: E731
    with pytest.raises(AssertionError, match="known mistake: squares, not doubles"):
        checks.compare(lambda x: x + x, reference, draw, mistakes=mistakes, seed=0)
    with pytest.raises(AssertionError) as other:   # wrong, but like no catalogued mistake on every case
        checks.compare(lambda x: x * x if x > 0 else 0.0, reference, draw, mistakes=mistakes, seed=0)
    assert "known mistake" not in str(other.value) and "expected" in str(other.value)
    with pytest.raises(AssertionError) as crash:   # crashing on every case is a crash, whatever else crashes alike
        checks.compare(lambda y: y, reference, draw, mistakes={"renamed": lambda y: 2 * y}, seed=0)
    assert "known mistake" not in str(crash.value) and "raised TypeError" in str(crash.value)
    checks.compare(lambda x: x ** 2, reference, draw, edge_cases=[{"x": 0.0}, {"x": -1.5}], seed=0)


def test_compare_names_a_mistake_only_when_it_matches_on_every_seed():
    """An answer equal to a catalogued mistake on every case of the failing seed, but not on the next seed's
    cases, is told no mistake: one seed's draws are not enough to say which mistake was made."""
    import numpy as np

    def draw(rng):
        return {"x": float(rng.integers(0, 1000))}

    seen = [draw(rng)["x"] for rng in [np.random.default_rng(7)] for _ in range(5)]
    later = [draw(rng)["x"] for rng in [np.random.default_rng(8)] for _ in range(5)]
    odd = next(x for x in later if x not in seen)
    doubles = {"doubles, not squares": lambda x: 2 * x}
    with pytest.raises(AssertionError) as told:
        checks.compare(lambda x: 2 * x, lambda x: x * x, draw, draws=5, mistakes=doubles, seed=7)
    assert "known mistake: doubles, not squares" in str(told.value)
    with pytest.raises(AssertionError) as untold:
        checks.compare(lambda x: 2 * x if x != odd else -1.0, lambda x: x * x, draw, draws=5, mistakes=doubles, seed=7)
    assert "known mistake" not in str(untold.value) and "expected" in str(untold.value)


def test_compare_reports_a_stub_and_a_crash_as_before():
    def stub(x):
        raise NotImplementedError("Exercise: square x")

    with pytest.raises(AssertionError, match="is not implemented yet"):
        checks.compare(stub, lambda x: x * x, [{"x": 1.0}])
    with pytest.raises(AssertionError, match=r"f\(x=2.0\) raised ZeroDivisionError"):
        checks.compare(lambda x: 1 / (x - 2), lambda x: 1 / (x - 2) if x != 2 else 0.0, [{"x": 1.0}, {"x": 2.0}],
                       name="f")


def test_plugged_in_puts_the_library_function_back_even_after_an_error():
    from lsrl_lab.agents import rainbow
    original = rainbow.project_distribution
    with pytest.raises(ZeroDivisionError):
        with checks.plugged_in(rainbow, "project_distribution", lambda *a: 1 / 0):
            assert rainbow.project_distribution is not original
            rainbow.project_distribution()
    assert rainbow.project_distribution is original
