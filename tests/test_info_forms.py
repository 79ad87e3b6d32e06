"""The info criterion's three forms, worked by hand (docs/protocol.md §2, paper Sec. 4.4 / Alg. 2).

"rainbow" (GYMIC, Atari default) and "sac" (MuJoCo default) are the authors' released code: buckets of
10 timesteps, no lambda I, raw projections, per-bucket references stored at each flag, a flag on a
missing or zero reference. "text" is the paper's text (lambda = 1, signed phi, one matrix per timestep,
references at the last switch). psi is fed directly with `observe_step`, except in the run tests.
"""

import numpy as np
import pytest

import lsrl_lab
from conftest import SWITCH_RULES
from lsrl_lab import checkpoint
from lsrl_lab.criteria import StepInfo
from lsrl_lab.criteria.functional import bucket_check_due, doubled, growth, min_eigenvalue
from lsrl_lab.criteria.info import Info
from lsrl_lab.errors import LsrlError

E1, E2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])


def info(form, dim=2, **kw):
    c = Info(form=form, **kw)
    c.reset_matrices(dim)
    return c


def at(h, end=False, updates=1, k=0):
    """StepInfo at episode timestep h (updates: gradient updates since the last deployment)."""
    return StepInfo(step=k, h=h, episode_end=end, obs=None, action=0, updates_since_deploy=updates)


def episode(c, psis, updates=1, end=True):
    """Feed one episode, psi number h at timestep h; the decisions."""
    return [c.observe_step(at(h, end=end and h == len(psis) - 1, updates=updates), p) for h, p in enumerate(psis)]


class View:
    """The parts of interface.CriterionView that info reads."""

    def __init__(self, action_kind="discrete", obs_dim=4, action_dim=1):
        self.action_kind, self.obs_dim, self.action_dim = action_kind, obs_dim, action_dim

    def action_vector(self, action):
        return np.atleast_1d(np.asarray(action, dtype=np.float64))


# ====================================================================== per-domain defaults


def test_make_config_builds_the_authors_forms_per_domain_and_text_on_request():
    for env in ("atari:Pong", "gymic"):
        crit = lsrl_lab.make_config(env, "info", "quick").make_criterion()
        assert (crit.form, crit.lam, crit.bucket, crit.statistic, crit.signed, crit.joint) == (
            "rainbow", 0.0, 10, "min_eig", False, False)
    crit = lsrl_lab.make_config("mujoco:Hopper", "info", "quick").make_criterion()
    assert (crit.form, crit.bucket, crit.statistic, crit.signed, crit.joint) == ("sac", 10, "det", False, True)
    for env in ("atari:Pong", "gymic", "mujoco:Hopper"):   # the text form is one named option, whole
        crit = lsrl_lab.make_config(env, "info", "quick", form="text").make_criterion()
        assert (crit.lam, crit.bucket, crit.statistic, crit.signed, crit.joint) == (1.0, 1, "min_eig", True, False)
    # a parameter set by name beats its form's value
    assert lsrl_lab.make_config("gymic", "info", "quick", bucket=5).make_criterion().bucket == 5
    assert lsrl_lab.criteria.label("info", {"form": "text"}) == "Info (text)"
    assert lsrl_lab.criteria.label("info", {"form": "rainbow"}) == "Info"
    with pytest.raises(LsrlError, match="form"):
        Info(form="paper")
    with pytest.raises(LsrlError, match="new_bucket_switch"):
        Info(form="rainbow", new_bucket_switch=True)


