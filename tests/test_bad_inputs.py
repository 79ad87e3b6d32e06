"""Every bad input is refused before any work starts: one line `lsrl-lab: error: <what> (<how to fix>)`,
exit code 2, nothing written. One row per case a user found; add a row whenever a user finds a new one."""

import re
import sys

import pytest
import torch

import lsrl_lab
from lsrl_lab.cli import main
from lsrl_lab.errors import LsrlError
from lsrl_lab.runs import load_run, save_run

RUN = ["run", "--env", "gymic", "--preset", "smoke"]
COMPARE = ["compare", "--env", "gymic", "--preset", "smoke", "--jobs", "1"]

CLI_CASES = [
    # wrong types
    (RUN + ["--criterion", "feature", "--set", "sigma_f=high"], "sigma_f must be a number, got 'high'"),
    (RUN + ["--criterion", "policy", "--set", "sigma_p=abc"], "sigma_p must be a number"),
    (RUN + ["--criterion", "info", "--set", "lam=abc"], "lam must be a number"),
    (RUN + ["--criterion", "none", "--set", "total_steps=abc"], "total_steps must be an integer"),
    (RUN + ["--criterion", "none", "--set", "total_steps=1000.7"], "total_steps must be an integer, got 1000.7"),
    (RUN + ["--criterion", "none", "--set", "eval_episodes=1.5"], "eval_episodes must be an integer"),
    (RUN + ["--criterion", "none", "--seed", "1.9"], "invalid int value: '1.9'"),
    (RUN + ["--criterion", "none", "--set", "lr=fast"], "lr must be a number"),
    (RUN + ["--criterion", "info", "--set", "signed=maybe"], "signed must be true or false"),
    # ranges
    (RUN + ["--criterion", "none", "--seed", "-1"], "seed must be an integer from 0 to 4294967295"),
    (RUN + ["--criterion", "none", "--seed", str(2**32)], "seed must be an integer from 0 to 4294967295"),
    (RUN + ["--criterion", "none", "--set", "learning_starts=2000"], r"learning_starts \(2000\) must be below total_steps"),
    (RUN + ["--criterion", "none", "--set", "gamma=0"], r"gamma must lie in \(0, 1\]"),
    (RUN + ["--criterion", "none", "--set", "gamma=1.5"], r"gamma must lie in \(0, 1\]"),
    (RUN + ["--criterion", "none", "--set", "replay_capacity=10"], "replay_capacity .* one batch plus the n-step"),
    (RUN + ["--criterion", "policy", "--set", "sigma_p=1.5"], r"sigma_p is a mismatch ratio .* \[0, 1\]"),
    (RUN + ["--criterion", "feature", "--set", "sigma_f=1.5"], r"sigma_f must lie in \[0, 1\]"),
    (RUN + ["--criterion", "fix", "--set", "n=0"], "n must be a positive integer"),
    (RUN + ["--criterion", "none", "--set", "checkpoint_every=-5"], "checkpoint_every must be an integer >= 0"),
    # names
    (RUN + ["--criterion", "greedy"], "unknown criterion 'greedy'"),
    (["run", "--env", "atari:Pongg", "--criterion", "none"], "unknown Atari game 'Pongg'"),
    (["run", "--env", "pong", "--criterion", "fix"], r"unknown env 'pong' \(did you mean 'atari:Pong'\? use 'gymic'"),
    (RUN + ["--criterion", "fix", "--set", "sigma_f=0.5"], "'sigma_f' is a parameter of criterion 'feature'"),
    (RUN[:-2] + ["--preset", "huge", "--criterion", "none"], "unknown preset 'huge'"),
    (RUN + ["--criterion", "fix", "--set", "bogus=1"], "unknown config field 'bogus'"),
    (RUN + ["--criterion", "fix", "--set", "n"], "--set takes name=value"),
    (["benchmark", "--domain", "pong"], "invalid choice: 'pong'"),
    (["benchmark", "--domain", "gymic", "--shard", "3/2", "--dry-run"], "shard K/N needs 0 <= K < N"),
    (["benchmark", "--domain", "gymic", "--shard", "x", "--dry-run"], "--shard takes K/N"),
    # lists
    (COMPARE + ["--criteria", ""], "no criterion given"),
    (COMPARE + ["--criteria", "none,fix", "--seeds", "0", "0"], "seed 0 is listed twice"),
    (COMPARE + ["--criteria", "none,none"], "criterion none is listed twice"),
    (COMPARE + ["--criteria", "none,fix", "--jobs", "0"], "jobs must be >= 1"),
    # executors and devices
    (RUN + ["--criterion", "none", "--device", "tpu"], "unknown device 'tpu'"),
    (COMPARE + ["--criteria", "none", "--device", "gpu"], "unknown device 'gpu'"),
    (COMPARE + ["--criteria", "none", "--ray-address", "auto"], "--ray-address needs --executor ray"),
    (COMPARE + ["--criteria", "none", "--executor", "ray", "--gpus-per-run", "-1"], "--gpus-per-run needs"),
    (COMPARE + ["--criteria", "none", "--gpus-per-run", "0.5"], "--gpus-per-run needs --executor ray"),
    (["benchmark", "--domain", "gymic", "--executor", "dask"], "invalid choice: 'dask'"),
    *([(RUN + ["--criterion", "none", "--device", "cuda"], "sees no CUDA GPU")]
      if not torch.cuda.is_available() else []),
]


