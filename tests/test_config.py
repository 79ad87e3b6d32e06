"""Tests of make_config: presets, overrides by field name, and the errors a mistake deserves (protocol §2–3)."""

import dataclasses

import pytest

import lsrl_lab
from lsrl_lab import make_config
from lsrl_lab.config import RUN_FIELDS, Config
from lsrl_lab.errors import LsrlError


def test_paper_defaults():
    cfg = make_config(env="gymic", criterion="feature", preset="paper")
    # 5 evaluations in the last 10%
    assert (cfg.total_steps, cfg.eval_every, cfg.eval_episodes) == (100_000, 2_000, 100)
    a = cfg.agent
    # App. B.1 table (GYMIC target update 1K)
    assert (a.lr, a.adam_eps, a.minibatch_size, a.gamma, a.multi_step) == (6.25e-5, 1.5e-4, 32, 0.99, 3)
    assert (a.atoms, a.v_min, a.v_max, a.priority_exponent, a.beta_start) == (51, -10.0, 10.0, 0.5, 0.4)
    assert (a.replay_period, a.learning_starts, a.target_update, a.grad_clip) == (4, 20_000, 1_000, 10.0)
    assert (a.replay_capacity, a.bonus, a.stack, a.hidden) == (1_000_000, 0.01, 4, 128)
    assert cfg.criterion_params == {"sigma_f": 0.97}  # GYMIC's threshold
    assert make_config(criterion="policy").make_criterion().sigma_p == 0.5
    assert make_config(criterion="none").criterion_params == {}


def test_smoke_preset_places_values_where_they_belong():
    cfg = make_config(criterion="fix", preset="smoke")
    assert (cfg.total_steps, cfg.eval_every, cfg.eval_episodes) == (2_000, 1_000, 5)
    assert (cfg.agent.learning_starts, cfg.agent.target_update, cfg.agent.replay_capacity) == (400, 200, 5_000)
    assert cfg.criterion_params == {"n": 100}  # fix has no batch_size / recent / force_interval
    cfg = make_config(criterion="feature", preset="smoke")
    assert cfg.criterion_params == {"sigma_f": 0.97, "batch_size": 64, "recent": 1_000, "force_interval": 300}
    assert make_config(criterion="visitation", preset="smoke").criterion_params == {}


def test_overrides_reach_run_agent_and_criterion_fields():
    cfg = make_config(criterion="feature", preset="smoke", seed=3, total_steps=123,
                      lr=1e-3, learning_starts=7, sigma_f=0.9, check="periodic", force_interval=11)
    assert cfg.seed == 3 and cfg.total_steps == 123 and cfg.run.total_steps == 123  # run
    assert cfg.agent.lr == 1e-3 and cfg.agent.learning_starts == 7                # agent
    assert cfg.criterion_params["sigma_f"] == 0.9                                 # criterion
    assert cfg.criterion_params["check"] == "periodic" and cfg.criterion_params["force_interval"] == 11
    assert cfg.criterion_params["batch_size"] == 64                              # the preset's, untouched
    crit = cfg.make_criterion()
    assert (crit.sigma_f, crit.check, crit.force_interval, crit.batch_size) == (0.9, "periodic", 11, 64)
    # an override beats the preset's value
    assert make_config(criterion="fix", preset="smoke", n=7).criterion_params == {"n": 7}
    assert make_config(criterion="info", lam=0.5, bucket=10, statistic="det").make_criterion().params()["bucket"] == 10


def test_env_name_is_case_insensitive():
    assert make_config(env="GYMIC", criterion="none").env == "gymic"


def test_unknown_criterion():
    with pytest.raises(LsrlError) as e:
        make_config(criterion="greedy")
    assert "unknown criterion 'greedy'" in str(e.value)
    assert "none, fix, policy, feature, visitation, info" in str(e.value)


def test_unknown_env():
    with pytest.raises(LsrlError) as e:
        make_config(env="pong", criterion="none")
    assert "unknown env 'pong'" in str(e.value) and "gymic" in str(e.value)


def test_unknown_preset():
    with pytest.raises(LsrlError) as e:
        make_config(criterion="none", preset="huge")
    assert "unknown preset 'huge'" in str(e.value)
    assert "paper, quick, smoke" in str(e.value)


@pytest.mark.parametrize("value", [1.5, -0.2])
def test_sigma_f_outside_unit_interval(value):
    with pytest.raises(LsrlError, match=r"sigma_f must lie in \[0, 1\]"):
        make_config(criterion="feature", sigma_f=value)


def test_negative_force_interval_and_bad_n():
    with pytest.raises(LsrlError, match="force_interval must be >= 0"):
        make_config(criterion="feature", force_interval=-1)
    for n in (0, -5):
        with pytest.raises(LsrlError, match="n must be a positive"):
            make_config(criterion="fix", n=n)


def test_unknown_field_names_valid_choices():
    with pytest.raises(LsrlError) as e:
        make_config(criterion="fix", bogus=1)
    msg = str(e.value)
    assert "unknown config field 'bogus'" in msg
    for name in RUN_FIELDS:                        # run fields
        assert name in msg
    assert "learning_starts" in msg and "lr" in msg  # agent fields
    assert "criterion 'fix': n" in msg              # the criterion's own parameters


def test_parameter_of_another_criterion():
    with pytest.raises(LsrlError) as e:
        make_config(criterion="fix", sigma_f=0.9)
    assert "'sigma_f' is a parameter of criterion 'feature', not 'fix'" in str(e.value)
    with pytest.raises(LsrlError) as e:
        make_config(criterion="none", hash_dim=8)  # shared by visitation and info
    assert "'visitation', 'info'" in str(e.value)


def test_bad_run_and_agent_values():
    with pytest.raises(LsrlError, match="total_steps"):
        make_config(criterion="none", total_steps=0)
    with pytest.raises(LsrlError, match="multi_step"):
        make_config(criterion="none", multi_step=0)
    with pytest.raises(LsrlError):
        make_config(criterion="none", v_min=5.0, v_max=5.0)


def test_config_is_frozen_and_round_trips_through_a_dict():
    cfg = make_config(criterion="info", preset="smoke", seed=4, lam=0.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.seed = 1
    assert Config.from_dict(cfg.to_dict()) == cfg
    assert isinstance(lsrl_lab.Config.from_dict(cfg.to_dict()).agent, type(cfg.agent))


def test_config_validates_criterion_params_directly():
    base = make_config(criterion="fix")
    with pytest.raises(LsrlError):
        dataclasses.replace(base, criterion_params={"n": 0})
    with pytest.raises(LsrlError):
        dataclasses.replace(base, criterion_params={"sigma_f": 0.5})


def test_run_names_keep_differing_runs_apart():
    from lsrl_lab.runs import run_name
    base = make_config(env="atari:pong", criterion="feature", preset="smoke", seed=2)
    assert run_name(base) == "atari-Pong-feature-smoke-seed2"
    with pytest.raises(LsrlError, match="unknown config field 'progress'"):  # how a run executes is not a setting
        make_config(env="atari:Pong", criterion="feature", preset="smoke", progress=False)
    a = run_name(make_config(env="atari:Pong", criterion="feature", preset="smoke", seed=2, sigma_f=0.9))
    b = run_name(make_config(env="atari:Pong", criterion="feature", preset="smoke", seed=2, sigma_f=0.8))
    assert a.startswith("atari-Pong-feature-smoke-seed2-") and b.startswith("atari-Pong-feature-smoke-seed2-")
    assert a != b and len(a) == len("atari-Pong-feature-smoke-seed2-") + 8
