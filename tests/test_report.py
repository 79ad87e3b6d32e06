"""`lsrl-lab report` (lsrl_lab/reporting.py) and the criterion lab (lsrl_lab/criterion_lab.py): the tables carry
exactly the numbers `results` and `metrics` compute, every file is written, bad folders are refused before
anything is written, and a user's criterion file is trained at the shipped settings and placed in the row
without rerunning the shipped runs, or refused when the comparison would not be fair."""

import csv
import json
import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from conftest import TOY

matplotlib.use("Agg")

import lsrl_lab  # noqa: E402
from lsrl_lab import metrics  # noqa: E402
from lsrl_lab.cli import main  # noqa: E402
from lsrl_lab.criterion_lab import lab, load_criterion_file, shipped_results  # noqa: E402
from lsrl_lab.errors import LsrlError  # noqa: E402
from lsrl_lab.results import summarize_domain  # noqa: E402

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("report")



@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """A stand-in for results/gymic: smoke runs of None and FIX, seeds 0 and 1."""
    folder = tmp_path_factory.mktemp("shipped")
    configs = lsrl_lab.batch.configs_for(["gymic"], ["none", "fix"], "smoke", [0, 1])
    lsrl_lab.compare(configs, folder, jobs=2, progress=False)
    return folder


def test_report_tables_carry_the_library_numbers_and_every_file_is_written(shipped, tmp_path, capsys):
    assert main(["report", str(shipped), "--out", str(tmp_path / "rep")]) == 0
    printed = capsys.readouterr().out
    runs = lsrl_lab.load_runs(shipped)
    rows = {r["criterion"]: r for r in summarize_domain(runs)}
    plain = {r["criterion"]: r for r in summarize_domain(runs, log=False)}
    table = [line.split(",") for line in (tmp_path / "rep" / "gymic_table1.csv").read_text().splitlines()]
    assert table[0][:5] == ["criterion", "RSI (C^=None)", "RSI (C^=K)", "no-log RSI (C^=None)", "no-log RSI (C^=K)"]
    for name, log_none, log_k, plain_none, plain_k, _ in table[1:]:
        assert float(log_none) == pytest.approx(rows[name]["rsi"], abs=0.005)
        assert float(log_k) == pytest.approx(rows[name]["rsi_env_steps"], abs=0.005)
        assert float(plain_none) == pytest.approx(plain[name]["rsi"], rel=1e-3)
        assert float(plain_k) == pytest.approx(plain[name]["rsi_env_steps"], rel=1e-3)
    fix = [r for r in runs if r.config.criterion == "fix"]
    none = [r for r in runs if r.config.criterion == "none"]
    expected = metrics.rsi(np.mean([r.final_reward for r in fix]), np.mean([r.switching_cost for r in fix]),
                           np.mean([r.final_reward for r in none]), np.mean([r.switching_cost for r in none]),
                           log=False)
    assert float(table[2][3]) == pytest.approx(expected, rel=1e-3)  # the no-log RSI by hand, from Eq. 2
    names = {p.name for p in (tmp_path / "rep").iterdir()}
    flu = [line.split(",") for line in (tmp_path / "rep" / "gymic_fluctuation.csv").read_text().splitlines()]
    by_hand = {c: np.mean([metrics.fluctuation(r.eval_curve[:, 1]) for r in runs if r.config.criterion == c])
               for c in ("none", "fix")}
    assert [row[1] for row in flu[1:]] == ["none", "fix"]
    for row in flu[1:]:
        assert float(row[4].split(" ± ")[0]) == pytest.approx(by_hand[row[1]], abs=0.005)
        assert row[5] == ("-" if by_hand["none"] == 0 else f"{by_hand[row[1]] / by_hand['none']:.2f}")
    for stem in ("table1", "per_task", "fluctuation", "sigma_sweep", "ttest", "intervals"):
        assert {f"gymic_{stem}.md", f"gymic_{stem}.csv"} <= names
    assert {"fig1_gymic.png", "intervals_gymic.png"} <= names
    spans = list(csv.reader((tmp_path / "rep" / "gymic_intervals.csv").read_text().splitlines()))
    for task, name, n, mean, iqm, rsi in spans[1:]:  # each row's point value is the table's own number
        if task == "all (average)":
            assert float(rsi.split(" [")[0]) == pytest.approx(rows[name]["rsi"], abs=0.005)
            continue
        rewards = [r.final_reward for r in runs if r.config.criterion == name]
        assert int(n) == len(rewards) and float(mean) == pytest.approx(np.mean(rewards), abs=0.005)
        lo, hi = map(float, iqm.split(" [")[1].rstrip("]").split(", "))
        assert min(rewards) - 0.005 <= lo <= float(iqm.split(" [")[0]) <= hi <= max(rewards) + 0.005
    sweep = (tmp_path / "rep" / "gymic_sigma_sweep.csv").read_text().splitlines()
    assert sweep[0].split(",")[1:] == [f"sigma={s:g}" for s in metrics.DEFAULT_SIGMAS]
    assert "preset smoke: 2,000 env steps per run" in printed and "seeds 0, 1" in printed
    p = [line.split(",")[1:] for line in (tmp_path / "rep" / "gymic_ttest.csv").read_text().splitlines()[1:]]
    assert np.array_equal(np.array(p), np.array(p).T)


