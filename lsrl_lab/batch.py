"""Batches of runs: `compare` (several configs in a process pool) and `benchmark` (a whole domain, resumable
and shardable, then Table 1's row and its figures). The CLI's `compare` and `benchmark` call these; so do
the lessons. Taught in notebooks/02_gymic, 03_atari and 04_mujoco.
"""

from __future__ import annotations

import importlib
import json
import os
import signal
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from . import criteria as criteria_registry
from . import domains
from .config import Config, make_config
from .errors import LsrlError, is_count, require
from .execution import Execution
from .runs import RunResult, checkpoint_folder, finished_run, load_runs, run_name, train

__all__ = ["compare", "configs_for", "domain_envs", "plan_benchmark", "benchmark", "BenchmarkPlan",
           "BenchmarkReport", "RunsFailed", "Interrupted", "require_extras", "estimate_seconds", "format_seconds"]

POLL_S = 0.5
"""How often the batch bar of `compare` reads the env steps its workers have reached."""


class RunsFailed(LsrlError):
    """Some runs of a batch raised; the others finished. `results` has None where a run failed."""

    def __init__(self, results: list, failures: dict):
        self.results, self.failures = results, failures
        names = "; ".join(f"{f['env']}/{f['criterion']}/seed{f['seed']}: {f['error']}" for f in failures.values())
        super().__init__(f"{len(failures)} of {len(results)} runs failed ({names}); the others finished")


class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped a batch: running runs were stopped (their last checkpoint kept), queued ones never started."""

    def __init__(self, finished: int, total: int, out_dir):
        self.finished, self.total, self.out_dir = finished, total, out_dir
        super().__init__(f"{finished} of {total} runs finished" + (f" in {out_dir}" if out_dir else ""))


class _Reporter:
    """A tqdm-like `progress` for `train`: the loop's env step (every 500 steps and the last) goes to `report`."""

    def __init__(self, report):
        self.n, self.report = 0, report

    def set_postfix(self, *args, **kwargs):
        pass

    def update(self, steps: int) -> None:
        self.n += steps
        self.report(self.n)


def require_extras(envs) -> None:
    """Refuse, in one line and before any run starts, envs whose optional extra is not installed."""
    first = {}  # the first env of each domain, to name in the error
    for e in envs:
        first.setdefault(domains.domain_of(e), e)
    for domain, env in first.items():
        for module in domains.get(domain).requires:
            try:
                importlib.import_module(module)
            except ImportError:
                raise LsrlError(f'{env} needs the {domain} extra ({module} is missing): pip install -e ".[{domain}]" '
                                f'(in a clone of the repository; elsewhere pip install "lsrl_lab[{domain}]")') from None


def estimate_seconds(config: Config, device: str = "auto") -> float:
    """Seconds `config`'s training steps would take on this machine, measured now (evaluations not counted).

    Times 1,500 env steps of the smoke preset of the same env and criterion and extrapolates the rate of
    its learning steps (those between env steps 500 and 1,000: past every smoke warm-up, before the one
    closing evaluation) to config.total_steps, as benchmarks/common.py's `loop_sps` does.
    """
    probe = make_config(config.env, config.criterion, preset="smoke", seed=config.seed, total_steps=1_500,
                        eval_every=1_500, eval_episodes=1)
    marks = []
    train(probe, progress=_Reporter(lambda k: marks.append((k, time.perf_counter()))), device=device)
    (k0, t0), (k1, t1) = marks[0], marks[-2]  # env steps 500 and 1,000
    return (t1 - t0) / (k1 - k0) * config.total_steps


def format_seconds(seconds: float) -> str:
    """A duration in the unit that reads best: 40 s, 12 min, 3.4 h, 2.1 days."""
    for unit, size in (("days", 86_400), ("h", 3_600)):
        if seconds >= 2 * size:
            return f"{seconds / size:.1f} {unit}"
    return f"{seconds / 60:.0f} min" if seconds >= 120 else f"{seconds:.0f} s"


_STEPS = None
"""In a pool worker: the env steps each run of the batch has reached (a shared array, one slot per run)."""


def _worker_init(parent: int, steps=None) -> None:
    """In each worker: die with the parent (Linux PR_SET_PDEATHSIG), and leave Ctrl-C to the parent."""
    global _STEPS
    _STEPS = steps
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # not Linux: a worker of a killed parent finishes its current run
    if os.getppid() != parent:  # the parent died before the line above took effect
        os._exit(1)


def _train_job(config: Config, run_dir, execution: Execution, slot: int):
    """One run in a pool worker; its env steps go to the batch's shared counter."""
    progress = _Reporter(lambda k: _STEPS.__setitem__(slot, k)) if _STEPS is not None else False
    return train(config, run_dir, execution=Execution.of(execution, progress=progress))


