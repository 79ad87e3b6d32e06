"""Smoke runs on the two large domains (protocol §3-4): deterministic Rainbow on Atari Pong and SAC on MuJoCo
Hopper under every criterion, each switch log checked against the rule its criterion states
(conftest.SWITCH_RULES); determinism; the Fig. 2 probe; presets, env names and the run record.
"""

import sys

import numpy as np
import pytest

import lsrl_lab
from conftest import SWITCH_RULES, assert_same_run, expected_switches
from lsrl_lab.errors import LsrlError

DOMAINS = {
    # env, the smoke preset's warm-up, the budget, env steps at which the agent learns. Pong runs 500 of the
    # smoke preset's 800 agent steps (75 updates, not 150): each criterion's rule is still checked on its
    # switch log, and each of the file's Pong runs costs about half as much.
    "atari": dict(env="atari:Pong", learning_starts=200, total=500,
                  update_steps=np.arange(204, 501, 4), updates_per_learn=1),
    # Hopper runs 1,250 of the smoke preset's 2K env steps (15 bursts of 50 updates, not 30), as lesson 04 does.
    "mujoco": dict(env="mujoco:Hopper", learning_starts=500, total=1_250,
                   update_steps=np.arange(550, 1251, 50), updates_per_learn=50),
}
BUDGET = {"atari": {"total_steps": DOMAINS["atari"]["total"], "eval_every": DOMAINS["atari"]["total"]},
          "mujoco": {"total_steps": DOMAINS["mujoco"]["total"]}}
OVERRIDES = {
    # SAC's KL threshold 1.5 nats is not reached within 2K steps; 0.05 shows both outcomes
    ("mujoco", "policy"): {"sigma_p": 0.05},
    ("mujoco", "feature"): {"sigma_f": 0.999},
}


def _config(domain, criterion, seed=0, **extra):
    d = DOMAINS[domain]
    return lsrl_lab.make_config(env=d["env"], criterion=criterion, preset="smoke", seed=seed,
                                **{**BUDGET.get(domain, {}), **OVERRIDES.get((domain, criterion), {}), **extra})


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    cache = {}

    def get(domain, criterion, **extra):
        key = (domain, criterion, tuple(sorted(extra.items())))
        if key not in cache:
            cache[key] = lsrl_lab.train(_config(domain, criterion, **extra), progress=False)
        return cache[key]
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path_factory.mktemp("cwd"))  # anything MuJoCo writes lands here, not in the checkout
        yield get


def _expected(domain, candidates):
    d = DOMAINS[domain]
    return expected_switches(candidates, d["update_steps"], d["total"])


@pytest.mark.parametrize("domain", DOMAINS)
@pytest.mark.parametrize("criterion", SWITCH_RULES)
def test_smoke_run_obeys_its_criterion(runs, domain, criterion):
    d = DOMAINS[domain]
    r = runs(domain, criterion)
    s = r.switch_steps
    assert r.updates == len(d["update_steps"]) * d["updates_per_learn"]
    assert np.all(np.diff(s) > 0) and len(r.switch_forced) == len(r.switch_statistic) == len(s)
    assert len(s) == 0 or (s[0] > d["learning_starts"] and s[-1] <= d["total"])
    assert r.eval_curve[0, 0] == 0 and r.eval_curve[-1, 0] == d["total"]
    SWITCH_RULES[criterion](r, d["update_steps"])


def test_pong_games_outlast_the_force_interval(runs):
    assert runs("atari", "feature").switch_forced.any()


def test_sac_visitation_hashes_state_and_action_jointly(runs):
    from lsrl_lab.runs import build_agent
    cfg = _config("mujoco", "visitation")
    env = lsrl_lab.envs.make_env(cfg.env)
    crit = cfg.make_criterion()
    crit.bind(build_agent(cfg, env), np.random.default_rng(0))
    assert crit.hash.input_dim == 11 + 3               # Hopper: [x; a] with x in R^11, a in R^3
    # with continuous actions most pairs are new: most steps are first visits
    assert np.mean(runs("mujoco", "visitation").trace[:, 1] == 1) > 0.5


def test_sac_info_det_statistic(runs):
    r = runs("mujoco", "info")   # MuJoCo's default is the SAC code's det form
    crit = r.config.make_criterion()
    assert (crit.form, crit.statistic, crit.joint, crit.bucket) == ("sac", "det", True, 10)
    trace = dict(zip(r.trace[:, 0].astype(int).tolist(), r.trace[:, 1].tolist()))
    assert r.switch_steps.tolist() == _expected("mujoco", [k for k, g in trace.items() if g >= 2.0 - 1e-9])


