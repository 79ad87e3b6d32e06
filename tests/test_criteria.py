"""Tests of the switching criteria (paper Sec. 4, Alg. 2; protocol §2) with hand-worked values and fake agents."""

import math

import numpy as np
import pytest
import torch

from lsrl_lab import criteria
from lsrl_lab.criteria.base import Decision, StepInfo
from lsrl_lab.criteria.feature import Feature
from lsrl_lab.criteria.fix import Fix
from lsrl_lab.criteria.functional import (
    action_mismatch,
    batch_similarity,
    cosine_similarity,
    doubled,
    gaussian_kl,
    is_power_of,
    log_det_plus_identity,
    min_eigenvalue,
)
from lsrl_lab.criteria.info import Info
from lsrl_lab.criteria.none import NoneCriterion
from lsrl_lab.criteria.policy import Policy
from lsrl_lab.criteria.visitation import Visitation
from lsrl_lab.errors import LsrlError

E1, E2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])


def step(k, h=0, end=False, obs=None, action=0, updates=1):
    return StepInfo(step=k, h=h, episode_end=end, obs=np.zeros(4) if obs is None else obs, action=action,
                    updates_since_deploy=updates)


class FakeAgent:
    """Just what the criteria read (interface.CriterionView): recent states and the networks' raw outputs,
    with the policy outputs built so that a fraction `delta` of the greedy actions differ; call counts."""

    action_kind = "discrete"
    action_dim = 1
    obs_dim = 4

    def __init__(self, delta=0.0, feat_dep=None, feat_onl=None):
        self.delta = delta
        self.feat_dep = torch.tensor([[1.0, 0.0]]) if feat_dep is None else torch.as_tensor(feat_dep)
        self.feat_onl = self.feat_dep if feat_onl is None else torch.as_tensor(feat_onl)
        self.calls = 0

    def recent_states(self, batch_size, recent, rng):
        self.calls += 1
        self.last_request = (batch_size, recent)
        return torch.zeros(batch_size, 4)

    def outputs(self, network, states, layer):
        if layer != "policy":
            return {"deployed": self.feat_dep, "online": self.feat_onl}[network]
        q = torch.zeros(len(states), 2)
        q[:, 0] = 1.0                                  # the deployed net's greedy action: 0 everywhere
        if network == "online":
            differ = round(self.delta * len(states))   # the online net's: 1 on the first delta * B states
            q[:differ] = torch.tensor([0.0, 1.0])
        return q

    def action_vector(self, action):
        return np.array([float(action)])


def bound(crit, agent=None, seed=0):
    agent = agent or FakeAgent()
    crit.bind(agent, np.random.default_rng(seed))
    return crit, agent


# ================================================================================ functional maths


def test_cosine_similarity_hand_vectors():
    a = torch.tensor([[1.0, 0.0], [1.0, 1.0], [1.0, 0.0], [3.0, 4.0]])
    b = torch.tensor([[0.0, 1.0], [2.0, 2.0], [-1.0, 0.0], [4.0, 3.0]])
    # orthogonal 0; parallel 1; opposite -1; (3*4 + 4*3) / (5 * 5) = 24/25 = .96
    torch.testing.assert_close(cosine_similarity(a, b), torch.tensor([0.0, 1.0, -1.0, 0.96]))
    # sim(B) = mean = (0 + 1 - 1 + .96) / 4 = .24
    assert batch_similarity(a, b) == pytest.approx(0.24, abs=1e-6)