def _failure(config: Config, error: BaseException) -> dict:
    return {"env": config.env, "criterion": config.criterion, "seed": config.seed,
            "error": f"{type(error).__name__}: {error}",
            "traceback": "".join(traceback.format_exception(type(error), error, error.__traceback__))}


def _refuse_existing(configs: list[Config], dirs: list, checkpoint_dirs: list, resume: bool,
                     overwrite: bool) -> None:
    """Before any work: the same run twice, or runs that would silently replace finished folders."""
    names = [run_name(c) for c in configs]
    twice = sorted({n for n in names if names.count(n) > 1})
    require(not twice, f"the batch holds the same run twice ({', '.join(twice)}); drop the duplicated "
                       f"seeds or criteria")
    if resume or overwrite or dirs[0] is None:
        return
    taken = [d for d, c in zip(dirs, checkpoint_dirs) if d.exists() or (c is not None and c.exists())]
    if taken:
        raise LsrlError(f"{len(taken)} run folder(s) or checkpoints exist already, e.g. {taken[0]} (pass --resume "
                        f"to keep them, or --overwrite to train them again)")


def compare(configs: list[Config], out_dir: str | os.PathLike | None = None, jobs: int = 1,
            resume: bool = False, progress: bool = True, overwrite: bool = False, *, executor: str = "local",
            ray_address: str | None = None, gpus_per_run: float | None = None, device: str = "auto",
            checkpoint_dir: str | os.PathLike | None = None, max_retries: int = 3,
            threads: int = 1, execution: Execution | None = None) -> list[RunResult]:
    """Train several configs (e.g. criteria x seeds, or a whole domain), `jobs` at a time in separate processes.

    Each run goes to out_dir/run_name(config). With resume=True a run whose folder already holds the
    same config is loaded instead of retrained and an unfinished one continues from its checkpoint, so
    an interrupted benchmark picks up where it stopped. A run that raises does not stop the others: it
    is recorded (out_dir/<run name>.failed.json, with the traceback) and `RunsFailed` is raised at the
    end with every finished result. Ctrl-C stops the batch at once (`Interrupted`); workers also exit
    when the parent process dies.

    `executor="ray"` runs each config as a Ray task instead (`cluster.run_tasks`: on the cluster at
    `ray_address`, or a local Ray started for the call, `jobs` runs at a time): a lost worker is retried up
    to `max_retries` times from the run's newest checkpoint, and the driver writes every run folder.
    Checkpoints go to checkpoint_dir/<run name> (default: out_dir/.checkpoints/<run name>); on a cluster
    that folder must be shared storage. `device` is where each run's networks live (see `devices`).
    `threads` is each run's torch threads: it changes the speed, not the run (a fixed seed gives the
    same numbers at 1 and 2 threads, tests/test_devices.py); give jobs x threads <= the cores. These
    options make one `Execution` (`execution=` gives it whole instead), which every run's `train` gets,
    with its own checkpoint folder, whichever executor runs it.
    """
    require(is_count(jobs), f"jobs must be >= 1, got {jobs!r} (runs at a time, e.g. --jobs 2)")
    ex = execution or Execution(resume=resume, progress=progress, overwrite=overwrite, device=device, threads=threads)
    require(executor in ("local", "ray"), f"unknown executor {executor!r} (choose local or ray)")
    require(executor == "ray" or ray_address is None,
            "--ray-address needs --executor ray (add --executor ray, or drop --ray-address)")
    require(is_count(max_retries, 0), f"max_retries must be an integer >= 0, got {max_retries!r}")
    require(gpus_per_run is None or (executor == "ray" and gpus_per_run >= 0),
            f"--gpus-per-run needs --executor ray and a number >= 0, got {gpus_per_run!r} "
            f"(a fraction such as 0.25 lets four runs share one GPU)")
    if executor == "ray":
        from .cluster import import_ray
        import_ray()  # a missing extra is one line, before any work
    else:
        require_extras(c.env for c in configs)  # on Ray the workers' installs count, not this machine's
    from .devices import check_device, resolve_device
    if executor == "ray":
        check_device(ex.device)    # the workers' GPUs count, not this machine's
    else:
        resolve_device(ex.device)  # an unusable device is refused before any run starts
    dirs = [None if out_dir is None else Path(out_dir) / run_name(c) for c in configs]
    checkpoint_dirs = [Path(checkpoint_dir) / run_name(c) if checkpoint_dir is not None
                       else None if d is None else checkpoint_folder(d) for c, d in zip(configs, dirs)]
    _refuse_existing(configs, dirs, checkpoint_dirs, ex.resume, ex.overwrite)
    results = [finished_run(c, d) if ex.resume else None for c, d in zip(configs, dirs)]
    todo = [i for i, r in enumerate(results) if r is None]
    runs = {i: Execution.of(ex, checkpoint_dir=checkpoint_dirs[i]) for i in todo}  # each run's own folder
    failures: dict[int, dict] = {}
    if executor == "ray":
        _ray(configs, dirs, runs, results, failures, out_dir,
             dict(address=ray_address, jobs=jobs, gpus=gpus_per_run, max_retries=max_retries))
    elif jobs == 1:
        for i in todo:
            try:
                results[i] = train(configs[i], dirs[i], execution=runs[i])
            except Exception as e:  # noqa: BLE001  (one run's failure is recorded; the batch goes on)
                failures[i] = _failure(configs[i], e)
    else:
        _pool(configs, dirs, runs, results, failures, jobs, out_dir)
    for i, d in enumerate(dirs):
        if d is not None and results[i] is not None:
            d.with_name(d.name + ".failed.json").unlink(missing_ok=True)
    if failures:
        for i, record in failures.items():
            if dirs[i] is not None:
                dirs[i].parent.mkdir(parents=True, exist_ok=True)
                dirs[i].with_name(dirs[i].name + ".failed.json").write_text(json.dumps(record, indent=2))
        raise RunsFailed(results, failures)
    return results