@pytest.mark.parametrize("domain, criterion", [("atari", "policy"), ("mujoco", "feature")])
def test_same_seed_same_run_other_seed_differs(runs, domain, criterion):
    first = runs(domain, criterion)
    assert_same_run(first, lsrl_lab.train(_config(domain, criterion), progress=False))
    other = lsrl_lab.train(_config(domain, criterion, seed=1), progress=False)
    assert not np.array_equal(first.trace, other.trace)


def test_fig2_probe_measures_every_update_under_none():
    from lsrl_lab.diagnostics import update_differences
    rec = update_differences(_config("atari", "none", total_steps=400), every=5, batch_size=32)
    learn = DOMAINS["atari"]["update_steps"]
    np.testing.assert_array_equal(rec.steps, learn[learn <= 400][4::5])     # every 5th update
    assert np.all((rec.action_difference >= 0) & (rec.action_difference <= 1))
    assert np.all((rec.feature_similarity > 0) & (rec.feature_similarity <= 1 + 1e-6))
    # a single update moves the features far less than it can move the greedy actions
    assert rec.feature_similarity.min() > 0.9
    np.testing.assert_array_equal(rec.run.switch_steps, learn[learn <= 400])  # it is the None run
    # the probe only reads the networks and draws from its own generator: training is untouched
    assert_same_run(rec.run, lsrl_lab.train(_config("atari", "none", total_steps=400), progress=False))
    with pytest.raises(LsrlError, match="criterion 'none'"):
        update_differences(_config("atari", "fix"))


def test_a_probed_run_keeps_its_fig2_record_in_the_run_folder(tmp_path):
    from lsrl_lab import diagnostics
    from lsrl_lab.runs import load_run, train
    cfg = lsrl_lab.make_config("gymic", "none", preset="smoke", probe_every=7, probe_batch=16)
    folder = tmp_path / "run"
    made = diagnostics.from_run(train(cfg, folder, progress=False))
    back = diagnostics.from_run(load_run(folder))
    assert len(made.steps) == made.run.updates // 7 > 10  # every 7th update
    np.testing.assert_array_equal(made.steps, back.steps)
    np.testing.assert_array_equal(made.action_difference, back.action_difference)
    np.testing.assert_array_equal(made.feature_similarity, back.feature_similarity)
    with pytest.raises(LsrlError, match="probe_every"):
        diagnostics.from_run(train(lsrl_lab.make_config("gymic", "none", preset="smoke", total_steps=600),
                                   progress=False))


def test_evaluation_never_changes_training():
    """The deployed policy is evaluated on its own env with its own seeds: evaluating five times as often
    (MuJoCo's quick preset evaluates every 2K env steps) trains the very same run."""
    sparse = lsrl_lab.train(_config("mujoco", "feature", total_steps=1_000, eval_every=500), progress=False)
    dense = lsrl_lab.train(_config("mujoco", "feature", total_steps=1_000, eval_every=100), progress=False)
    np.testing.assert_array_equal(sparse.switch_steps, dense.switch_steps)
    np.testing.assert_array_equal(sparse.trace, dense.trace)
    np.testing.assert_array_equal(sparse.episode_returns, dense.episode_returns)
    assert sparse.updates == dense.updates
    common = np.isin(dense.eval_curve[:, 0], sparse.eval_curve[:, 0])
    np.testing.assert_array_equal(dense.eval_curve[common], sparse.eval_curve)  # same step, same episodes
    assert len(dense.eval_curve) - 1 == 5 * (len(sparse.eval_curve) - 1)  # both evaluate at step 0 too


def test_every_reduced_preset_holds_five_evaluations_in_its_last_tenth():
    """R (the last 10%) rests on at least 5 evaluations in the presets that ship results (Atari learn,
    MuJoCo quick, GYMIC paper)."""
    for env, preset in (("atari:Pong", "learn"), ("mujoco:Hopper", "quick"), ("mujoco:HalfCheetah", "quick"),
                        ("gymic", "paper")):
        cfg = lsrl_lab.make_config(env, "none", preset=preset)
        evals = np.arange(cfg.eval_every, cfg.total_steps + 1, cfg.eval_every)
        assert np.sum(evals > 0.9 * cfg.total_steps) >= 5, (env, preset)
    learn = lsrl_lab.make_config("atari:Pong", "none", preset="learn")
    assert (learn.agent.target_update, learn.agent.learning_starts, learn.agent.replay_capacity) == (
        8_000, 20_000, 1_000_000)  # the paper's Rainbow settings
    assert learn.criterion_params == {"probe_every": 100}  # None keeps the Fig. 2 record
    # 1M agent steps, beta annealed over the first 500K: the preset's first length, whose None run continues
    assert (learn.total_steps, learn.agent.beta_steps) == (1_000_000, 500_000)