def test_cosine_similarity_zero_vectors():
    # zero vs non-zero: no direction -> 0; zero vs zero: identical -> 1; never nan
    a = torch.tensor([[0.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    b = torch.tensor([[1.0, 2.0], [0.0, 0.0], [0.0, 0.0]])
    out = cosine_similarity(a, b)
    torch.testing.assert_close(out, torch.tensor([0.0, 1.0, 0.0]))
    assert batch_similarity(a, b) == pytest.approx(1 / 3, abs=1e-6)


def test_action_mismatch():
    # 2 of 4 differ -> .5; identical -> 0; all differ -> 1
    assert action_mismatch([0, 1, 2, 3], [0, 1, 0, 0]) == 0.5
    assert action_mismatch(torch.tensor([4, 4]), torch.tensor([4, 4])) == 0.0
    assert action_mismatch([1, 2, 3], [0, 0, 0]) == 1.0
    with pytest.raises(ValueError):
        action_mismatch([0, 1], [0, 1, 2])
    with pytest.raises(ValueError):
        action_mismatch([], [])


def test_gaussian_kl_closed_form():
    # KL(N(m1, s1^2) || N(m2, s2^2)) = ln(s2/s1) + (s1^2 + (m1 - m2)^2) / (2 s2^2) - 1/2
    # (a) N(0, 1) || N(1, 2^2): ln 2 + (1 + 1) / 8 - .5 = ln 2 - .25 = .4431472
    # (b) N(1, .5^2) || N(0, 1): ln 2 + (.25 + 1) / 2 - .5 = ln 2 + .125 = .8181472
    mp, lsp = torch.tensor([0.0, 1.0]), torch.log(torch.tensor([1.0, 0.5]))
    mq, lsq = torch.tensor([1.0, 0.0]), torch.log(torch.tensor([2.0, 1.0]))
    torch.testing.assert_close(gaussian_kl(mp, lsp, mq, lsq),
                               torch.tensor([math.log(2) - 0.25, math.log(2) + 0.125]))
    # KL(p || p) = 0 for any p
    m, ls = torch.tensor([0.3, -2.0, 5.0]), torch.tensor([-1.0, 0.0, 0.7])
    torch.testing.assert_close(gaussian_kl(m, ls, m, ls), torch.zeros(3))
    # not symmetric: KL(N(1, 2^2) || N(0, 1)) = ln(1/2) + (4 + 1)/2 - .5 = 2 - ln 2 = 1.3068528
    assert float(gaussian_kl(torch.tensor(1.0), torch.tensor(math.log(2.0)), torch.tensor(0.0),
                             torch.tensor(0.0))) == pytest.approx(2 - math.log(2), abs=1e-6)


def test_is_power_of():
    assert [c for c in range(-2, 70) if is_power_of(c)] == [1, 2, 4, 8, 16, 32, 64]
    assert [c for c in range(-2, 90) if is_power_of(c, 3)] == [1, 3, 9, 27, 81]
    assert is_power_of(2 ** 40)
    assert not is_power_of(2 ** 40 + 1)
    assert not is_power_of(12) and not is_power_of(6, 3) and not is_power_of(18, 3)


def test_min_eigenvalue_and_log_det():
    # [[2, 1], [1, 2]] has eigenvalues 1 and 3
    assert min_eigenvalue(np.array([[2.0, 1.0], [1.0, 2.0]])) == pytest.approx(1.0)
    # log det(diag(1, 3) + I) = ln(2 * 4) = ln 8
    assert log_det_plus_identity(np.diag([1.0, 3.0])) == pytest.approx(math.log(8.0))


def test_doubled_min_eig_inclusive():
    assert doubled(2.0, 1.0, "min_eig")       # exactly 2 x reference: inclusive
    assert not doubled(1.999, 1.0, "min_eig")
    assert doubled(0.5, 0.25, "min_eig")


def test_doubled_det_inclusive_at_exact_doubling():
    """det 4 -> 8 is an exact doubling and must count (protocol §2: log det rises by >= ln 2), although
    ln 8 - ln 4 rounds to 0.6931471805599452 < ln 2 = 0.6931471805599453: the rule's tolerance absorbs it."""
    assert doubled(math.log(3.0), math.log(1.0), "det")      # well past: fine
    assert not doubled(math.log(7.9), math.log(4.0), "det")
    assert doubled(math.log(8.0), math.log(4.0), "det")      # exact doubling


# ===================================================================================== None / FIX


def test_fix_fires_exactly_at_multiples_of_n():
    crit, _ = bound(Fix(n=5))
    fired = [k for k in range(1, 31) if crit.decide(step(k)).switch]
    assert fired == [5, 10, 15, 20, 25, 30]
    crit, _ = bound(Fix(n=1))
    assert all(crit.decide(step(k)).switch for k in range(1, 10))


def test_none_always_switches():
    crit, _ = bound(NoneCriterion())
    for k in range(1, 50):
        d = crit.decide(step(k, h=k % 7, end=k % 7 == 0, updates=k % 3))
        assert d.switch and d.statistic is None and not d.forced


# ================================================================================ visitation


def test_visitation_switches_at_1_2_4_8_16_visits():
    crit, _ = bound(Visitation())
    x = np.arange(4.0)
    decisions = [crit.decide(step(k, obs=x, action=3)) for k in range(1, 21)]
    assert [k for k, d in enumerate(decisions, 1) if d.switch] == [1, 2, 4, 8, 16]
    assert [d.statistic for d in decisions] == [float(c) for c in range(1, 21)]  # count after incrementing
    # a new action in the same state is a new pair: count 1 -> switch
    d = crit.decide(step(21, obs=x, action=4))
    assert d.switch and d.statistic == 1.0
    d = crit.decide(step(22, obs=x, action=3))  # back to the old pair: 21st visit, not a power of 2
    assert not d.switch and d.statistic == 21.0


def test_visitation_counts_from_the_first_learning_step():
    crit, _ = bound(Visitation())
    for k in range(1, 4):                        # warm-up: no update yet, nothing counted
        assert crit.decide(step(k, updates=0)) == Decision(False)
    d = crit.decide(step(4, updates=1))          # the first update: the first count
    assert d.switch and d.statistic == 1.0
    every, _ = bound(Visitation(warmup_counts=True))
    assert [every.decide(step(k, updates=0)).statistic for k in (1, 2, 3)] == [1.0, 2.0, 3.0]


def test_visitation_holds_a_trigger_until_the_next_update():
    crit, _ = bound(Visitation())
    assert crit.decide(step(1, updates=1)).switch          # count 1, an update since the last deployment
    held = crit.decide(step(2, updates=0))                 # count 2 (a power) right after the deployment
    assert not held.switch and held.statistic == 2.0
    assert not crit.decide(step(3, updates=0)).switch      # count 3: still waiting for an update
    assert crit.decide(step(4, updates=1)).switch          # count 4 (a power too): fires, the hold is spent
    assert [crit.decide(step(k, updates=1)).switch for k in (5, 6, 7)] == [False] * 3
    assert not crit.decide(step(8, updates=0)).switch      # count 8, no update since the last deployment: held
    assert crit.decide(step(9, updates=1)).switch          # count 9 is no power: the held trigger fires
    dropped, _ = bound(Visitation(hold=False))
    assert dropped.decide(step(1, updates=1)).switch
    assert dropped.decide(step(2, updates=0)).switch        # asked, but Eq. 1 ignores it: no update since
    assert not dropped.decide(step(3, updates=1)).switch    # ... and it is not carried to the next update


def test_visitation_eta_3():
    crit, _ = bound(Visitation(eta=3))
    x = np.ones(4)
    fired = [k for k in range(1, 30) if crit.decide(step(k, obs=x, action=0)).switch]
    assert fired == [1, 3, 9, 27]


def test_visitation_counts_hashed_states():
    # x and 2x have the same signs of A x, so they share a hash bucket; -x has the opposite signs
    crit, _ = bound(Visitation())
    x = np.array([0.3, -1.0, 2.0, 0.5])
    assert crit.decide(step(1, obs=x)).statistic == 1.0
    assert crit.decide(step(2, obs=2 * x)).statistic == 2.0
    assert crit.decide(step(3, obs=-x)).statistic == 1.0


def test_visitation_continuous_hashes_state_and_action_jointly():
    agent = FakeAgent()
    agent.action_kind, agent.action_dim = "continuous", 2
    crit, _ = bound(Visitation(), agent)
    assert crit.hash.input_dim == 4 + 2
    # [x; a] and [2x; 2a] have the same signs of A [x; a]; [-x; -a] the opposite ones
    x, a = np.array([0.3, -1.0, 2.0, 0.5]), np.array([0.5, -0.2])
    assert crit.decide(step(1, obs=x, action=a)).statistic == 1.0
    assert crit.decide(step(2, obs=2 * x, action=2 * a)).statistic == 2.0
    assert crit.decide(step(3, obs=-x, action=-a)).statistic == 1.0


# ====================================================================================== info


def info(**kw):
    c = Info(form="text", **kw)   # the paper text's form (tests/test_info_forms.py has the authors')
    c.reset_matrices(2)
    return c


def test_info_same_direction_never_doubles():
    # lam = 1, psi = e1 every time: Lambda = diag(1 + j, 1) -> lambda_min stays 1 = reference: never 2 x
    c = info()
    for _ in range(50):
        d = c.observe_psi(0, E1)
        assert not d.switch
        assert d.statistic == pytest.approx(1.0)


def test_info_alternating_doubles_at_2_6_14_with_real_switches():
    # lam = 1, psi = e1, e2, e1, e2, ... at h = 0, on_switch after each switch:
    # v1 e1 diag(2,1) min 1, ref 1 -> 1.0 | v2 e2 diag(2,2) min 2 >= 2 x 1 -> SWITCH (growth 2)
    # ref becomes 2 lazily: v3 diag(3,2) 2 (1.0) | v4 (3,3) 1.5 | v5 (4,3) 1.5 | v6 (4,4) 4 >= 4 -> SWITCH
    # ref 4: (5,4) (5,5) (6,5) (6,6) (7,6) (7,7) (8,7) | v14 (8,8) 8 >= 8 -> SWITCH
    c = info()
    fired, growth = [], []
    for v in range(1, 17):
        d = c.observe_psi(0, E1 if v % 2 else E2)
        growth.append(d.statistic)
        if d.switch:
            fired.append(v)
            c.on_switch(v)
    assert fired == [2, 6, 14]
    np.testing.assert_allclose(growth[:8], [1, 2, 1, 1.5, 1.5, 2, 1, 1.25])


def test_info_reference_moves_only_after_on_switch_and_lazily():
    c = info()
    c.observe_psi(0, E1)
    assert c.observe_psi(0, E2).switch          # diag(2, 2): 2 >= 2 x 1
    # no real switch (no on_switch): the reference stays 1, so the next visit still says switch
    d = c.observe_psi(0, E1)                    # diag(3, 2): 2 >= 2 x 1
    assert d.switch and d.statistic == pytest.approx(2.0)
    assert c.reference[0] == pytest.approx(1.0)
    c.on_switch(10)
    assert c.reference[0] == pytest.approx(1.0)  # lazy: untouched until h = 0 is visited again
    c.observe_psi(5, E1)                         # visiting another h does not touch h = 0 either
    assert c.reference[0] == pytest.approx(1.0)
    c.on_switch(11)                              # two switches since h = 0's last visit: same value
    d = c.observe_psi(0, E2)                     # reference <- value at last visit = 2; diag(3, 3): 3/2
    assert c.reference[0] == pytest.approx(2.0)
    assert not d.switch and d.statistic == pytest.approx(1.5)


def test_info_reference_is_value_at_the_switch_not_later():
    # h = 0 visited after a switch: the reference is set once, and later visits before the next
    # switch keep it
    c = info()
    c.observe_psi(0, E1)
    c.observe_psi(0, E2)                    # diag(2,2), value 2
    c.on_switch(1)
    c.observe_psi(0, E1)                    # ref <- 2; diag(3,2) 2
    c.observe_psi(0, E2)                    # diag(3,3) 3, ref still 2
    d = c.observe_psi(0, E1)                # diag(4,3) 3: 3/2, no switch
    assert c.reference[0] == pytest.approx(2.0)
    assert not d.switch and d.statistic == pytest.approx(1.5)


def test_info_never_visited_h_gets_reference_lam():
    # lam = .5: after several switches, h = 7's first visit starts from Lambda = .5 I, reference .5:
    # e1 -> diag(1.5, .5): .5/.5 = 1 | e2 -> diag(1.5, 1.5): 1.5 >= 2 x .5 -> SWITCH, growth 3
    c = info(lam=0.5)
    for v in range(6):
        c.observe_psi(0, E1 if v % 2 else E2)
        c.on_switch(v)
    d = c.observe_psi(7, E1)
    assert c.reference[7] == pytest.approx(0.5)
    assert not d.switch and d.statistic == pytest.approx(1.0)
    d = c.observe_psi(7, E2)
    assert d.switch and d.statistic == pytest.approx(3.0)


def test_info_det_statistic():
    # statistic = log det(G + I), G = sum psi psi^T (the authors' form: no lambda); psi = sqrt(3) e1:
    # start det(I) = 1 | v1 diag(4, 1), det 4: 4/1 = 4 >= 2 -> SWITCH
    # ref 4 | v2 diag(7, 1) 7: 1.75 | v3 diag(10, 1) 10: 2.5 -> SWITCH
    c = info(statistic="det")
    psi = math.sqrt(3.0) * E1
    fired, growth = [], []
    for v in range(1, 4):
        d = c.observe_psi(0, psi)
        growth.append(d.statistic)
        if d.switch:
            fired.append(v)
            c.on_switch(v)
    assert fired == [1, 3]
    np.testing.assert_allclose(growth, [4.0, 1.75, 2.5], rtol=1e-9)
    # lambda belongs to the min-eigenvalue form only: the det form is the same for every lam
    other = info(statistic="det", lam=5.0)
    assert other.observe_psi(0, psi).statistic == pytest.approx(4.0)
    # a single e1 never doubles the min eigenvalue, but it does raise the determinant
    assert info(statistic="min_eig").observe_psi(0, psi).statistic == pytest.approx(1.0)


def test_info_det_exact_doubling_switches():
    """psi = e1 at every visit: det(G + I) = 1 + n after n visits. The references after each switch are
    2 and 4, and det 8 against 4 is an exact doubling that the inclusive rule must count although
    ln 8 - ln 4 < ln 2 by one ulp."""
    c = info(statistic="det")
    fired = []
    for v in range(1, 8):
        if c.observe_psi(0, E1).switch:
            fired.append(v)
            c.on_switch(v)
    assert fired == [1, 3, 7]


def test_info_bucket_10_shares_matrices():
    # bucket 10: h = 3 and h = 7 both use Lambda_0; e1 then e2 -> diag(2, 2): SWITCH at the second
    c = info(bucket=10)
    assert not c.observe_psi(3, E1).switch
    assert c.observe_psi(7, E2).switch
    assert set(c.matrices) == {0}
    d = c.observe_psi(10, E1)                # h = 10 opens bucket 1, fresh from lam I
    assert set(c.matrices) == {0, 1} and d.statistic == pytest.approx(1.0)
    # with bucket 1, h = 3 and h = 7 are separate: neither doubles
    c = info()
    assert not c.observe_psi(3, E1).switch and not c.observe_psi(7, E2).switch


def test_info_new_bucket_switch_option():
    c = info(new_bucket_switch=True)
    assert c.observe_psi(0, E1).switch       # first visit of h = 0 (growth 1, but a new bucket)
    assert not c.observe_psi(0, E1).switch   # not new any more, growth 1
    assert c.observe_psi(1, E1).switch       # h = 1 is new
    c = info()
    assert not c.observe_psi(0, E1).switch   # the paper's rule: a new h alone is no reason


def test_info_decide_uses_psi_of_obs_and_action():
    # through an agent: psi = [sign(A x), a]; dim = hash_dim + 1
    crit, _ = bound(Info(form="text", hash_dim=3))
    assert crit.dim == 4
    x = np.array([1.0, -2.0, 0.5, 3.0])
    psi = crit.psi(x, 2)
    np.testing.assert_array_equal(np.abs(psi[:3]), np.ones(3))
    assert psi[3] == 2.0
    d = crit.decide(step(1, h=4, obs=x, action=2))
    np.testing.assert_allclose(crit.matrices[4], np.eye(4) + np.outer(psi, psi))
    assert d.statistic == pytest.approx(1.0)


# ===================================================================== policy / feature schedules


def test_periodic_checks_every_check_every():
    agent = FakeAgent(delta=0.9)
    crit, _ = bound(Policy(check="periodic", check_every=32, batch_size=7, recent=50), agent)
    decisions = {k: crit.decide(step(k, end=k % 10 == 0)) for k in range(1, 101)}
    checked = [k for k, d in decisions.items() if d.statistic is not None]
    assert checked == [32, 64, 96]
    assert agent.calls == 3 and agent.last_request == (7, 50)
    assert all(decisions[k].switch for k in checked)
    assert not any(d.switch for k, d in decisions.items() if k not in checked)


def test_reset_mode_checks_only_at_episode_ends():
    agent = FakeAgent(delta=0.9)
    crit, _ = bound(Policy(check="reset", force_interval=0), agent)
    ends = {5, 17, 40, 41}
    checked = [k for k in range(1, 101) if crit.decide(step(k, end=k in ends)).statistic is not None]
    assert checked == [5, 17, 40, 41]
    assert agent.calls == 4


def test_forced_deployment_after_force_interval_without_a_check():
    # one reset at step 30 (a check); then none: forced at 30 + 50 = 80, 130, 180 (no statistic)
    agent = FakeAgent(feat_dep=[[1.0, 0.0]], feat_onl=[[1.0, 0.0]])  # sim 1 > sigma_f: checks never switch
    crit, _ = bound(Feature(check="reset", force_interval=50), agent)
    out = {k: crit.decide(step(k, end=k == 30)) for k in range(1, 201)}
    assert [k for k, d in out.items() if d.switch] == [80, 130, 180]
    assert all(out[k].forced and out[k].statistic is None for k in (80, 130, 180))
    assert out[30].statistic is not None and not out[30].switch and not out[30].forced
    assert agent.calls == 1  # forced deployments compute nothing


def test_force_counts_from_the_start_and_zero_disables():
    crit, _ = bound(Feature(check="reset", force_interval=50))
    assert [k for k in range(1, 120) if crit.decide(step(k)).switch] == [50, 100]
    crit, _ = bound(Feature(check="reset", force_interval=0))
    assert not any(crit.decide(step(k)).switch for k in range(1, 500))


def test_periodic_mode_is_never_forced():
    crit, _ = bound(Feature(check="periodic", check_every=1000, force_interval=10))
    assert not any(crit.decide(step(k)).forced for k in range(1, 200))


def test_no_computation_without_updates_since_deploy():
    agent = FakeAgent(delta=1.0)
    crit, _ = bound(Policy(check_every=4, force_interval=7), agent)
    for k in range(1, 41):
        d = crit.decide(step(k, updates=0))
        assert d == Decision(False)  # due every 4 steps, but the networks are equal
    assert agent.calls == 0
    # a check with no updates still counts as a check for the force clock (reset mode)
    crit, agent = bound(Feature(check="reset", force_interval=10))
    crit.decide(step(8, end=True, updates=0))
    assert agent.calls == 0
    assert [k for k in range(9, 30) if crit.decide(step(k)).switch] == [18, 28]


def test_policy_threshold_inclusive():
    # delta = sigma_p exactly -> switch (paper >=); just below -> no
    crit, _ = bound(Policy(sigma_p=0.5, check_every=1), FakeAgent(delta=0.5))
    d = crit.decide(step(1))
    assert d.switch and d.statistic == 0.5
    crit, _ = bound(Policy(sigma_p=0.5, check_every=1, batch_size=10_000), FakeAgent(delta=0.4999))
    assert not crit.decide(step(1)).switch


def test_feature_threshold_inclusive():
    # rows: [1,0].[1,0] -> 1; [0,1].[1,0] -> 0: sim(B) = .5 exactly
    agent = FakeAgent(feat_dep=[[1.0, 0.0], [0.0, 1.0]], feat_onl=[[1.0, 0.0], [1.0, 0.0]])
    crit, _ = bound(Feature(sigma_f=0.5, check="periodic", check_every=1), agent)
    d = crit.decide(step(1))
    assert d.statistic == 0.5 and d.switch          # <= sigma_f
    crit, _ = bound(Feature(sigma_f=0.49, check="periodic", check_every=1), agent)
    assert not crit.decide(step(1)).switch


def test_policy_sigma_p_above_one_rejected_for_discrete_agents():
    with pytest.raises(LsrlError, match="sigma_p"):
        bound(Policy(sigma_p=1.5))
    agent = FakeAgent()
    agent.action_kind = "continuous"
    bound(Policy(sigma_p=1.5), agent)  # a KL threshold for continuous actions is fine


# ======================================================================================= registry


def test_registry_names_in_paper_order():
    assert criteria.available() == ["none", "fix", "policy", "feature", "visitation", "info"]


def test_registry_make_and_errors():
    assert criteria.make("feature", sigma_f=0.9).sigma_f == 0.9
    with pytest.raises(LsrlError, match=r"unknown criterion .bogus. \(choose one of none, fix, policy"):
        criteria.make("bogus")
    with pytest.raises(LsrlError) as e:
        criteria.make("fix", sigma_f=0.9)
    assert "no parameter 'sigma_f'" in str(e.value) and "its parameters are: n" in str(e.value)
    assert criteria.parameters("fix") == {"n": 1000}


@pytest.mark.parametrize("name,params,match", [
    ("feature", dict(sigma_f=1.01), "sigma_f"),
    ("feature", dict(sigma_f=-0.01), "sigma_f"),
    ("feature", dict(layer="logits"), "layer"),
    ("feature", dict(force_interval=-1), "force_interval"),
    ("policy", dict(check="sometimes"), "check"),
    ("policy", dict(check_every=0), "check_every"),
    ("policy", dict(sigma_p=-0.1), "sigma_p"),
    ("fix", dict(n=0), "n must be"),
    ("fix", dict(n=-3), "n must be"),
    ("visitation", dict(eta=1), "eta"),
    ("visitation", dict(eta=2.5), "eta"),
    ("visitation", dict(hash_dim=64), "hash_dim"),
    ("info", dict(statistic="trace"), "statistic"),
    ("info", dict(bucket=0), "bucket"),
    ("info", dict(lam=-1.0), "lam"),
])
def test_criterion_parameter_ranges(name, params, match):
    with pytest.raises(LsrlError, match=match):
        criteria.make(name, **params)


def test_sigma_f_bounds_are_inclusive():
    criteria.make("feature", sigma_f=0.0)
    criteria.make("feature", sigma_f=1.0)
