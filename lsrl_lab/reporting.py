"""The paper's tables and figures from any set of run folders: `lsrl-lab report FOLDER...` / `lsrl_lab.report(...)`.

Per domain (the runs are grouped by domain, whatever folders they came from):

- Table 1's row: the domain-average RSI of each criterion (Eq. 2) under both conventions for C-hat
  (the None run's cost; K minus the warm-up), and the no-log form of App. C.1 under both;
- Tables 2/3 style: each task's seed-mean reward R (last 10%) and switching cost C, with their spread;
- how much each criterion's evaluation curve fluctuates (mean |change| between evaluations, vs None's);
- the sigma sweep of App. C.2 (domain-average RSI for sigma_RSI = 0 ... 0.9);
- the matrix of Welch t-test p-values on switching costs, pooled over tasks and seeds (Sec. 5.2);
- stratified-bootstrap 95% intervals over runs of each task's R (interquartile mean) and of each
  criterion's RSI, per task and domain-averaged (`results.intervals`; beyond the paper), table and figure;
- the figures each domain names (`Domain.figures`): Fig. 1 (GYMIC), Fig. 3 and the Fig. 4 grid (Atari),
  the Fig. 5 grid (MuJoCo); a domain the paper does not have gets its reward and cost curves per task.

Tables are written as Markdown and CSV, figures as PNG, into `out` (default: <the one folder>/report);
`Report.text` is the printed summary. Nothing is computed here that `results` and `metrics` do not
define: this module only lays the numbers out. The budget of the runs is stated with every table.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from . import criteria, domains, metrics, plots
from .errors import LsrlError
from .results import domain_table, format_domain_table, group_by_env, intervals, row_of, summarize_domain
from .runs import RunResult, load_runs
from .shipped import shipped_results

__all__ = ["report", "Report", "DomainReport", "shipped_runs", "budget_of", "coverage", "task_table",
           "fluctuation_table"]


@dataclass
class DomainReport:
    """One domain's numbers, as tables (name -> rows) and the files written."""

    domain: str
    budget: str
    rows: list[dict]
    """Table 1's row: one dict per criterion."""
    tables: dict[str, list[list]] = field(default_factory=dict)
    """name -> [header, *rows] of every table written."""
    files: list[Path] = field(default_factory=list)
    left_out: str = ""
    """Tasks left out of Table 1 and the σ sweep for lacking criteria the others have (a benchmark under way)."""


@dataclass
class Report:
    out: Path
    domains: dict[str, DomainReport]
    text: str


def shipped_runs(domain: str) -> tuple[list[RunResult], str]:
    """The runs this repository ships under results/<domain> (`shipped.shipped_results`), and their budget
    in a few words, for captions: what the lessons draw the paper's figures from."""
    runs = load_runs(shipped_results(domain))
    return runs, budget_of(runs, short=True)


def budget_of(runs: list[RunResult], short: bool = False) -> str:
    """The budget the runs share, in words: preset, steps, warm-up, evaluation schedule, seeds, tasks
    (`short`: preset, steps and seeds, for a figure's title)."""
    presets = sorted({r.config.preset for r in runs})
    steps = sorted({r.config.total_steps for r in runs})
    warm = sorted({r.config.agent.learning_starts for r in runs})
    every = sorted({r.config.eval_every for r in runs})
    episodes = sorted({r.config.eval_episodes for r in runs})
    seeds = sorted({r.config.seed for r in runs})
    envs = list(dict.fromkeys(r.config.env for r in runs))
    unit = " / ".join(sorted({domains.of(e).step_unit for e in envs}))

    def one(values, fmt="{:,}"):
        return " / ".join(fmt.format(v) for v in values)
    if short:
        return f"preset {one(presets, '{}')}, {one(steps)} {unit}, seeds {', '.join(map(str, seeds))}"
    return (f"preset {one(presets, '{}')}: {one(steps)} {unit} per run ({one(warm)} warm-up), evaluation every "
            f"{one(every)} over {one(episodes)} episodes; seeds {', '.join(map(str, seeds))}; "
            f"{len(envs)} task(s): {', '.join(e.partition(':')[2] or e for e in envs)}; {len(runs)} runs")


