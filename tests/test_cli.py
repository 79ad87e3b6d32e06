"""The `lsrl-lab` command line: one clear line for bad input, run folders and the comparison outputs."""

import json
from pathlib import Path

import pytest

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
                     "summary.json", "metrics.csv"}
    meta = json.loads((folder / "config.json").read_text())
    assert meta["config"]["run"]["total_steps"] == 600 and meta["config"]["agent"]["learning_starts"] == 200
    assert {"lsrl_lab", "torch", "gymnasium", "numpy", "git_commit"} <= set(meta["versions"])
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["switching_cost"] == 4  # FIX_100 after warm-up 200: env steps 300, 400, 500, 600
    assert "switching cost 4" in capsys.readouterr().out


def test_run_passes_threads_to_the_training(tmp_path, monkeypatch):
    import lsrl_lab.runs
    seen = {}

    def train(cfg, run_dir, **options):
        seen.update(options)
        raise SystemExit(0)

    monkeypatch.setattr(lsrl_lab.runs, "train", train)
    with pytest.raises(SystemExit):
        main(["run", "--criterion", "none", "--preset", "smoke", "--out", str(tmp_path), "--threads", "2"])
    assert seen["threads"] == 2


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
    assert len(names) == 2
    assert names[0].startswith("gymic-fix-smoke-seed0-") and names[1].startswith("gymic-none-smoke-seed0-")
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
    assert (out / "report" / "fig5_mujoco.png").stat().st_size > 10_000  # report's figures: the one end of a batch
    assert (out / "report" / "mujoco_table1.md").is_file() and not (out / "grid_mujoco.png").exists()
    assert main(argv + ["--dry-run"]) == 0 and "of which 0 still to run" in capsys.readouterr().out
    # a subset of the criteria without None (run on its own, e.g. one per core): no table, no error
    assert main([a if a != "none,fix" else "fix" for a in argv]) == 0
    assert "2 runs are finished" in (printed := capsys.readouterr().out) and "Table 1 needs the None runs" in printed


# --- the parser's static tables, the estimate and the batch bar ------------------------------------------

def test_the_clis_static_tables_are_the_registrys_and_make_configs_names():
    """--help builds without torch from static tables: they must list what the library really accepts."""
    import re

    import lsrl_lab
    from lsrl_lab import cli, criteria
    from lsrl_lab.errors import LsrlError

    assert list(cli.CRITERIA) == criteria.available()
    assert set(cli.PRESETS) == set().union(*(lsrl_lab.domains.get(d).presets() for d in lsrl_lab.domains.names()))
    agents = {"gymic": "agent, gymic and atari (Rainbow)", "atari": "agent, gymic and atari (Rainbow)",
              "mujoco": "agent, mujoco (SAC)"}
    for env, domain in (("gymic", "gymic"), ("atari:Pong", "atari"), ("mujoco:Hopper", "mujoco")):
        for criterion in cli.CRITERIA:
            with pytest.raises(LsrlError) as e:  # make_config lists its valid names in the error
                lsrl_lab.make_config(env, criterion, preset="smoke", no_such_field=1)
            listed = re.search(r"valid fields: run: (.*); agent: (.*); criterion '\w+': (.*)\)$", str(e.value)).groups()
            run, agent, crit = (set(part.split(", ")) - {"none"} for part in listed)
            assert run == set(cli.SET_NAMES["run (every domain)"].split())
            assert agent == set(cli.SET_NAMES[agents[domain]].split()), domain
            assert crit == set(cli.SET_NAMES.get(f"criterion {criterion}", "").split()), criterion


def test_every_subcommand_help_has_examples_and_the_set_names(capsys):
    assert main(["--help"]) == 0
    top = capsys.readouterr().out
    assert "Reinforcement Learning', and place a criterion of your own among the shipped results." in top
    for command in ("run", "compare", "benchmark", "report", "lab", "exercises"):
        assert main([command, "--help"]) == 0
        text = capsys.readouterr().out
        assert f"examples:\n  lsrl-lab {command} " in text, command
        if command in ("run", "compare", "benchmark"):
            assert "{paper,learn,quick,smoke}" in text
            assert "criterion feature: batch_size recent" in text and "agent, mujoco (SAC): lr alpha" in text


def test_estimate_seconds_times_a_smoke_run_and_scales_it_to_the_budget():
    import lsrl_lab
    from lsrl_lab.batch import estimate_seconds, format_seconds
    paper = lsrl_lab.make_config("gymic", "fix", preset="paper")
    seconds = estimate_seconds(paper, device="cpu")
    assert 1 < seconds < 100_000          # 100K env steps at 1 to 100,000 env steps/s
    assert [format_seconds(s) for s in (40, 720, 57_600, 190_000)] == ["40 s", "12 min", "16.0 h", "2.2 days"]


def test_the_batch_bar_counts_the_env_steps_of_runs_in_progress(monkeypatch):
    """The bar of `compare --jobs 2` advances while runs train (it sat at 0/6 for minutes when it
    counted finished runs only), and reporting steps leaves every run's numbers as they are."""
    import tqdm.auto

    import lsrl_lab
    from conftest import assert_same_run
    from lsrl_lab import batch

    seen = []

    class Recording(tqdm.auto.tqdm):
        def update(self, n=1):
            super().update(n)
            seen.append((self.n, self.total))

    monkeypatch.setattr(tqdm.auto, "tqdm", Recording)
    monkeypatch.setattr(batch, "POLL_S", 0.02)
    configs = [lsrl_lab.make_config("gymic", c, preset="smoke", total_steps=1_500, learning_starts=200)
               for c in ("none", "fix")]
    pooled = lsrl_lab.compare(configs, None, jobs=2, progress=True)
    assert {total for _, total in seen} == {3_000}                    # the env steps of both runs
    assert seen[-1][0] == 3_000 and any(0 < n < 1_500 for n, _ in seen)  # seen mid-run, not only at the end
    for a, b in zip(pooled, lsrl_lab.compare(configs, None, jobs=1, progress=False)):
        assert_same_run(a, b)