def test_psi_of_each_form():
    x, rng = np.array([1.0, -2.0, 0.5, 3.0]), np.random.default_rng(0)
    c = Info(form="rainbow", hash_dim=3)
    c.bind(View(), rng)
    psi = c.psi(x, 2)                      # [A g(x); a], raw: not signs
    assert c.dim == 4 and psi[3] == 2.0
    np.testing.assert_allclose(psi[:3], c.hash.project(x), rtol=1e-6)
    assert not np.all(np.abs(psi[:3]) == 1.0)
    c = Info(form="sac", hash_dim=3)
    c.bind(View("continuous", action_dim=2), rng)
    a = np.array([0.5, -0.25])
    assert c.dim == 3 and c.hash.input_dim == 6   # B [x; a]: one projection of state and action
    np.testing.assert_allclose(c.psi(x, a), c.hash.project(np.concatenate([x, a])), rtol=1e-6)
    c = Info(form="text", hash_dim=3)
    c.bind(View(), rng)
    np.testing.assert_array_equal(np.abs(c.psi(x, 2)[:3]), 1.0)   # sign(A g(x))


# ====================================================================== functional pieces


def test_zero_and_missing_references_double_and_trace_inf():
    assert doubled(0.0, None) and doubled(0.0, 0.0) and doubled(3.0, 0.0)      # v >= 2 x 0, even v = 0
    assert doubled(0.0, None, "det") and growth(1.0, None, "det") == np.inf
    assert growth(0.0, 0.0) == np.inf and growth(3.0, 1.5) == 2.0
    assert not doubled(1.0, 0.75) and doubled(1.5, 0.75)


def test_min_eigenvalue_of_a_rank_deficient_sum_is_exactly_zero():
    rng = np.random.default_rng(1)
    base = [rng.normal(scale=2e4, size=33) for _ in range(3)]       # raw projections of Atari frames
    m = sum(np.outer(base[i % 3], base[i % 3]) for i in range(3000))
    assert np.linalg.eigvalsh(m)[0] != 0.0                          # the solver's round-off
    assert min_eigenvalue(m, terms=3000) == 0.0                     # rank 3 of 33 reads 0
    assert min_eigenvalue(np.diag([1e8, 3.0]), terms=2) == 3.0      # a small, genuine eigenvalue stays


def test_check_timing():
    # both codes: the last timestep of a bucket (h = 9, 19, ...; the SAC code's 1-based episode step 10,
    # 20, ...) or an episode end
    assert [h for h in range(25) if bucket_check_due(h, False, 10)] == [9, 19]
    assert bucket_check_due(4, True, 10) and not bucket_check_due(4, False, 10)


# ====================================================================== rainbow (min |eig|)


def test_rainbow_zero_reference_fires():
    # psi = e1 ten times: Lambda_0 = diag(10, 0), lambda_min 0. No reference -> flag, reference 0;
    # the next episode: diag(20, 0), 0 >= 2 x 0 -> flag again (a zero reference fires)
    c = info("rainbow")
    for _ in range(2):
        d = episode(c, [E1] * 10, end=False)
        assert [x.switch for x in d] == [False] * 9 + [True]
        assert all(x.statistic is None for x in d[:9]) and d[9].statistic == np.inf
        assert c.reference == {0: 0.0}


def test_rainbow_missing_bucket_flags_and_a_flag_stores_only_its_own_reference():
    # episode 1 alternates e1, e2 for 20 steps: diag(5, 5) in buckets 0 and 1, each flags at its end
    # (no reference) and stores 5
    c = info("rainbow")
    d = episode(c, [E1, E2] * 10, end=False)
    assert [k for k, x in enumerate(d) if x.switch] == [9, 19]
    assert c.reference == {0: 5.0, 1: 5.0}
    # episode 2: bucket 0 gets 9 e1 and one e2 -> diag(14, 6): 6 < 2 x 5, no flag (growth 1.2); bucket 1
    # alternates -> diag(10, 10): 10 >= 2 x 5, flag, growth 2 (inclusive). That flag, and the switch it
    # causes, leave bucket 0's reference at 5 (not its value 6 at the switch)
    d = episode(c, [E1] * 9 + [E2] + [E1, E2] * 5, end=False)
    assert d[9].statistic == pytest.approx(1.2) and not d[9].switch
    assert d[19].statistic == pytest.approx(2.0) and d[19].switch
    c.on_switch(40)
    assert c.reference == {0: 5.0, 1: 10.0}
    # episode 3: bucket 0 gets 4 e2 and 6 e1 -> diag(20, 10): 10 >= 2 x 5 flags (against 6 it would not);
    # bucket 1 -> diag(15, 15) < 2 x 10; bucket 2 (h = 20..29) is reached for the first time: flag, inf
    d = episode(c, [E2] * 4 + [E1] * 6 + [E1, E2] * 10, end=False)
    assert d[9].switch and d[9].statistic == pytest.approx(2.0)
    assert not d[19].switch and d[19].statistic == pytest.approx(1.5)
    assert d[29].switch and d[29].statistic == np.inf
    assert c.reference == {0: 10.0, 1: 10.0, 2: 5.0}


