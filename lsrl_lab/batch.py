"""Batches of runs: `compare` (several configs in a process pool) and `benchmark` (a whole domain, resumable
and shardable, then Table 1's row and its figures). The CLI's `compare` and `benchmark` call these; so do
the lessons. Taught in notebooks/02_gymic, 03_atari and 04_mujoco.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from . import criteria as criteria_registry
from .config import Config, make_config
from .envs import MUJOCO_TASKS, canonical_env
from .errors import LsrlError, is_count, require
from .runs import RunResult, finished_run, load_runs, run_name, train

__all__ = ["compare", "configs_for", "domain_envs", "plan_benchmark", "benchmark", "BenchmarkPlan",
           "BenchmarkReport"]


def _train_job(args):
    config, run_dir = args
    return train(config, run_dir, progress=False)


def compare(configs: list[Config], out_dir: str | os.PathLike | None = None, jobs: int = 1,
            resume: bool = False, progress: bool = True) -> list[RunResult]:
    """Train several configs (e.g. criteria x seeds, or a whole domain), `jobs` at a time in separate processes.

    Each run goes to out_dir/run_name(config). With resume=True a run whose folder already holds the
    same config is loaded instead of retrained, so an interrupted benchmark picks up where it stopped.
    """
    from tqdm.auto import tqdm

    require(is_count(jobs), f"jobs must be >= 1 (runs at a time, --jobs), got {jobs!r}")
    dirs = [None if out_dir is None else Path(out_dir) / run_name(c) for c in configs]
    results = [finished_run(c, d) if resume else None for c, d in zip(configs, dirs)]
    todo = [i for i, r in enumerate(results) if r is None]
    if jobs == 1:
        for i in todo:
            results[i] = train(configs[i], dirs[i], progress=progress)
        return results
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(_train_job, (configs[i], dirs[i])): i for i in todo}
        with tqdm(total=len(todo), desc="runs", unit="run", disable=not progress) as bar:
            for fut in as_completed(futures):
                r = results[futures[fut]] = fut.result()
                bar.set_postfix_str(f"{r.config.env}/{r.config.criterion}/seed{r.config.seed}: cost {r.switching_cost}")
                bar.update(1)
    return results


def for_criterion(criterion: str, overrides: dict) -> dict:
    """The overrides that apply to `criterion`: another criterion's parameter (say n of fix) is skipped
    when several criteria share one set of overrides, so `n=200, sigma_f=0.98` tunes fix and feature at once."""
    own = set(criteria_registry.parameters(criterion))
    others = {p for c in criteria_registry.available() for p in criteria_registry.parameters(c)} - own
    return {k: v for k, v in overrides.items() if k not in others}


def configs_for(envs: Sequence[str], criteria: Sequence[str], preset: str, seeds: Sequence[int],
                overrides: dict | None = None) -> list[Config]:
    """Every env x criterion x seed config, in that order; shared overrides go where they apply."""
    if not envs or not criteria or not seeds:
        raise LsrlError("a batch needs at least one env, one criterion and one seed")
    overrides = overrides or {}
    return [make_config(e, c, preset=preset, seed=s, **for_criterion(c, overrides))
            for e in envs for c in criteria for s in seeds]


def domain_envs(domain: str, envs: Sequence[str] | None = None) -> list[str]:
    """The envs of a domain (Atari: the 56 games; MuJoCo: the 6 tasks), or the named subset of them."""
    if domain not in ("gymic", "atari", "mujoco"):
        raise LsrlError(f"unknown domain {domain!r}; choose gymic, atari or mujoco")
    if envs:
        prefix = "" if domain == "gymic" else f"{domain}:"
        return [canonical_env(prefix + e.strip()) for e in envs if e.strip()]
    if domain == "atari":
        from .envs.atari import GAMES
        return [f"atari:{g}" for g in GAMES]
    return ["gymic"] if domain == "gymic" else [f"mujoco:{t}" for t in MUJOCO_TASKS]


@dataclass
class BenchmarkPlan:
    """The runs of a benchmark: all of them, this shard's, and this shard's still to train."""

    domain: str
    out: Path
    configs: list[Config]
    mine: list[Config]
    todo: list[Config]
    shape: tuple[int, int, int]
    """(envs, criteria, seeds)."""


@dataclass
class BenchmarkReport:
    """What `benchmark` did: its plan, the finished runs, and (once all are in) Table 1's row and figures."""

    plan: BenchmarkPlan
    results: list[RunResult] = field(default_factory=list)
    rows: list[dict] | None = None
    table: str | None = None
    figures: list[Path] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return len(self.results) == len(self.plan.configs)


def plan_benchmark(domain: str, *, envs: Sequence[str] | None = None, criteria: Sequence[str] | None = None,
                   preset: str = "paper", seeds: Sequence[int] = (0, 1, 2), shard: tuple[int, int] = (0, 1),
                   out: str | os.PathLike | None = None, overrides: dict | None = None) -> BenchmarkPlan:
    """Every env x criterion x seed of a domain, the K-th of N slices of it, and what is not finished yet."""
    k, n = shard
    if not (n >= 1 and 0 <= k < n):
        raise LsrlError(f"shard K/N needs 0 <= K < N, got {k}/{n}")
    names = domain_envs(domain, envs)
    crits = list(criteria or criteria_registry.available())
    configs = configs_for(names, crits, preset, seeds, overrides)
    out = Path(out or f"runs/benchmark-{domain}-{preset}")
    mine = configs[k::n]
    todo = [c for c in mine if finished_run(c, out / run_name(c)) is None]
    return BenchmarkPlan(domain, out, configs, mine, todo, (len(names), len(crits), len(seeds)))


def benchmark(domain: str, *, jobs: int = 2, dry_run: bool = False, progress: bool = True,
              **plan_args) -> BenchmarkReport:
    """Run (or resume) this shard of a domain's benchmark; once every run is in, Table 1's row and figures.

    `plan_args` are those of `plan_benchmark`. The row is written to out/rsi_table.txt; the figures
    (Atari: Fig. 3 and the Fig. 4 grid; MuJoCo: the Fig. 5 grid) beside it.
    """
    from . import plots
    from .results import format_domain_table, summarize_domain

    plan = plan_benchmark(domain, **plan_args)
    report = BenchmarkReport(plan)
    if dry_run:
        return report
    compare(plan.mine, plan.out, jobs=jobs, resume=True, progress=progress)
    wanted = {run_name(c): c for c in plan.configs}
    report.results = [r for r in load_runs(plan.out) if wanted.get(run_name(r.config)) == r.config]
    if not report.complete:
        return report
    report.rows = summarize_domain(report.results)
    report.table = format_domain_table(report.rows)
    (plan.out / "rsi_table.txt").write_text(report.table + "\n")
    if domain == "atari":
        report.figures.append(plan.out / "fig3_atari_mean.png")
        plots.plot_atari_summary(report.results, report.figures[-1])
    report.figures.append(plan.out / f"grid_{domain}.png")
    plots.plot_grid(report.results, path=report.figures[-1], ncols=8 if domain == "atari" else 3)
    return report