def test_report_refuses_folders_it_cannot_use_before_writing(shipped, tmp_path, capsys):
    assert main(["report", str(tmp_path / "missing")]) == 2
    assert "no folder" in capsys.readouterr().err
    only_fix = tmp_path / "only-fix"
    for run in shipped.glob("gymic-fix-*"):
        (only_fix / run.name).mkdir(parents=True)
        for f in run.iterdir():
            (only_fix / run.name / f.name).write_bytes(f.read_bytes())
    with pytest.raises(LsrlError, match="no 'none' runs"):
        lsrl_lab.report(only_fix)
    assert not (only_fix / "report").exists()


def test_lab_trains_only_the_new_criterion_and_places_it_in_the_row(shipped, tmp_path, capsys):
    (tmp_path / "every_n.py").write_text(TOY)
    before = {p: p.stat().st_mtime_ns for p in shipped.rglob("summary.json")}
    rc = main(["lab", str(tmp_path / "every_n.py"), "--results", str(shipped), "--out", str(tmp_path / "mine")])
    printed = capsys.readouterr().out
    assert rc == 0, printed
    assert {p: p.stat().st_mtime_ns for p in shipped.rglob("summary.json")} == before  # shipped: not rerun
    assert "every_n" not in lsrl_lab.criteria.available()  # the toy is registered only while the lab runs
    assert sorted(p.name for p in (tmp_path / "mine").glob("gymic-*")) == \
        ["gymic-every_n-smoke-seed0", "gymic-every_n-smoke-seed1"]
    assert "every_n: RSI" in printed and "rank" in printed and (tmp_path / "mine" / "lab_gymic.png").is_file()
    # the toy deploys every 250 steps after warm-up: its cost is what Eq. 1 gives for that rule
    cost = json.loads((tmp_path / "mine" / "gymic-every_n-smoke-seed0" / "summary.json").read_text())["switching_cost"]
    assert cost == len(range(500, 2001, 250))