def _ray(configs, dirs, runs: dict[int, Execution], results, failures, out_dir, options) -> None:
    """The Ray executor of `compare`: every task resumes from its checkpoint (so a retry does), and the
    driver writes each run folder as its result arrives."""
    import shutil

    from .cluster import run_tasks
    from .runs import save_run

    todo = list(runs)
    if todo and runs[todo[0]].overwrite:  # start over: a task always resumes, so old checkpoints must go first
        for i in todo:
            if runs[i].checkpoint_dir is not None:
                shutil.rmtree(runs[i].checkpoint_dir, ignore_errors=True)
    try:
        for j, result, error in run_tasks([configs[i] for i in todo], [runs[i] for i in todo], **options):
            i = todo[j]
            if error is not None:
                failures[i] = _failure(configs[i], error)
                continue
            results[i] = result
            if dirs[i] is not None:
                save_run(result, dirs[i])
    except KeyboardInterrupt:
        raise Interrupted(sum(r is not None for r in results), len(results), out_dir) from None


def _pool(configs, dirs, runs: dict[int, Execution], results, failures, jobs: int, out_dir) -> None:
    """The process pool of `compare`: fills results / failures; Ctrl-C stops every worker at once."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from tqdm.auto import tqdm

    # the bar counts env steps, those of runs in progress included: each worker writes its run's step
    # into its slot of a shared array, and the bar reads their sum every POLL_S seconds
    context = multiprocessing.get_context("spawn")
    steps = context.RawArray("q", len(configs))
    pool = ProcessPoolExecutor(jobs, mp_context=context, initializer=_worker_init, initargs=(os.getpid(), steps))
    todo, progress = list(runs), any(bool(ex.progress) for ex in runs.values())
    try:
        futures = {pool.submit(_train_job, configs[i], dirs[i], runs[i], i): i for i in todo}
        pending = set(futures)
        with tqdm(total=sum(configs[i].total_steps for i in todo), desc=f"{len(todo)} runs", unit="step",
                  unit_scale=True, disable=not progress) as bar:
            while pending:
                done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = futures[fut]
                    c = configs[i]
                    try:
                        r = results[i] = fut.result()
                        what = f"cost {r.switching_cost}"
                    except Exception as e:  # noqa: BLE001
                        failures[i] = _failure(c, e)
                        what = "FAILED"
                    steps[i] = c.total_steps  # a run that failed or was loaded counts as done
                    bar.set_postfix_str(f"{len(futures) - len(pending)}/{len(todo)} runs done; "
                                        f"{c.env}/{c.criterion}/seed{c.seed}: {what}")
                reached = sum(steps[i] for i in todo)
                if reached > bar.n:
                    bar.update(reached - bar.n)
    except KeyboardInterrupt:
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)  # returns at once: its workers are gone
        raise Interrupted(sum(r is not None for r in results), len(results), out_dir) from None
    pool.shutdown()


def for_criterion(criterion: str, overrides: dict) -> dict:
    """The overrides that apply to `criterion`: another criterion's parameter (say n of fix) is skipped
    when several criteria share one set of overrides, so `n=200, sigma_f=0.98` tunes fix and feature at once."""
    own = set(criteria_registry.parameters(criterion))
    others = {p for c in criteria_registry.available() for p in criteria_registry.parameters(c)} - own
    return {k: v for k, v in overrides.items() if k not in others}


def configs_for(envs: Sequence[str], criteria: Sequence[str], preset: str, seeds: Sequence[int],
                overrides: dict | None = None) -> list[Config]:
    """Every env x criterion x seed config, in that order; shared overrides go where they apply."""
    for what, items, example in (("env", envs, "gymic"), ("criterion", criteria, "none,feature"),
                                 ("seed", seeds, "0 1 2")):
        require(len(items) > 0, f"no {what} given (e.g. {example})")
        twice = sorted({str(x) for x in items if list(items).count(x) > 1})
        require(not twice, f"{what} {', '.join(twice)} is listed twice (each run once: drop the repeat)")
    overrides = overrides or {}
    return [make_config(e, c, preset=preset, seed=s, **for_criterion(c, overrides))
            for e in envs for c in criteria for s in seeds]


def domain_envs(domain: str, envs: Sequence[str] | None = None) -> list[str]:
    """The envs of a domain (Atari: the 56 games; MuJoCo: the 6 tasks), or the named subset of them."""
    return domains.get(domain).envs(envs)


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
    failures: list[dict] = field(default_factory=list)
    """One record (env, criterion, seed, error, traceback) per run of this shard that raised."""
    note: str = ""
    """Why a complete set has no table (its criteria lack None, RSI's reference)."""

    @property
    def complete(self) -> bool:
        return len(self.results) == len(self.plan.configs)


def plan_benchmark(domain: str, *, envs: Sequence[str] | None = None, criteria: Sequence[str] | None = None,
                   preset: str = "paper", seeds: Sequence[int] = (0, 1, 2), shard: tuple[int, int] = (0, 1),
                   out: str | os.PathLike | None = None, overrides: dict | None = None) -> BenchmarkPlan:
    """Every env x criterion x seed of a domain, the K-th of N slices of it, and what is not finished yet."""
    k, n = shard
    if not (n >= 1 and 0 <= k < n):
        raise LsrlError(f"shard K/N needs 0 <= K < N, got {k}/{n} (e.g. --shard 0/4 for the first of four machines)")
    names = domain_envs(domain, envs)
    crits = list(criteria or criteria_registry.available())
    configs = configs_for(names, crits, preset, seeds, overrides)
    out = Path(out or f"runs/benchmark-{domain}-{preset}")
    mine = configs[k::n]
    todo = [c for c in mine if finished_run(c, out / run_name(c)) is None]
    return BenchmarkPlan(domain, out, configs, mine, todo, (len(names), len(crits), len(seeds)))


def benchmark(domain: str, *, jobs: int = 2, dry_run: bool = False, progress: bool = True,
              executor: str = "local", ray_address: str | None = None, gpus_per_run: float | None = None,
              device: str = "auto", checkpoint_dir: str | os.PathLike | None = None, threads: int = 1,
              figures: bool = True, **plan_args) -> BenchmarkReport:
    """Run (or resume) this shard of a domain's benchmark; once every run is in, `reporting.report` on the
    folder: every table and figure in out/report/ (`figures=False`: tables only), Table 1's row also in
    out/rsi_table.txt.

    `plan_args` are those of `plan_benchmark`; `executor` .. `checkpoint_dir` those of `compare`.
    """
    from .results import format_domain_table

    plan = plan_benchmark(domain, **plan_args)
    report = BenchmarkReport(plan)
    if dry_run:
        return report
    try:
        compare(plan.mine, plan.out, jobs=jobs, resume=True, progress=progress, executor=executor,
                ray_address=ray_address, gpus_per_run=gpus_per_run, device=device, checkpoint_dir=checkpoint_dir,
                threads=threads)
    except RunsFailed as e:
        report.failures = list(e.failures.values())
    wanted = {run_name(c): c for c in plan.configs}
    report.results = [r for r in load_runs(plan.out, strict=False) if wanted.get(run_name(r.config)) == r.config]
    if not report.complete:
        return report
    if "none" not in {c.criterion for c in plan.configs}:  # a subset of the criteria, run on its own
        report.note = (f"Table 1 needs the None runs (RSI's reference), which this command did not include: "
                       f"`lsrl-lab report {plan.out}` tabulates every run there, or add none to --criteria")
        return report
    from .reporting import report as write_report
    written = write_report(plan.out, figures=figures)  # the one end of every batch: report's tables and figures
    report.rows = written.domains[domain].rows
    report.table = format_domain_table(report.rows)
    (plan.out / "rsi_table.txt").write_text(report.table + "\n")
    report.figures = [f for f in written.domains[domain].files if f.suffix == ".png"]
    return report