def test_rainbow_genuine_doubling_and_non_doubling_at_episode_ends():
    c = info("rainbow")
    assert episode(c, [E1, E2] * 5, end=False)[-1].switch          # diag(5, 5), no reference: flag, ref 5
    # a 9-step episode ends at h = 8 (an episode-end check): diag(10, 9), 9 < 10 -> no flag, growth 1.8
    d = episode(c, [E1, E2] * 4 + [E1])
    assert [x.statistic is not None for x in d] == [False] * 8 + [True]
    assert not d[-1].switch and d[-1].statistic == pytest.approx(1.8) and c.reference[0] == 5.0
    # a one-step episode adds e2: diag(10, 10), 10 >= 2 x 5 -> flag; growth exactly 2
    d = episode(c, [E2])
    assert d[0].switch and d[0].statistic == pytest.approx(2.0) and c.reference[0] == pytest.approx(10.0)


def test_rainbow_checks_only_once_learning_started_and_holds_a_flag_until_an_update():
    c = info("rainbow")
    # no update yet (warm-up): Lambda still accumulates, but nothing is checked, not even at h = 9
    d = episode(c, [E1, E2] * 5, updates=0, end=False)
    assert all(x.statistic is None and not x.switch for x in d) and c.reference == {}
    assert c.visits[0] == 10
    # the first update: learning has started; the next bucket end checks diag(10, 10), no reference -> flag
    d = episode(c, [E1, E2] * 5, updates=1, end=False)
    assert d[9].switch and d[9].statistic == np.inf and c.reference == {0: 10.0}
    c.on_switch(20)
    # a flag with no update since the deployment waits: h = 10..19 add diag(5, 5) to bucket 1 ...
    d = [c.observe_step(at(h, updates=0), p) for h, p in zip(range(10, 20), [E1, E2] * 5)]
    assert d[-1].statistic == np.inf and not d[-1].switch and c.pending      # ... flags at h = 19, held
    assert not c.observe_step(at(20, updates=0), E1).switch                  # still no update
    assert c.observe_step(at(21, updates=1), E1).switch                      # the update: deploy (no check)
    assert not c.pending and not c.observe_step(at(22, updates=1), E1).switch


# ====================================================================== sac (det)


def test_sac_det_doubling_per_bucket():
    # one-step episodes at h = 0 with psi = e1: det(Lambda + I) = 1 + n after n visits. Flags at n = 1 (no
    # reference, stores det 2), n = 3 (det 4 = 2 x 2, an exact doubling) and n = 7 (8 = 2 x 4)
    c = info("sac")
    fired, ratios = [], []
    for n in range(1, 9):
        d = c.observe_step(at(0, end=True), E1)
        ratios.append(d.statistic)
        if d.switch:
            fired.append(n)
    assert fired == [1, 3, 7]
    np.testing.assert_allclose(ratios[1:], [3 / 2, 4 / 2, 5 / 4, 6 / 4, 7 / 4, 8 / 4, 9 / 8], rtol=1e-9)
    assert c.reference[0] == pytest.approx(np.log(8.0))