def test_lab_refuses_an_unfair_comparison(shipped, tmp_path):
    (tmp_path / "every_n.py").write_text(TOY)
    toy = load_criterion_file(tmp_path / "every_n.py")
    copy = tmp_path / "copy"
    for run in shipped.iterdir():
        if run.is_dir() and not run.name.startswith("."):
            (copy / run.name).mkdir(parents=True)
            for f in run.iterdir():
                (copy / run.name / f.name).write_bytes(f.read_bytes())
    config = copy / "gymic-none-smoke-seed0" / "config.json"
    meta = json.loads(config.read_text())
    meta["versions"]["lsrl_lab"] = "0.0.1"
    config.write_text(json.dumps(meta))
    with pytest.raises(LsrlError, match="made with lsrl_lab 0.0.1, 0.1.0 and this is 0.1.0"):
        lab(toy, results=copy, dry_run=True)
    with pytest.raises(LsrlError, match="is taken"):
        lab(load_criterion_file(_renamed(tmp_path, "fix")), results=shipped, dry_run=True)
    with pytest.raises(LsrlError, match="not among the shipped seeds"):
        lab(toy, results=shipped, seeds=[7], dry_run=True)


def test_lab_refuses_runs_of_another_budget(shipped, tmp_path):
    (tmp_path / "every_n.py").write_text(TOY)
    longer = lsrl_lab.make_config("gymic", "none", preset="smoke", seed=0, total_steps=2_400)
    lsrl_lab.train(longer, tmp_path / "mixed" / "none-longer", progress=False)
    for run in shipped.glob("gymic-none-*"):
        (tmp_path / "mixed" / run.name).mkdir(parents=True)
        for f in run.iterdir():
            (tmp_path / "mixed" / run.name / f.name).write_bytes(f.read_bytes())
    with pytest.raises(LsrlError, match="do not share one setting .*run.total_steps: 2000 vs 2400"):
        lab(load_criterion_file(tmp_path / "every_n.py"), results=tmp_path / "mixed", dry_run=True)


def _renamed(tmp_path: Path, name: str) -> Path:
    path = tmp_path / f"{name}_clash.py"
    path.write_text(TOY.replace('name = "every_n"', f'name = "{name}"'))
    return path


@pytest.mark.skipif(not (shipped_results("gymic") / "gymic-none-paper-seed0").is_dir(), reason="no shipped GYMIC runs")
def test_lab_plans_the_shipped_gymic_row_at_its_budget(tmp_path):
    (tmp_path / "every_n.py").write_text(TOY)
    plan = lab(load_criterion_file(tmp_path / "every_n.py"), domain="gymic", dry_run=True).plan
    assert [c.seed for c in plan.configs] == [0, 1, 2]
    assert {(c.preset, c.total_steps, c.eval_every) for c in plan.configs} == {("paper", 100_000, 2_000)}
    assert {r.config.criterion for r in plan.shipped} >= {"none", "fix", "policy", "feature"}


def _quoted_tables() -> list[tuple[str, str, str]]:
    """(domain, table, quoted Markdown) of every `<!-- domain table: generated ... -->` block in results/README.md."""
    readme = shipped_results("gymic").parent / "README.md"
    if not readme.is_file():
        return []
    text = readme.read_text()
    return [(m.group(1), m.group(2),
             text[m.end():text.index(f"<!-- end {m.group(1)} {m.group(2)} -->", m.end())].strip())
            for m in re.finditer(r"<!-- (gymic|atari|mujoco) (\w+): generated by lsrl-lab report[^>]*-->\n", text)]


def test_the_readme_quotes_gymic_table1():
    assert ("gymic", "table1") in {(d, t) for d, t, _ in _quoted_tables()}


@pytest.mark.parametrize("domain, table, quoted", _quoted_tables(), ids=lambda v: v if len(v) < 12 else "")
def test_every_table_quoted_in_the_results_readme_is_what_report_prints(tmp_path, domain, table, quoted):
    """results/README.md's numbers are report's: a table quoted there equals what `lsrl-lab report
    results/<domain>` writes from the shipped folders now, and the report/ folder shipped beside them."""
    fresh = lsrl_lab.report(shipped_results(domain), out=tmp_path, figures=False)
    assert (tmp_path / f"{domain}_{table}.md").read_text().strip() == quoted
    assert (shipped_results(domain) / "report" / f"{domain}_{table}.md").read_text().strip() == quoted
    if domain == "gymic":
        criteria_shown = {r["criterion"].partition("-")[0] for r in fresh.domains["gymic"].rows}  # info-text: info's
        assert criteria_shown == {"none", "fix", "policy", "feature", "visitation", "info"}


