"""The `lsrl-lab` command line: one clear line for bad input, run folders and the comparison outputs."""

import json
from pathlib import Path

from lsrl_lab.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_exercises_are_up_to_date_via_the_cli(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["exercises", "check"]) == 0, capsys.readouterr().out
    assert "up to date" in capsys.readouterr().out


def test_run_writes_a_complete_run_folder(tmp_path, capsys):
    assert main(["run", "--criterion", "fix", "--preset", "smoke", "--out", str(tmp_path),
                 "--set", "total_steps=600", "learning_starts=200"]) == 0
    folder, = tmp_path.iterdir()
    assert folder.name.startswith("gymic-fix-smoke-seed0-")   # overrides: the settings' digest follows
    names = {p.name for p in folder.iterdir()}
    assert names == {"config.json", "eval_curve.csv", "episode_returns.csv", "switches.csv", "trace.npz",
                     "summary.json"}
    meta = json.loads((folder / "config.json").read_text())
    assert meta["config"]["run"]["total_steps"] == 600 and meta["config"]["agent"]["learning_starts"] == 200
    assert {"lsrl_lab", "torch", "gymnasium", "numpy", "git_commit"} <= set(meta["versions"])
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["switching_cost"] == 4  # FIX_100 after warm-up 200: env steps 300, 400, 500, 600
    assert "switching cost 4" in capsys.readouterr().out


def test_compare_prints_the_rsi_table_and_saves_the_figure(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--criteria", "none,fix", "--preset", "smoke", "--jobs", "1", "--out", str(out),
                 "--set", "total_steps=800", "learning_starts=200"]) == 0
    printed = capsys.readouterr().out
    assert "criterion" in printed and "RSI" in printed
    rows = [line.split()[0] for line in printed.splitlines()[2:4]]
    assert rows == ["none", "fix"]
    assert (out / "comparison.png").stat().st_size > 10_000
    assert (out / "rsi_table.txt").read_text().strip() in printed
    names = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert len(names) == 2 and names[0].startswith("gymic-fix-smoke-seed0-") and names[1].startswith("gymic-none-smoke-seed0-")
    stamp = (out / names[0] / "summary.json").stat().st_mtime_ns
    argv = ["compare", "--criteria", "none,fix", "--preset", "smoke", "--jobs", "1", "--out", str(out),
            "--set", "total_steps=800", "learning_starts=200", "--resume"]
    assert main(argv) == 0 and capsys.readouterr().out.splitlines()[2] == printed.splitlines()[2]
    assert (out / names[0] / "summary.json").stat().st_mtime_ns == stamp     # loaded, not retrained


def test_benchmark_runs_a_domain_resumes_and_summarises(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "bench"
    argv = ["benchmark", "--domain", "mujoco", "--envs", "Hopper,Swimmer", "--criteria", "none,fix",
            "--seeds", "0", "--preset", "smoke", "--jobs", "1", "--out", str(out),
            "--set", "total_steps=700", "learning_starts=200", "n=200", "eval_every=700", "eval_episodes=1"]
    # shard 1/2 takes runs 1 and 3 of [Hopper none, Hopper fix, Swimmer none, Swimmer fix]
    assert main(argv + ["--shard", "1/2"]) == 0
    printed = capsys.readouterr().out
    assert "4 runs in the benchmark" in printed and "2 of 4 runs are finished" in printed
    names = sorted(p.name for p in out.iterdir())
    assert [n.rsplit("-", 1)[0] for n in names] == ["mujoco-Hopper-fix-smoke-seed0", "mujoco-Swimmer-fix-smoke-seed0"]
    stamp = (out / names[0] / "summary.json").stat().st_mtime_ns
    assert main(argv) == 0                                   # the rest; finished runs are not retrained
    printed = capsys.readouterr().out
    assert "of which 2 still to run" in printed
    assert (out / names[0] / "summary.json").stat().st_mtime_ns == stamp
    table = (out / "rsi_table.txt").read_text()
    assert table.strip() in printed and [line.split()[0] for line in table.splitlines()[2:]] == ["none", "fix"]
    # None is its own reference: cost ratio 1 and RSI 0, averaged over the 2 tasks; with C-hat = K minus
    # warm-up = 500 env steps, SAC's None (one switch per 50 env steps: 10) scores ln(500 / 10) = 3.91
    assert table.splitlines()[2].split()[1:] == ["2", "1.0000", "0.00", "3.91"]
    assert (out / "grid_mujoco.png").stat().st_size > 10_000
    assert main(argv + ["--dry-run"]) == 0 and "of which 0 still to run" in capsys.readouterr().out
    # a subset of the criteria without None (run on its own, e.g. one per core): no table, no error
    assert main([a if a != "none,fix" else "fix" for a in argv]) == 0
    assert "2 runs are finished" in (printed := capsys.readouterr().out) and "Table 1 needs the None runs" in printed
