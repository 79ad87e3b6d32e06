"""Helpers shared by the test modules (no test module imports another).

`expected_switches` is Alg. 1 with Eq. 1 applied to a criterion's candidate steps; `SWITCH_RULES` holds,
for each criterion, the check that a run's switch log follows that criterion's rule (protocol §1-§2);
`assert_same_run` compares two runs bit for bit.
"""

import os
import shutil
import textwrap

import numpy as np
import pytest
import torch

from lsrl_lab.criteria.functional import is_power_of


@pytest.fixture(scope="module")
def one_thread():
    """Tiny networks: extra threads only add synchronisation (and contention on a shared machine)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def expected_switches(candidate_steps, update_steps, total):
    """Alg. 1 with Eq. 1: a 'yes' is a switch only if an update happened since the last switch."""
    updates, out, pending = set(np.asarray(update_steps).tolist()), [], False
    candidates = set(int(k) for k in candidate_steps)
    for k in range(1, total + 1):
        pending |= k in updates
        if k in candidates and pending:
            out.append(k)
            pending = False
    return out


def episode_ends(result) -> set:
    """Env steps at which a training game ended (GYMIC, MuJoCo: every episode end)."""
    return set(result.episode_returns[:, 0].astype(int).tolist())


def trace_of(result) -> dict:
    return dict(zip(result.trace[:, 0].astype(int).tolist(), result.trace[:, 1].tolist()))


def assert_same_run(a, b):
    np.testing.assert_array_equal(a.switch_steps, b.switch_steps)
    np.testing.assert_array_equal(a.switch_forced, b.switch_forced)
    np.testing.assert_array_equal(a.switch_statistic, b.switch_statistic)
    np.testing.assert_array_equal(a.eval_curve, b.eval_curve)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    np.testing.assert_array_equal(a.trace, b.trace)


# --- each criterion's rule, checked on a run's switch log --------------------------------------------
# Every function takes the run and the env steps at which its agent learned.

def rule_none(r, updates):
    """One switch per learning step (Rainbow: per update; SAC: per burst of 50)."""
    np.testing.assert_array_equal(r.switch_steps, updates)
    assert not r.switch_forced.any() and len(r.trace) == 0


def rule_fix(r, updates):
    """A switch at each multiple of n that has an update since the previous switch."""
    n, total = r.config.criterion_params.get("n", 1000), r.config.total_steps
    assert r.switch_steps.tolist() == expected_switches(range(n, total + 1, n), updates, total)
    assert len(r.switch_steps) > 0 and len(r.trace) == 0


def rule_policy(r, updates):
    """Periodic checks every check_every env steps; a switch exactly where delta >= sigma_p."""
    crit, trace = r.config.make_criterion(), trace_of(r)
    assert trace and all(k % crit.check_every == 0 for k in trace) and all(v >= 0 for v in trace.values())
    if r.config.algo == "rainbow":
        assert all(v <= 1 for v in trace.values())                   # a mismatch ratio
    assert r.switch_steps.tolist() == [k for k in trace if trace[k] >= crit.sigma_p]
    assert not r.switch_forced.any()


def rule_feature(r, updates):
    """Checks only at resets, a switch where sim <= sigma_f, forced ones after force_interval without a reset."""
    crit, trace, ends = r.config.make_criterion(), trace_of(r), episode_ends(r)
    s = r.switch_steps
    checked, forced = s[~r.switch_forced], s[r.switch_forced]
    assert set(trace) <= ends
    assert set(checked.tolist()) == {k for k in trace if trace[k] <= crit.sigma_f}
    for k in forced:
        assert not ends & set(range(k - crit.force_interval + 1, k + 1))
    assert np.all(np.isnan(r.switch_statistic[r.switch_forced])) and len(s) > 0


def held_switches(candidate_steps, update_steps, total):
    """Like expected_switches, but a candidate with no update since the last switch waits for the next one."""
    updates, out, pending, wanted = set(np.asarray(update_steps).tolist()), [], False, False
    candidates = set(int(k) for k in candidate_steps)
    for k in range(1, total + 1):
        pending |= k in updates
        wanted |= k in candidates
        if wanted and pending:
            out.append(k)
            pending = wanted = False
    return out


def rule_visitation(r, updates):
    """A count at every env step from the first learning step; a switch where the count is a power of
    eta, held until the next update when none came since the last switch (the authors' code)."""
    trace, total = trace_of(r), r.config.total_steps
    assert list(trace) == list(range(int(updates[0]), total + 1))
    powers = [k for k, c in trace.items() if is_power_of(int(c), r.config.make_criterion().eta)]
    assert r.switch_steps.tolist() == held_switches(powers, updates, total) and len(r.switch_steps) > 0


def rule_info(r, updates):
    """Text form: a growth factor at every env step, a switch where it reaches 2 (with an update since).
    Authors' forms: a growth factor at each check only (a bucket's last timestep and episode ends, from the
    first update); a flag where it reaches 2, held until the next update in the rainbow form."""
    crit, trace, total = r.config.make_criterion(), trace_of(r), r.config.total_steps
    if crit.form == "text":
        assert list(trace) == list(range(1, total + 1))
        assert r.switch_steps.tolist() == expected_switches([k for k, g in trace.items() if g >= 2.0 - 1e-9],
                                                            updates, total)
        assert np.all(r.switch_statistic >= 2.0 - 1e-9) and not r.switch_forced.any()
        return
    ends, checks, h = episode_ends(r), [], 0
    first = int(updates[0])
    for k in range(1, total + 1):
        if k >= first and (k in ends or (h + 1) % crit.bucket == 0):
            checks.append(k)
        h = 0 if k in ends else h + 1
    assert list(trace) == checks
    flags = [k for k, g in trace.items() if g >= 2.0 - 1e-9]
    switches = (held_switches if crit.form == "rainbow" else expected_switches)(flags, updates, total)
    assert r.switch_steps.tolist() == switches and not r.switch_forced.any()


SWITCH_RULES = {"none": rule_none, "fix": rule_fix, "policy": rule_policy, "feature": rule_feature,
                "visitation": rule_visitation, "info": rule_info}


# --- the browser tests (test_browser, test_site) ---------------------------------------------------

def require_chromium() -> tuple[str, str]:
    """Debian's chromium and chromedriver. Missing: under CI (CI set, as .ci/run sets it) the test fails,
    never skips; on a user's machine it is skipped with the line that installs them."""
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver):
        missing = " and ".join(n for n, p in (("chromium", chromium), ("chromium-driver", driver)) if p is None)
        message = f"{missing} not found: apt-get install -y chromium chromium-driver (.ci/run does this)"
        if os.environ.get("CI"):
            pytest.fail(message, pytrace=False)
        pytest.skip(message)
    return chromium, driver


# A criterion file of a student's (tests/test_report.py, tests/test_capstone.py): the criterion lab's input.
TOY = textwrap.dedent('''
    from dataclasses import dataclass

    from lsrl_lab.criteria.base import Criterion, Decision, Threshold


    @dataclass
    class EveryN(Criterion):
        """Deploy every n-th env step: a toy seventh criterion."""

        name = "every_n"
        label = "Every-n"
        order = 6
        color = "#8c564b"
        threshold = Threshold("fixed")
        n: int = 250

        def decide(self, t):
            return Decision(t.step % self.n == 0)
''')
