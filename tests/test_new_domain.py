"""A fourth domain is one `register(Domain(...))`: Gymnasium's classic-control tasks played by Rainbow,
registered here, train, run in `compare` and `benchmark`, are tabulated and drawn by `report`, and are
offered by the CLI, with no other library module touched (lsrl_lab.domains; protocol §4)."""

import functools

import gymnasium
import matplotlib
import pytest

matplotlib.use("Agg")

import lsrl_lab  # noqa: E402
from lsrl_lab import domains  # noqa: E402
from lsrl_lab.cli import main  # noqa: E402
from lsrl_lab.errors import LsrlError  # noqa: E402


@functools.cache
def _presets():
    from lsrl_lab.agents.rainbow import RainbowConfig
    from lsrl_lab.config import Preset, RunSettings, small_batches
    return {"smoke": Preset(RunSettings(total_steps=600, eval_every=300, eval_episodes=2),
                            RainbowConfig(learning_starts=200, target_update=100, replay_capacity=1_000),
                            small_batches())}


def _make(task: str, evaluation: bool):
    return gymnasium.make(f"{task}-v1", disable_env_checker=True)  # no get_state: checkpoint_every stays 0


CLASSIC = domains.Domain(name="classic", agent="rainbow", make=_make, presets=_presets,
                         tasks=("CartPole", "Acrobot"), step_unit="env steps")


@pytest.fixture
def classic():
    domains.register(CLASSIC)
    yield CLASSIC
    domains.unregister("classic")


def test_a_registered_domain_is_named_made_and_trained(classic):
    assert domains.names()[-1] == "classic"
    cfg = lsrl_lab.make_config("classic:cartpole", "none", preset="smoke")
    assert (cfg.env, cfg.algo) == ("classic:CartPole", "rainbow")
    with pytest.raises(LsrlError, match="unknown classic task 'Cartpol'.*did you mean CartPole"):
        lsrl_lab.make_config("classic:Cartpol", "none", preset="smoke")
    with pytest.raises(LsrlError, match="unknown preset 'paper'.*choose one of smoke"):
        lsrl_lab.make_config("classic:CartPole", "none", preset="paper")
    result = lsrl_lab.train(cfg, progress=False)
    assert result.updates > 0 and result.eval_curve[:, 0].tolist() == [0, 300, 600]


def test_a_registered_domain_runs_in_compare_benchmark_report_and_the_cli(classic, tmp_path, capsys):
    runs = lsrl_lab.compare([lsrl_lab.make_config("classic:Acrobot", c, preset="smoke") for c in ("none", "fix")],
                            tmp_path / "compare", progress=False)
    assert {r.config.env for r in runs} == {"classic:Acrobot"}

    out = tmp_path / "bench"
    assert main(["benchmark", "--domain", "classic", "--envs", "CartPole", "--criteria", "none,fix", "--preset",
                 "smoke", "--seeds", "0", "--jobs", "1", "--out", str(out)]) == 0  # the CLI offers the domain
    assert "2 runs in the benchmark (1 envs x 2 criteria x 1 seeds)" in capsys.readouterr().out
    assert (out / "report" / "grid_classic.png").is_file()  # benchmark ends with report's tables and figures

    report = lsrl_lab.report(out, tmp_path / "compare", out=tmp_path / "both")
    assert set(report.domains) == {"classic"}
    assert {r["criterion"] for r in report.domains["classic"].rows} == {"none", "fix"}
    assert report.domains["classic"].rows[0]["envs"] == 2  # both tasks, from both folders
    assert "600 env steps" in report.text and (tmp_path / "both" / "grid_classic.png").is_file()

    assert main(["benchmark", "--domain", "nosuch", "--preset", "smoke"]) == 2  # argparse: not a choice
    assert "invalid choice: 'nosuch' (choose from 'gymic', 'atari', 'mujoco', 'classic')" in capsys.readouterr().err


def test_an_env_without_get_state_is_refused_a_checkpoint_in_one_line(classic, tmp_path):
    cfg = lsrl_lab.make_config("classic:CartPole", "none", preset="smoke", checkpoint_every=300)
    with pytest.raises(LsrlError, match="classic:CartPole.s env .* cannot be checkpointed .* set checkpoint_every=0"):
        lsrl_lab.train(cfg, tmp_path / "run", progress=False)