# ======================================================================== presets, names, records


def test_presets_follow_the_paper_tables():
    pong = lsrl_lab.make_config("atari:pong", "feature")
    assert pong.env == "atari:Pong" and pong.algo == "rainbow"
    assert (pong.total_steps, pong.eval_every, pong.eval_episodes) == (3_000_000, 100_000, 10)
    a = pong.agent
    assert (a.encoder, a.stream_hidden, a.target_update, a.learning_starts, a.replay_capacity) == (
        "nature_cnn", 512, 8_000, 20_000, 1_000_000)
    assert pong.criterion_params["sigma_f"] == 0.98
    hopper = lsrl_lab.make_config("mujoco:hopper", "policy")
    assert hopper.env == "mujoco:Hopper" and hopper.algo == "sac"
    assert (hopper.total_steps, hopper.eval_every, hopper.eval_episodes) == (1_500_000, 10_000, 10)
    s = hopper.agent
    assert (s.alpha, s.lr, s.gamma, s.tau, s.minibatch_size, s.learning_starts, s.update_every,
            s.gradient_steps, s.hidden, s.replay_capacity) == (0.2, 1e-3, 0.99, 0.005, 128, 10_000, 50, 50,
                                                               256, 1_000_000)
    assert hopper.criterion_params["sigma_p"] == 1.5
    assert lsrl_lab.make_config("mujoco:hopper", "feature").criterion_params["sigma_f"] == 0.90
    assert lsrl_lab.make_config("mujoco:Humanoid", "none").agent.alpha == 0.05
    assert lsrl_lab.make_config("mujoco:Swimmer", "none", preset="smoke").agent.lr == 3e-4
    # an override still wins over the per-task value
    assert lsrl_lab.make_config("mujoco:Humanoid", "none", alpha=0.1).agent.alpha == 0.1


@pytest.mark.parametrize("name, message", [
    ("atari:Pongg", "Pong"), ("mujoco:Hoper", "Hopper"), ("hopper", "mujoco:Hopper"),
    ("atari:surround", "surround"), ("mujoco:", "unknown env"),
])
def test_bad_env_names_are_one_clear_error(name, message):
    with pytest.raises(LsrlError, match=message):
        lsrl_lab.make_config(name, "none")


def test_sac_parameters_are_rejected_for_rainbow():
    with pytest.raises(LsrlError, match="unknown config field 'alpha'"):
        lsrl_lab.make_config("atari:Pong", "none", alpha=0.1)


def test_run_record_carries_the_mujoco_version(runs, tmp_path):
    from importlib import metadata

    from lsrl_lab.runs import load_run, run_name, save_run
    r = runs("mujoco", "none")
    assert r.versions["mujoco"] == metadata.version("mujoco")
    back = load_run(save_run(r, tmp_path / run_name(r.config)))
    assert back.versions["mujoco"] == r.versions["mujoco"] and back.config == r.config
    assert (tmp_path / run_name(r.config)).is_dir() and run_name(r.config).startswith("mujoco-Hopper-none-smoke-seed0-")


def test_mujoco_writes_no_log_file_into_the_working_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    env = lsrl_lab.envs.make_env("mujoco:HalfCheetah")   # its model triggers a MuJoCo compiler warning
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_missing_mujoco_extra_names_the_install_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(LsrlError, match=r'pip install "lsrl_lab\[mujoco\]"'):
        lsrl_lab.envs.make_env("mujoco:Hopper")


def test_mujoco_warnings_reach_python():
    from lsrl_lab.envs.mujoco import _mujoco_warning
    with pytest.warns(RuntimeWarning, match="MuJoCo: Nan, Inf or huge value in QACC"):
        _mujoco_warning("Nan, Inf or huge value in QACC at DOF 0. The simulation is unstable.")
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _mujoco_warning("compiler attribute 'settotalmass' is deprecated")  # harmless: debug log only
