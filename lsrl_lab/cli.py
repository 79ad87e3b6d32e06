"""The `lsrl-lab` command line: `run` one env x criterion x seed, `compare` several (Fig. 1 + RSI table),
`benchmark` a whole domain (every game or task x criteria x seeds; resumable and shardable).

    lsrl-lab run --env gymic --criterion feature --preset smoke
    lsrl-lab compare --env gymic --preset quick --seeds 0 --jobs 2
    lsrl-lab compare --env atari:Pong --preset smoke
    lsrl-lab run --env mujoco:Hopper --criterion info --preset smoke --set statistic=det
    lsrl-lab benchmark --domain mujoco --preset paper --seeds 0 1 2 --jobs 2
    lsrl-lab benchmark --domain atari --preset paper --seeds 0 1 2 --shard 0/8   # machine 1 of 8
    lsrl-lab exercises build | check
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from .errors import LsrlError


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def _overrides(pairs) -> dict:
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise LsrlError(f"--set takes name=value, got {pair!r} (e.g. --set sigma_f=0.98)")
        name, value = pair.split("=", 1)
        out[name.strip()] = _value(value.strip())
    return out


class _Parser(argparse.ArgumentParser):
    """argparse with the package's one-line errors: `lsrl-lab: error: <what> (<how to fix>)`, exit code 2."""

    def error(self, message):
        self.exit(2, f"lsrl-lab: error: {message} (see `{self.prog} --help`)\n")  # one line, no usage block