def coverage(runs: list[RunResult]) -> str:
    """Which criteria and how many seeds the runs hold per task, e.g. "Hopper: none x2, fix x2, policy x1",
    so that a figure drawn from a benchmark still under way says what it rests on."""
    tasks: dict[str, dict[str, int]] = {}
    for r in runs:
        counts = tasks.setdefault(r.config.env.partition(":")[2] or r.config.env, {})
        counts[row_of(r)] = counts.get(row_of(r), 0) + 1
    return "; ".join(f"{task}: " + ", ".join(f"{c} x{counts[c]}" for c in _ordered(counts))
                     for task, counts in tasks.items())


def _ordered(names) -> list[str]:
    return sorted(names, key=criteria.row_order)


def _markdown(table: list[list]) -> str:
    header, *rows = table
    lines = ["| " + " | ".join(map(str, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(str, row)) + " |" for row in rows]
    return "\n".join(lines)


def _csv(table: list[list]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(table)
    return buf.getvalue()


def _table1(runs: list[RunResult], score: str) -> tuple[list[dict], list[list]]:
    log_rows = summarize_domain(runs, score=score)
    plain = {r["criterion"]: r for r in summarize_domain(runs, score=score, log=False)}
    header = ["criterion", "RSI (C^=None)", "RSI (C^=K)", "no-log RSI (C^=None)", "no-log RSI (C^=K)",
              "cost / None"]
    hns = all("hns_mean" in r for r in log_rows)
    header += ["mean HNS", "median HNS"] if hns else []
    table = [header]
    for r in log_rows:
        p = plain[r["criterion"]]
        r.update(rsi_nolog=p["rsi"], rsi_nolog_env_steps=p["rsi_env_steps"])
        row = [r["criterion"], f"{r['rsi']:.2f}", f"{r['rsi_env_steps']:.2f}", f"{p['rsi']:.4g}",
               f"{p['rsi_env_steps']:.4g}", f"{r['cost_vs_reference']:.4g}"]
        table.append(row + ([f"{r['hns_mean']:.3f}", f"{r['hns_median']:.3f}"] if hns else []))
    return log_rows, table


def _per_task(runs: list[RunResult]) -> list[list]:
    """Tables 2/3 style: per task and criterion, R and C as seed mean ± std (population std over seeds)."""
    by_env = group_by_env(runs)
    names = _ordered({row_of(r) for r in runs})
    table = [["task", "criterion", "seeds", "reward R (last 10%)", "switching cost C"]]
    for env, env_runs in by_env.items():
        for name in names:
            rs = [r for r in env_runs if row_of(r) == name]
            if not rs:
                continue
            rewards = np.array([r.final_reward for r in rs])
            costs = np.array([r.switching_cost for r in rs], dtype=float)
            table.append([env.partition(":")[2] or env, name, len(rs), f"{rewards.mean():.2f} ± {rewards.std():.2f}",
                          f"{costs.mean():.1f} ± {costs.std():.1f}"])
    return table


def _fluctuation(runs: list[RunResult]) -> list[list]:
    """Per task and criterion: the seed mean of each run's mean |R_{k+1} - R_k| (metrics.fluctuation;
    protocol §5), its spread, and its ratio to None's on the same task; runs with a single evaluation
    have no change to measure and are left out (a criterion with no other run shows "-")."""
    table = [["task", "criterion", "seeds", "evaluations", "mean absolute change between evaluations", "vs None"]]
    names = _ordered({row_of(r) for r in runs})
    for env, env_runs in group_by_env(runs).items():
        per = {n: np.array([metrics.fluctuation(r.eval_curve[:, 1]) for r in env_runs  # >= 2 evaluations
                            if row_of(r) == n and len(r.eval_curve) >= 2]) for n in names}
        ref = float(per["none"].mean()) if len(per.get("none", [])) else float("nan")
        for n in names:
            evals = sorted({len(r.eval_curve) for r in env_runs if row_of(r) == n})
            if not evals:
                continue
            if not len(per[n]):
                table.append([env.partition(":")[2] or env, n, 0, "/".join(map(str, evals)), "-", "-"])
                continue
            ratio = f"{per[n].mean() / ref:.2f}" if ref > 0 else "-"
            table.append([env.partition(":")[2] or env, n, len(per[n]), "/".join(map(str, evals)),
                          f"{per[n].mean():.2f} ± {per[n].std():.2f}", ratio])
    return table


def _table1_runs(runs: list[RunResult]) -> tuple[list[RunResult], str]:
    """The runs Table 1 can average over, and what is left out: the tasks holding every criterion of the
    domain's runs; if no task holds them all, every task with the criteria they all share."""
    by_env = group_by_env(runs)
    have = {env: {row_of(r) for r in rs} for env, rs in by_env.items()}
    every = set().union(*have.values())
    complete = [env for env in by_env if have[env] == every]
    if complete:
        keep = [r for r in runs if r.config.env in complete]
        gaps = [f"{env.partition(':')[2] or env} (no {', '.join(_ordered(every - have[env]))})"
                for env in by_env if env not in complete]
        return keep, "; ".join(gaps)
    shared = set.intersection(*have.values())
    dropped = _ordered(every - shared)
    return [r for r in runs if row_of(r) in shared], f"criteria not run on every task: {', '.join(dropped)}"


def task_table(runs: list[RunResult]) -> str:
    """The Tables 2/3-style per-task table as Markdown; unlike Table 1 it needs no complete set of criteria."""
    return _markdown(_per_task(runs))


def fluctuation_table(runs: list[RunResult]) -> str:
    """The fluctuation table (protocol §5) as Markdown; like the per-task table it needs no complete set."""
    return _markdown(_fluctuation(runs))


def _sigma_sweep(runs: list[RunResult], score: str, sigmas: Sequence[float]) -> list[list]:
    table, _ = domain_table(runs, score=score)
    sweep = metrics.sigma_sweep(table, sigmas=sigmas)
    out = [["criterion", *[f"sigma={s:g}" for s in sigmas]]]
    out += [[name, *[f"{sweep[name][float(s)]:.2f}" for s in sigmas]] for name in _ordered(sweep)]
    return out


def _intervals(rows: list[dict]) -> list[list]:
    """The bootstrap intervals as a table: per task R's IQM and RSI, then the domain averages ("all")."""
    table = [["task", "criterion", "runs", "R mean", "R IQM [95% CI]", "RSI (C^=None) [95% CI]"]]
    for r in rows:
        rsi = f"{r['rsi']:.2f} [{r['rsi_ci'][0]:.2f}, {r['rsi_ci'][1]:.2f}]"
        if r["env"] == "all":
            table.append(["all (average)", r["criterion"], f"{r['envs']} tasks", "", "", rsi])
        else:
            iq, (lo, hi) = r["reward_iqm"], r["reward_ci"]
            table.append([r["env"].partition(":")[2] or r["env"], r["criterion"], r["seeds"], f"{r['reward_mean']:.2f}",
                          f"{iq:.2f} [{lo:.2f}, {hi:.2f}]", rsi])
    return table


def _ttests(runs: list[RunResult]) -> list[list] | None:
    pooled: dict[str, list[float]] = {}
    for name in _ordered({row_of(r) for r in runs}):
        pooled[name] = [float(r.switching_cost) for r in runs if row_of(r) == name]
    if any(len(v) < 2 for v in pooled.values()):
        return None  # a t-test needs >= 2 runs per criterion
    names, p = metrics.welch_pvalues(pooled)
    return [["p-value", *names]] + [[a, *[f"{p[i, j]:.3g}" for j in range(len(names))]] for i, a in enumerate(names)]


def _figures(domain: str, runs: list[RunResult], spans: list[dict], out: Path) -> list[Path]:
    """The domain's own figures (`Domain.report_figures`), then the bootstrap intervals."""
    short = budget_of(runs, short=True)
    import matplotlib.pyplot as plt

    files, drawn = [], []
    for figure in domains.get(domain).report_figures():
        files.append(out / figure.file)
        drawn.append(figure.draw(runs, files[-1], f"{figure.title} ({short})"))
    files.append(out / f"intervals_{domain}.png")
    drawn.append(plots.plot_intervals(spans, files[-1], title=f"{domain}: 95% bootstrap intervals over runs ({short})"))
    for fig in drawn:  # written to files: nothing keeps them open
        plt.close(fig)
    return files


def _write(out: Path, name: str, table: list[list], files: list[Path]) -> None:
    for suffix, text in ((".md", _markdown(table) + "\n"), (".csv", _csv(table))):
        path = out / f"{name}{suffix}"
        path.write_text(text)
        files.append(path)


def report(*folders: str | os.PathLike, out: str | os.PathLike | None = None, score: str = "raw",
           sigmas: Sequence[float] = metrics.DEFAULT_SIGMAS, figures: bool = True) -> Report:
    """Tables and figures for every domain in `folders` (see the module docstring); returns the Report.

    `score` is the scale of Atari's reward test ("raw" game scores or "hns"); `out` defaults to
    <folder>/report for one folder, ./report for several.
    """
    if not folders:
        raise LsrlError("report needs at least one folder of run folders (e.g. lsrl-lab report results/gymic)")
    runs = [r for folder in folders for r in load_runs(folder)]
    if not runs:
        raise LsrlError(f"no run folders under {', '.join(map(str, folders))} (a run folder holds summary.json)")
    by_domain: dict[str, list[RunResult]] = {}
    for r in runs:
        by_domain.setdefault(domains.domain_of(r.config.env), []).append(r)
    for domain, rs in by_domain.items():  # refuse before writing anything
        budgets = sorted({(r.config.preset, r.config.total_steps) for r in rs})
        if len(budgets) > 1:
            raise LsrlError(f"the {domain} runs have {len(budgets)} budgets ("
                            + ", ".join(f"{p} {k:,} steps" for p, k in budgets) + "): a table averages runs of "
                            "one budget, so give report the folders of one (keep each budget in a folder of its own)")
        for env, env_runs in group_by_env(rs).items():
            if not any(r.config.criterion == "none" for r in env_runs):
                raise LsrlError(f"{env}: no 'none' runs, which every RSI needs as its reference "
                                f"(add the None runs of {env} to the folders)")
    out = Path(out) if out is not None else (Path(folders[0]) / "report" if len(folders) == 1 else Path("report"))
    out.mkdir(parents=True, exist_ok=True)
    reports, text = {}, []
    for domain in sorted(by_domain, key=domains.names().index):
        rs = by_domain[domain]
        scale = score if domains.get(domain).human_score else "raw"
        budget = budget_of(rs)
        averaged, left_out = _table1_runs(rs)
        rows, table1 = _table1(averaged, scale)
        d = DomainReport(domain, budget, rows, left_out=left_out)
        spans = intervals(averaged)
        d.tables = {"table1": table1, "per_task": _per_task(rs), "fluctuation": _fluctuation(rs),
                    "sigma_sweep": _sigma_sweep(averaged, scale, sigmas),
                    "intervals": _intervals(spans)}
        ttest = _ttests(rs)
        if ttest is not None:
            d.tables["ttest"] = ttest
        for name, table in d.tables.items():
            _write(out, f"{domain}_{name}", table, d.files)
        if figures:
            d.files += _figures(domain, rs, spans, out)
        reports[domain] = d
        text += [f"== {domain}: {budget}"]
        if left_out:
            text += [f"Table 1 and the sigma sweep leave out, as incomplete: {left_out}"]
        text += [format_domain_table(rows), ""]
        text += ["no-log RSI (App. C.1): " + ", ".join(f"{r['criterion']} {r['rsi_nolog']:.4g} / "
                                                        f"{r['rsi_nolog_env_steps']:.4g}" for r in rows)]
        if ttest is None:
            text += ["t-tests: left out (a criterion has fewer than 2 runs)"]
        else:
            names = ttest[0][1:]
            same = [f"{a}-{b}" for i, a in enumerate(names) for j, b in enumerate(names)
                    if i < j and float(ttest[i + 1][j + 1]) >= 0.05]
            text += ["pairs with no significant cost difference (Welch p >= 0.05): " + (", ".join(same) or "none")]
        text += [f"files: {', '.join(p.name for p in d.files)} in {out}", ""]
    return Report(out, reports, "\n".join(text).rstrip())
