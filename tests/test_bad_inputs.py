"""Every bad input is refused before any work starts: one line `lsrl-lab: error: <what> (<how to fix>)`,
exit code 2, nothing written. One row per case a user found; add a row whenever a user finds a new one."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import lsrl_lab
from lsrl_lab import batch
from lsrl_lab.cli import main
from lsrl_lab.errors import LsrlError
from lsrl_lab.runs import load_run, save_run

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("bad_inputs")

RUN = ["run", "--env", "gymic", "--preset", "smoke"]
COMPARE = ["compare", "--env", "gymic", "--preset", "smoke", "--jobs", "1"]
EXAMPLE = str(Path(__file__).resolve().parents[1] / "examples" / "my_criterion.py")  # the README's criterion file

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
    (RUN + ["--criterion", "none", "--set", "learning_starts=2000"],
     r"learning_starts \(2000\) must be below total_steps"),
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
    (RUN[:-2] + ["--preset", "huge", "--criterion", "none"], "argument --preset: invalid choice: 'huge'"),
    (COMPARE[:3] + ["--preset", "bogus"], "argument --preset: invalid choice: 'bogus'"),
    (["benchmark", "--domain", "gymic", "--preset", "Paper", "--dry-run"], "argument --preset: invalid choice"),
    (["lab", EXAMPLE, "--domain", "atari", "--envs", "Seaquest", "--dry-run"],
     r"atari:Seaquest: not among the shipped atari runs .* \(choose from Breakout, Pong\)"),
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


EXTRA_CASES = [("ale_py", "atari:Pong", "atari"), ("mujoco", "mujoco:Hopper", "mujoco")]


@pytest.mark.parametrize("module, env, extra", EXTRA_CASES)
def test_a_missing_extra_names_both_install_commands(monkeypatch, module, env, extra):
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(LsrlError) as e:
        lsrl_lab.envs.make_env(env)
    assert f'pip install "lsrl_lab[{extra}]"' in str(e.value) and f'pip install -e ".[{extra}]"' in str(e.value)


# --- the traps a new user hit: each row fails if its trap comes back ----------------------------------------

class _Started(Exception):
    """Raised by a stand-in for `train`: the command got as far as training."""


def _stand_in_train(monkeypatch, capsys):
    """Replace `train` for the CLI's run command; it records the config and what was printed before it."""
    calls = []

    def train(config, *args, **kwargs):
        calls.append((config, capsys.readouterr().out))
        raise _Started
    monkeypatch.setattr(lsrl_lab.runs, "train", train)
    return calls


def test_run_without_preset_trains_quick_not_the_paper_budget(tmp_path, monkeypatch, capsys):
    """`run --env atari:Pong --criterion feature` once started the paper preset: 3M agent steps, ~16 h."""
    monkeypatch.chdir(tmp_path)
    calls = _stand_in_train(monkeypatch, capsys)
    with pytest.raises(_Started):
        main(["run", "--env", "atari:Pong", "--criterion", "feature"])
    (config, _), = calls
    assert config.preset == "quick" and config.total_steps == 100_000


def test_run_with_the_paper_preset_prints_its_estimate_first(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    calls = _stand_in_train(monkeypatch, capsys)
    monkeypatch.setattr(batch, "estimate_seconds", lambda config, device="auto": 57_600.0)
    with pytest.raises(_Started):
        main(["run", "--env", "atari:Pong", "--criterion", "feature", "--preset", "paper"])
    (config, printed), = calls
    assert config.preset == "paper" and "3,000,000 env steps" in printed and "about 16.0 h" in printed


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["run", "--help"], ["compare", "--help"],
                                  ["benchmark", "--help"], ["report", "--help"], ["lab", "--help"],
                                  ["exercises", "--help"]])
def test_help_and_version_import_neither_torch_nor_numpy(argv):
    """Every --help took 4-5 s and 290 MB: building the parser imported torch."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "lsrl_lab.cli", *argv],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    imported = {line.rsplit("|", 1)[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")}
    assert "lsrl_lab" in imported and not imported & {"torch", "numpy", "gymnasium", "matplotlib"}
    if argv == ["--version"]:
        assert done.stdout == f"lsrl-lab {lsrl_lab.__version__}\n"


@pytest.mark.parametrize("domain, runs", [
    ("gymic", ["gymic-doubling-paper-seed0", "gymic-doubling-paper-seed1", "gymic-doubling-paper-seed2"]),
    ("atari", ["atari-Breakout-doubling-quick-seed0", "atari-Pong-doubling-quick-seed0"]),
    ("mujoco", [f"mujoco-{task}-doubling-quick-seed{s}" for task in ("HalfCheetah", "Hopper") for s in (0, 1, 2)]),
])
def test_lab_dry_run_plans_a_new_criterion_file_against_the_shipped_results(domain, runs, tmp_path, monkeypatch,
                                                                           capsys):
    """`lab my_criterion.py --dry-run` always ended "unknown criterion"; --domain atari and mujoco were
    always refused against the shipped results (two games, two tasks) with an error blaming the budget."""
    monkeypatch.chdir(tmp_path)
    assert main(["lab", EXAMPLE, "--domain", domain, "--dry-run"]) == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    # a shipped set made at an older evaluation schedule is matched by runs at that schedule: their names
    # then carry the digest of that override
    lines = printed.splitlines()[1:]
    assert len(lines) == len(runs) and all(re.fullmatch(rf"  {name}(-[0-9a-f]{{8}})?", line)
                                           for name, line in zip(runs, lines)), lines
    assert "doubling" not in lsrl_lab.criteria.available() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("jobs", ["1", "2"])
@pytest.mark.parametrize("module, env, extra", EXTRA_CASES)
def test_a_missing_extra_is_refused_once_before_any_run(module, env, extra, jobs, tmp_path, monkeypatch, capsys):
    """Without the Atari extra, `compare --env atari:Pong` started all six runs and printed the same install
    hint six times."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, module, None)  # as if the extra were not installed

    def started(*args, **kwargs):
        raise AssertionError("a run started")
    monkeypatch.setattr(batch, "train", started)
    monkeypatch.setattr(batch, "_pool", started)
    rc = main(["compare", "--env", env, "--preset", "smoke", "--jobs", jobs])
    _assert_one_clear_line(capsys, rc, f'{env} needs the {extra} extra .*pip install -e "\\.\\[{extra}\\]"')
    assert list(tmp_path.iterdir()) == []