def _parser() -> argparse.ArgumentParser:
    from . import criteria
    p = _Parser(prog="lsrl-lab", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    common = _Parser(add_help=False)
    common.add_argument("--env", default="gymic", help="environment: gymic, atari:<Game> (e.g. atari:Pong) or mujoco:<Task> (e.g. mujoco:Hopper); default gymic")
    common.add_argument("--set", nargs="*", metavar="NAME=VALUE", default=[],
                        help="override config fields by name, e.g. --set sigma_f=0.98 total_steps=50000")

    device = _Parser(add_help=False)
    device.add_argument("--device", default="auto", help="where the networks train: auto (a CUDA GPU when there "
                        "is one, else the CPU), cpu, cuda or cuda:N (default: auto)")
    scale = _Parser(add_help=False, parents=[device])
    scale.add_argument("--executor", default="local", choices=["local", "ray"],
                       help="local: a process pool on this machine (default); ray: one Ray task per run, with "
                            "retries from checkpoints (needs the cluster extra)")
    scale.add_argument("--ray-address", default=None, help="a running Ray cluster (auto: the one `ray start --head` "
                       "runs on this machine); default: a local Ray started for this command")
    scale.add_argument("--gpus-per-run", type=float, default=None, help="Ray: GPUs each run holds, a fraction "
                       "shares one (default: 1 with --device cuda, else 0)")
    scale.add_argument("--threads", type=int, default=1, help="torch threads per run: a speed option, the runs "
                       "are the same at 1 and 2 (default: 1; keep jobs x threads <= cores)")
    scale.add_argument("--checkpoint-dir", default=None, help="checkpoints of the runs (default: <out>/.checkpoints); "
                       "on a cluster, a folder every node can reach")

    r = sub.add_parser("run", parents=[common, device], help="train one env x criterion x seed")
    r.add_argument("--criterion", required=True, help=f"one of {', '.join(criteria.available())}")
    r.add_argument("--preset", default="paper", help="paper, quick or smoke (default: paper)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", default="runs", help="parent folder of the run folder (default: runs)")
    r.add_argument("--resume", action="store_true", help="continue from the run's newest checkpoint "
                   "(or keep its finished folder)")
    r.add_argument("--overwrite", action="store_true", help="train again, replacing the run folder and its checkpoints")
    r.add_argument("--keep-checkpoint", action="store_true", help="keep the final checkpoint (weights, replay, "
                   "optimizer) after the run folder is written")

    c = sub.add_parser("compare", parents=[common, scale], help="several criteria x seeds, then Fig. 1 and the RSI table")
    c.add_argument("--criteria", default=",".join(criteria.available()),
                   help="comma-separated criteria (default: all six)")
    c.add_argument("--preset", default="quick", help="paper, quick or smoke (default: quick)")
    c.add_argument("--seeds", type=int, nargs="+", default=[0])
    c.add_argument("--jobs", type=int, default=2, help="runs in parallel, one process each (default: 2)")
    c.add_argument("--out", default=None, help="results folder (default: runs/compare-<env>-<preset>)")
    c.add_argument("--resume", action="store_true",
                   help="load runs already finished in the results folder with the same config instead of retraining, "
                        "and continue unfinished ones from their checkpoints")
    c.add_argument("--overwrite", action="store_true", help="train every run again, replacing existing folders")

    b = sub.add_parser("benchmark", parents=[scale], help="a whole domain: every env x criteria x seeds, then Table 1's row and its figures")
    b.add_argument("--domain", required=True, choices=["gymic", "atari", "mujoco"])
    b.add_argument("--envs", default=None, help="comma-separated subset of the domain's games or tasks "
                   "(default: all: the 56 games, the 6 tasks)")
    b.add_argument("--criteria", default=",".join(criteria.available()), help="comma-separated (default: all six)")
    b.add_argument("--preset", default="paper", help="paper, quick or smoke (default: paper)")
    b.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    b.add_argument("--jobs", type=int, default=2, help="runs in parallel, one process each (default: 2)")
    b.add_argument("--shard", default="0/1", metavar="K/N", help="run only the K-th of N equal slices of "
                   "the run list (for N machines sharing one results folder); default 0/1: all")
    b.add_argument("--out", default=None, help="results folder (default: runs/benchmark-<domain>-<preset>)")
    b.add_argument("--set", nargs="*", metavar="NAME=VALUE", default=[], help="override config fields by name")
    b.add_argument("--dry-run", action="store_true", help="list the runs still to do and stop")

    rp = sub.add_parser("report", help="Table 1's row, the per-task tables, the sigma sweep, the t-tests and "
                        "the figures, from run folders")
    rp.add_argument("folders", nargs="+", help="folders of run folders, e.g. results/gymic")
    rp.add_argument("--out", default=None, help="where the tables and figures go (default: <folder>/report)")
    rp.add_argument("--score", default="raw", choices=["raw", "hns"], help="Atari: the scale of RSI's reward "
                    "test, raw game scores or human-normalised (default: raw)")

    lb = sub.add_parser("lab", help="train your own criterion at the shipped runs' settings and place it in "
                        "their Table 1 row")
    lb.add_argument("file", help="a .py file defining a Criterion subclass")
    lb.add_argument("--domain", default="gymic", choices=["gymic", "atari", "mujoco"])
    lb.add_argument("--name", default=None, help="which criterion, if the file defines several")
    lb.add_argument("--results", default=None, help="the run folders to compare with (default: the shipped "
                    "results/<domain>)")
    lb.add_argument("--seeds", type=int, nargs="+", default=None, help="a subset of the shipped seeds (default: all)")
    lb.add_argument("--out", default=None, help="where your runs go (default: runs/lab-<name>-<domain>)")
    lb.add_argument("--dry-run", action="store_true", help="check the comparison is fair, list the runs, stop")

    e = sub.add_parser("exercises", help="instructors: new (scaffold an exercise), sync (the .ipynb twins), "
                       "build (exercises/ from solutions/), check (everything up to date, no marker slips)")
    e.add_argument("action", choices=["new", "sync", "build", "check"])
    e.add_argument("name", nargs="?", help="new: the exercise's name, e.g. ex06_c51_projection")
    e.add_argument("--solutions", default="solutions", help="solutions folder (default: solutions)")
    e.add_argument("--exercises", default="exercises", help="exercises folder (default: exercises)")
    return p


def _names(text: str) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()]