def test_sac_checks_at_bucket_ends_once_learning_started_without_holding():
    c = info("sac")
    d = episode(c, [E1] * 25, updates=0)                     # warm-up: psi accumulates, nothing is checked
    assert all(x.statistic is None and not x.switch for x in d) and not c.reference
    d = episode(c, [E1] * 25, updates=1)                     # learning: checks at h = 9, 19 and the end, 24
    assert [h for h, x in enumerate(d) if x.statistic is not None] == [9, 19, 24]
    # bucket 0 (20 e1 psi by now) and bucket 1 flag at their first check (no reference); h = 24 is bucket 2
    # with no reference either. The criterion says yes whether or not an update came since the last
    # deployment (the loop's Eq. 1 drops those); nothing waits for an update
    assert [h for h, x in enumerate(d) if x.switch] == [9, 19, 24] and not c.pending
    assert set(c.reference) == {0, 1, 2}


# ====================================================================== text form


def test_text_form_lam_zero_zero_reference_fires():
    # lam = 0: h = 0 starts from Lambda = 0, reference 0; e1 -> lambda_min 0 >= 2 x 0: switch
    c = info("text", lam=0.0)
    d = c.observe_step(at(0), E1)
    assert d.switch and d.statistic == np.inf
    # lam = 1 (the text's default): diag(2, 1), lambda_min 1 = reference 1, no switch
    d = info("text").observe_step(at(0), E1)
    assert not d.switch and d.statistic == pytest.approx(1.0)


# ====================================================================== checkpoints


@pytest.mark.parametrize("form", ["rainbow", "sac", "text"])
def test_state_round_trips_through_a_checkpoint(form, tmp_path):
    rng = np.random.default_rng(2)
    stream = [(k, k % 13, k % 13 == 12, int(k % 7 == 0), rng.normal(size=2)) for k in range(1, 80)]
    a, b = info(form), info(form)
    for k, h, end, upd, psi in stream[:40]:
        a.observe_step(StepInfo(k, h, end, None, 0, upd), psi)
    a.pending = form == "rainbow"                                  # a held flag must survive too
    checkpoint.save(tmp_path / "c.npz", {"criterion": a.state_dict()}, {})
    b.load_state_dict(checkpoint.load(tmp_path / "c.npz")[0]["criterion"])
    assert b.pending == a.pending and b.visits == a.visits and b.reference == a.reference
    for k, h, end, upd, psi in stream[40:]:
        t = StepInfo(k, h, end, None, 0, upd)
        assert a.observe_step(t, psi) == b.observe_step(t, psi)


# ====================================================================== runs


def _updates(cfg):
    return cfg.agent.learning_steps(cfg.total_steps)


@pytest.mark.parametrize("form", ["rainbow", "text"])
def test_pong_smoke_default_info_deploys_and_the_text_form_does_not(form):
    """On Pong a deterministic deployed policy gives each Lambda_h rank 1-2 of 33: the text form's
    lambda_min stays lam = 1 and never doubles, while the default (rainbow) form flags its rank-deficient
    buckets. One run per form (each about half a minute, most of it the two full-game evaluations)."""
    extra = {} if form == "rainbow" else {"form": "text"}
    cfg = lsrl_lab.make_config(env="atari:Pong", criterion="info", preset="smoke", seed=0, total_steps=240, **extra)
    assert cfg.make_criterion().form == form
    r = lsrl_lab.train(cfg, progress=False)
    SWITCH_RULES["info"](r, _updates(cfg))
    if form == "rainbow":
        assert r.switching_cost > 0
    else:
        assert r.switching_cost == 0 and np.allclose(r.trace[:, 1], 1.0)


def test_gymic_smoke_default_info_follows_the_rainbow_rule():
    cfg = lsrl_lab.make_config(env="gymic", criterion="info", preset="smoke", seed=0, total_steps=1_000)
    r = lsrl_lab.train(cfg, progress=False)
    assert r.config.make_criterion().form == "rainbow" and r.switching_cost > 0
    SWITCH_RULES["info"](r, _updates(cfg))