def _assert_one_clear_line(capsys, rc, pattern):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert re.match(r"lsrl-lab: error: .+ \(.+\)$", lines[0]), lines[0]
    assert re.search(pattern, lines[0]), lines[0]


@pytest.mark.parametrize("argv, pattern", CLI_CASES, ids=[" ".join(a[-3:]) for a, _ in CLI_CASES])
def test_bad_command_line_is_one_clear_line_and_writes_nothing(argv, pattern, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _assert_one_clear_line(capsys, main(argv), pattern)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("overrides, pattern", [
    (dict(total_steps="100"), "total_steps must be an integer, got '100'"),
    (dict(seed=1.9), "seed must be an integer from 0 to 4294967295, got 1.9"),
    (dict(seed=2**32), "seed must be an integer"),
    (dict(criterion="feature", sigma_f="0.9"), "sigma_f must be a number"),
])
def test_bad_api_values_are_one_clear_error(overrides, pattern):
    with pytest.raises(LsrlError, match=pattern):
        lsrl_lab.make_config(**{"env": "gymic", "criterion": "none", **overrides})


# --- outputs --------------------------------------------------------------------------------------------

def test_the_ray_executor_without_ray_names_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the cluster extra were not installed
    rc = main(COMPARE + ["--criteria", "none", "--executor", "ray"])
    _assert_one_clear_line(capsys, rc, r'needs Ray, an optional extra \(pip install -e "\.\[cluster\]"')
    assert list(tmp_path.iterdir()) == []


def test_out_that_is_a_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "taken").write_text("x")
    _assert_one_clear_line(capsys, main(RUN + ["--criterion", "none", "--out", "taken"]), "--out taken is a file")
    assert [p.name for p in tmp_path.iterdir()] == ["taken"]


def test_out_on_a_missing_parent(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc = main(COMPARE + ["--criteria", "none", "--out", "missing/deeper"])
    _assert_one_clear_line(capsys, rc, "parent folder missing does not exist")
    assert list(tmp_path.iterdir()) == []


def test_out_that_is_not_writable(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _assert_one_clear_line(capsys, main(RUN + ["--criterion", "none", "--out", "/proc/lsrl-runs"]), "not writable")


def test_an_existing_run_folder_is_not_replaced(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = RUN + ["--criterion", "fix", "--set", "total_steps=600", "learning_starts=200"]
    assert main(argv) == 0
    capsys.readouterr()
    (folder,) = (tmp_path / "runs").iterdir()
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    _assert_one_clear_line(capsys, main(argv), "exists already.*--overwrite")
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    rc = main(COMPARE + ["--criteria", "fix", "--out", "runs", "--set", "total_steps=600", "learning_starts=200"])
    _assert_one_clear_line(capsys, rc, "exist already.*--overwrite")


# --- results ---------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def a_run():
    cfg = lsrl_lab.make_config("gymic", "none", preset="smoke", total_steps=800, learning_starts=200)
    return lsrl_lab.train(cfg, progress=False)


@pytest.mark.parametrize("name", ["eval_curve.csv", "switches.csv", "episode_returns.csv"])
def test_a_truncated_result_file_is_detected(a_run, tmp_path, name):
    folder = save_run(a_run, tmp_path / "run")
    lines = (folder / name).read_text().splitlines(keepends=True)
    (folder / name).write_text("".join(lines[:-1]))              # the last row lost, still valid CSV
    with pytest.raises(LsrlError, match=f"{name} has {len(lines) - 2} rows where {len(lines) - 1} were written"):
        load_run(folder)


def test_a_crashed_save_leaves_no_hidden_folder_behind(a_run, tmp_path):
    (tmp_path / ".run.partial-abc123").mkdir()                   # as a killed save leaves it
    (tmp_path / ".run.partial-abc123" / "config.json").write_text("{}")
    save_run(a_run, tmp_path / "run")
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


@pytest.mark.parametrize("module, env, extra", [("ale_py", "atari:Pong", "atari"), ("mujoco", "mujoco:Hopper", "mujoco")])
def test_a_missing_extra_names_both_install_commands(monkeypatch, module, env, extra):
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(LsrlError) as e:
        lsrl_lab.envs.make_env(env)
    assert f'pip install "lsrl_lab[{extra}]"' in str(e.value) and f'pip install -e ".[{extra}]"' in str(e.value)