def _out_dir(text: str | None, default: str) -> Path:
    """The results folder, checked before any work: not a file, its parent there, writable."""
    out = Path(text or default)
    if out.exists() and not out.is_dir():
        raise LsrlError(f"--out {out} is a file (give a folder)")
    parent = out if out.is_dir() else out.parent
    if text is not None and not parent.is_dir():
        raise LsrlError(f"--out {out}: its parent folder {parent} does not exist (create it first, or pick another)")
    probe = parent if parent.is_dir() else next(p for p in out.parents if p.is_dir())
    try:
        tempfile.TemporaryFile(dir=probe).close()
    except OSError as e:
        raise LsrlError(f"--out {out} is not writable ({e.strerror}; pick a folder you can write to)") from None
    return out


def cmd_run(args) -> int:
    from .config import make_config
    from .runs import run_name, train
    cfg = make_config(args.env, args.criterion, preset=args.preset, seed=args.seed, **_overrides(args.set))
    run_dir = _out_dir(args.out, "runs") / run_name(cfg)
    result = train(cfg, run_dir, resume=args.resume, overwrite=args.overwrite, keep_checkpoint=args.keep_checkpoint,
                   device=args.device)
    s = result.summary()
    print(f"{cfg.env}/{cfg.criterion} seed {cfg.seed}: switching cost {s['switching_cost']}, "
          f"final reward {s['final_reward']:.2f}, {s['sps']} env steps/s")
    print(f"run folder: {run_dir}")
    return 0


def cmd_compare(args) -> int:
    from .batch import RunsFailed, compare, configs_for
    from .plots import plot_comparison
    from .results import format_table, summarize
    names = _names(args.criteria)
    configs = configs_for([args.env], names, args.preset, args.seeds, _overrides(args.set))
    out = _out_dir(args.out, f"runs/compare-{configs[0].env.replace(':', '-')}-{args.preset}")
    failed = None
    try:
        results = compare(configs, out, jobs=args.jobs, resume=args.resume, overwrite=args.overwrite,
                          **_scale(args))
    except RunsFailed as e:
        failed, results = e, [r for r in e.results if r is not None]
    if not results:
        raise failed
    table = format_table(summarize(results)) if any(r.config.criterion == "none" for r in results) else None
    figure = out / "comparison.png"
    plot_comparison(results, figure, title=f"{configs[0].env}: {len(args.seeds)} seed(s), "
                                            f"{configs[0].total_steps:,} env steps")
    if table:
        print(table)
        (out / "rsi_table.txt").write_text(table + "\n")
    else:
        print("(no RSI table: it needs the 'none' runs as its reference)")
    print(f"figure: {figure}\nrun folders: {out}")
    return _report_failures(failed.failures.values() if failed else [], out)


def _report_failures(failures, out: Path) -> int:
    """Name each failed run (its traceback is in <out>/<run>.failed.json); exit code 1 if any."""
    failures = list(failures)
    for f in failures:
        print(f"FAILED {f['env']}/{f['criterion']}/seed{f['seed']}: {f['error']}", file=sys.stderr)
    if failures:
        print(f"lsrl-lab: {len(failures)} run(s) failed; tracebacks in {out}/*.failed.json", file=sys.stderr)
    return 1 if failures else 0


def _scale(args) -> dict:
    """The executor and device options that compare and benchmark share."""
    return dict(executor=args.executor, ray_address=args.ray_address, gpus_per_run=args.gpus_per_run,
                device=args.device, checkpoint_dir=args.checkpoint_dir, threads=args.threads)


def _shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise LsrlError(f"--shard takes K/N with integers, got {text!r} (e.g. --shard 0/4)") from None
    return k, n