def test_the_fluctuation_table_by_hand_and_runs_with_one_evaluation():
    """mean |change| between evaluations per run, averaged over seeds, against None's; a run with a
    single evaluation (Atari's smoke preset) has no change to measure and is left out, not an error."""
    from lsrl_lab.runs import RunResult

    def run(criterion, seed, returns):
        cfg = lsrl_lab.make_config("gymic", criterion, preset="smoke", seed=seed)
        steps = np.arange(1, len(returns) + 1) * 100.0
        return RunResult(config=cfg, switch_steps=np.zeros(0, np.int64), switch_forced=np.zeros(0, bool),
                         switch_statistic=np.zeros(0), eval_curve=np.column_stack([steps, returns]),
                         episode_returns=np.zeros((0, 2)), trace=np.zeros((0, 2)))

    runs = [run("none", 0, [0.0, 4.0, 2.0]), run("none", 1, [1.0, 1.0, 3.0]),   # 3 and 1: mean 2 ± 1
            run("fix", 0, [0.0, 6.0]), run("fix", 1, [5.0]),                     # 6 (seed 1 left out)
            run("policy", 0, [7.0])]                                            # nothing to measure
    assert lsrl_lab.reporting.fluctuation_table(runs).splitlines()[2:] == [
        "| gymic | none | 2 | 3 | 2.00 ± 1.00 | 1.00 |",
        "| gymic | fix | 1 | 1/2 | 6.00 ± 0.00 | 3.00 |",
        "| gymic | policy | 0 | 1 | - | - |"]


def test_coverage_and_task_table_describe_a_benchmark_still_under_way(shipped):
    """A figure drawn from part of a benchmark says what it rests on; the per-task table needs no full set."""
    runs = [r for r in lsrl_lab.runs.load_runs(shipped) if not (r.config.criterion == "fix" and r.config.seed == 1)]
    assert lsrl_lab.reporting.coverage(runs) == "gymic: none x2, fix x1"
    table = lsrl_lab.reporting.task_table(runs).splitlines()
    assert table[0] == "| task | criterion | seeds | reward R (last 10%) | switching cost C |"
    fix = next(r for r in runs if r.config.criterion == "fix")
    assert table[3] == f"| gymic | fix | 1 | {fix.final_reward:.2f} ± 0.00 | {float(fix.switching_cost):.1f} ± 0.0 |"


def test_table1_averages_over_the_tasks_that_hold_every_criterion():
    """A benchmark under way: Table 1 uses the complete tasks and names the others; with no complete task,
    the criteria every task holds."""
    from types import SimpleNamespace

    from lsrl_lab.reporting import _table1_runs

    def runs(spec):
        return [SimpleNamespace(config=SimpleNamespace(env=env, criterion=c, criterion_params={}))
                for env, cs in spec.items() for c in cs]
    hop, cheetah = "mujoco:Hopper", "mujoco:HalfCheetah"
    kept, left_out = _table1_runs(runs({hop: ["none", "fix", "policy"], cheetah: ["none"]}))
    assert {r.config.env for r in kept} == {hop} and len(kept) == 3
    assert left_out == "HalfCheetah (no fix, policy)"
    kept, left_out = _table1_runs(runs({hop: ["none", "fix"], cheetah: ["none", "policy"]}))
    assert sorted((r.config.env, r.config.criterion) for r in kept) == [(cheetah, "none"), (hop, "none")]
    assert left_out == "criteria not run on every task: fix, policy"
    kept, left_out = _table1_runs(runs({hop: ["none", "fix"], cheetah: ["none", "fix"]}))
    assert len(kept) == 4 and left_out == ""