def cmd_benchmark(args) -> int:
    from .batch import benchmark
    from .runs import run_name
    report = benchmark(args.domain, envs=_names(args.envs) if args.envs else None,
                       criteria=_names(args.criteria), preset=args.preset, seeds=args.seeds,
                       shard=_shard(args.shard), out=_out_dir(args.out, f"runs/benchmark-{args.domain}-{args.preset}"),
                       overrides=_overrides(args.set),
                       jobs=args.jobs, dry_run=args.dry_run, **_scale(args))
    plan = report.plan
    envs, crits, seeds = plan.shape
    k, n = _shard(args.shard)
    print(f"{len(plan.configs)} runs in the benchmark ({envs} envs x {crits} criteria x {seeds} seeds); "
          f"shard {k}/{n}: {len(plan.mine)}, of which {len(plan.todo)} still to run")
    if args.dry_run:
        print("\n".join(f"  {run_name(c)}" for c in plan.todo))
    elif not report.complete:
        print(f"{len(report.results)} of {len(plan.configs)} runs are finished in {plan.out}; "
              f"the table and figures come when all are")
    elif report.note:
        print(f"{len(report.results)} runs are finished in {plan.out}. {report.note}")
    else:
        print(report.table)
        print(f"figures and table in {plan.out}")
    return _report_failures(report.failures, plan.out)


def cmd_report(args) -> int:
    from .reporting import report
    for folder in args.folders:
        if not Path(folder).is_dir():
            raise LsrlError(f"no folder {folder} (give folders of run folders, e.g. results/gymic)")
    out = _out_dir(args.out, str(Path(args.folders[0]) / "report") if len(args.folders) == 1 else "report")
    print(report(*args.folders, out=out, score=args.score).text)
    return 0


def cmd_lab(args) -> int:
    from .criterion_lab import lab, load_criterion_file
    from .runs import run_name
    cls = load_criterion_file(args.file, args.name)
    out = None if args.out is None else _out_dir(args.out, args.out)
    result = lab(cls, args.domain, results=args.results, seeds=args.seeds, out=out, dry_run=args.dry_run)
    plan = result.plan
    print(f"{cls.name}: {len(plan.configs)} run(s) at the settings of {len(plan.shipped)} shipped runs "
          f"({plan.configs[0].preset} preset, {plan.configs[0].total_steps:,} steps, seeds "
          f"{', '.join(str(c.seed) for c in plan.configs)}) into {plan.out}")
    if args.dry_run:
        print("\n".join(f"  {run_name(c)}" for c in plan.configs))
        return 0
    print(result.table)
    print(result.text)
    print(f"figure: {result.figure}")
    return 0


def cmd_exercises(args) -> int:
    from . import course
    if args.action == "new":
        if not args.name:
            raise LsrlError("exercises new needs a name (e.g. lsrl-lab exercises new ex06_c51_projection)")
        py, nb = course.new(args.name, args.solutions)
        exercise = course.build(args.solutions, args.exercises)
        print(f"wrote {py} and {nb} (edit the .py; then `lsrl-lab exercises sync` and `build`), and "
              f"{len(exercise)} exercise files in {args.exercises}/")
        return 0
    if args.name:
        raise LsrlError(f"exercises {args.action} takes no name (only `exercises new NAME` does)")
    if args.action == "sync":
        written = course.sync(args.solutions, "notebooks") if Path("notebooks").is_dir() else course.sync(args.solutions)
        print(f"{len(written)} notebook twin(s) rewritten" + "".join(f"\n  {p}" for p in written))
        return 0
    if args.action == "build":
        written = course.build(args.solutions, args.exercises)
        print(f"{len(written)} exercise files up to date in {args.exercises}/")
        return 0
    stale = course.check(args.solutions, args.exercises)
    if stale:
        print("not up to date (run `lsrl-lab exercises sync`, then `build`):\n  " + "\n  ".join(map(str, stale)))
        return 1
    print(f"{args.exercises}/ and the notebooks of {args.solutions}/ are up to date")
    return 0


def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a one-line usage error (2), already printed
        return int(e.code or 0)
    try:
        commands = {"run": cmd_run, "compare": cmd_compare, "benchmark": cmd_benchmark, "exercises": cmd_exercises,
                    "report": cmd_report, "lab": cmd_lab}
        return commands[args.command](args)
    except LsrlError as e:
        print(f"lsrl-lab: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        detail = f"{e}; " if str(e) else ""
        print(f"lsrl-lab: interrupted; {detail}finished run folders and the last checkpoint of each unfinished run "
              f"are kept (rerun with --resume)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
