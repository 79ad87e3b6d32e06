"""The `lsrl-lab` command line: train, compare and benchmark low-switching-cost RL criteria, and place
your own criterion in the shipped results.

    lsrl-lab run --env gymic --criterion feature            # the quick preset: minutes on a laptop
    lsrl-lab compare --env gymic --seeds 0 --jobs 2
    lsrl-lab compare --env atari:Pong --preset smoke
    lsrl-lab run --env mujoco:Hopper --criterion info --preset smoke --set form=text
    lsrl-lab benchmark --domain mujoco --preset paper --seeds 0 1 2 --jobs 2
    lsrl-lab benchmark --domain atari --preset paper --seeds 0 1 2 --shard 0/8   # machine 1 of 8
    lsrl-lab lab examples/my_criterion.py --domain gymic --dry-run
    lsrl-lab exercises build | check

Building the parser imports neither torch nor numpy (`lsrl-lab --help` answers at once): the names it
lists are the static tables below, which tests/test_cli.py checks against the registry and make_config.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import textwrap
from pathlib import Path

from . import domains
from ._version import __version__

DESCRIPTION = ("Train, compare and benchmark the switching criteria of 'A Benchmark for Low-Switching-Cost "
               "Reinforcement Learning', and place a criterion of your own among the shipped results.")
PRESETS = ("paper", "learn", "quick", "smoke")
CRITERIA = ("none", "fix", "policy", "feature", "visitation", "info")
"""criteria.available(), in the paper's order."""
SET_NAMES = {
    "run (every domain)": "total_steps eval_every eval_episodes eval_max_steps checkpoint_every",
    "agent, gymic and atari (Rainbow)": "lr adam_eps fused_adam minibatch_size gamma multi_step atoms v_min "
                                        "v_max replay_capacity priority_exponent beta_start beta_steps replay_period "
                                        "learning_starts target_update grad_clip bonus bonus_hash_dim "
                                        "bonus_reference reward_clip encoder hidden stream_hidden stack "
                                        "precision channels_last",
    "agent, mujoco (SAC)": "lr alpha gamma tau minibatch_size replay_capacity learning_starts update_starts "
                           "update_every gradient_steps hidden layers log_std_min log_std_max stack fused_adam init "
                           "log_prob",
    "criterion none": "probe_every probe_batch probe_recent",
    "criterion fix": "n",
    "criterion policy": "batch_size recent check check_every force_interval draw deployed sigma_p",
    "criterion feature": "batch_size recent check check_every force_interval draw deployed sigma_f layer "
                         "min_checks",
    "criterion visitation": "hash_dim eta warmup_counts hold pause_pending",
    "criterion info": "form lam bucket statistic hash_dim signed new_bucket_switch joint",
}
"""The names `--set` accepts, by layer (make_config's valid fields). A field added to
RunSettings, an agent config or a criterion goes here too: tests/test_cli.py fails until it does."""


def _set_help() -> str:
    lines = ["--set NAME=VALUE accepts, by layer (a criterion's names apply to that criterion):"]
    for layer, names in SET_NAMES.items():
        lines.append(textwrap.fill(names, width=100, initial_indent=f"  {layer}: ", subsequent_indent="      "))
    return "\n".join(lines)


def _epilog(*examples: str, with_set: bool = False) -> str:
    text = "examples:\n" + "\n".join(f"  {e}" for e in examples)
    return text + ("\n\n" + _set_help() if with_set else "")


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def _overrides(pairs) -> dict:
    from .errors import LsrlError  # here, not at the top: errors.py imports numpy, which --help does not need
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
    examples = [line.strip() for line in __doc__.split("\n\n")[1].splitlines()]  # the docstring's examples
    p = _Parser(prog="lsrl-lab", description=textwrap.fill(DESCRIPTION, 100), epilog=_epilog(*examples),
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"lsrl-lab {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name, summary, examples, with_set=False, **kwargs):
        """A subcommand whose help ends with examples (and, where it takes --set, the names it accepts)."""
        return sub.add_parser(name, help=summary, description=summary[0].upper() + summary[1:] + ".",
                              epilog=_epilog(*examples, with_set=with_set),
                              formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs)

    common = _Parser(add_help=False)
    common.add_argument("--env", default="gymic", help="environment: gymic, atari:<Game> (e.g. atari:Pong) or "
                        "mujoco:<Task> (e.g. mujoco:Hopper); default gymic")
    common.add_argument("--set", nargs="*", metavar="NAME=VALUE", default=[],
                        help="override config fields by name, e.g. --set sigma_f=0.98 total_steps=50000 "
                             "(the names are listed below)")

    device = _Parser(add_help=False)
    device.add_argument("--device", default="auto", help="where the networks train: auto (a CUDA GPU when there "
                        "is one, else the CPU), cpu, cuda or cuda:N (default: auto)")
    threads = _Parser(add_help=False)
    threads.add_argument("--threads", type=int, default=1, help="torch threads per run: a speed option, the runs "
                         "are the same at 1 and 2 (default: 1; keep jobs x threads <= cores)")
    scale = _Parser(add_help=False, parents=[device, threads])
    scale.add_argument("--executor", default="local", choices=["local", "ray"],
                       help="local: a process pool on this machine (default); ray: one Ray task per run, with "
                            "retries from checkpoints (needs the cluster extra)")
    scale.add_argument("--ray-address", default=None, help="a running Ray cluster (auto: the one `ray start --head` "
                       "runs on this machine); default: a local Ray started for this command")
    scale.add_argument("--gpus-per-run", type=float, default=None, help="Ray: GPUs each run holds, a fraction "
                       "shares one (default: 1 with --device cuda, else 0)")
    scale.add_argument("--checkpoint-dir", default=None, help="checkpoints of the runs (default: <out>/.checkpoints); "
                       "on a cluster, a folder every node can reach")
    presets = ("quick: minutes to an hour on a laptop; smoke: seconds; learn (atari): a budget for a Pong run "
               "that learns, 7 to 8 core-hours; paper: the paper's budget, hours to days")

    r = command("run", "train one env x criterion x seed", [
        "lsrl-lab run --env gymic --criterion feature                   # quick preset: minutes",
        "lsrl-lab run --env atari:Pong --criterion feature --preset smoke",
        "lsrl-lab run --env mujoco:Hopper --criterion info --set form=text total_steps=50000",
        "lsrl-lab run --env gymic --criterion fix --preset paper        # prints its time on this machine first"],
        with_set=True, parents=[common, device, threads])
    r.add_argument("--criterion", required=True, help=f"one of {', '.join(CRITERIA)}")
    r.add_argument("--preset", default="quick", choices=PRESETS, help=f"{presets} (default: quick); paper "
                   f"first times a smoke run and prints its estimate for this machine")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", default="runs", help="parent folder of the run folder (default: runs)")
    r.add_argument("--resume", action="store_true", help="continue from the run's newest checkpoint "
                   "(or keep its finished folder)")
    r.add_argument("--overwrite", action="store_true", help="train again, replacing the run folder and its checkpoints")
    r.add_argument("--keep-checkpoint", action="store_true", help="keep the final checkpoint (weights, replay, "
                   "optimizer) after the run folder is written")
    r.add_argument("--tensorboard", action="store_true", help="also write TensorBoard event files (CleanRL's "
                   "scalar names; needs the tensorboard extra); every run writes metrics.csv anyway")

    c = command("compare", "several criteria x seeds on one env, then Fig. 1 and the RSI table", [
        "lsrl-lab compare --env gymic --seeds 0 1 --jobs 2",
        "lsrl-lab compare --env atari:Pong --criteria none,feature --preset smoke",
        "lsrl-lab compare --env gymic --criteria fix,feature --set n=500 sigma_f=0.98   # shared overrides"],
        with_set=True, parents=[common, scale])
    c.add_argument("--criteria", default=",".join(CRITERIA), help="comma-separated criteria (default: all six)")
    c.add_argument("--preset", default="quick", choices=PRESETS, help=f"{presets} (default: quick)")
    c.add_argument("--seeds", type=int, nargs="+", default=[0])
    c.add_argument("--jobs", type=int, default=2, help="runs in parallel, one process each (default: 2)")
    c.add_argument("--out", default=None, help="results folder (default: runs/compare-<env>-<preset>)")
    c.add_argument("--resume", action="store_true",
                   help="load runs already finished in the results folder with the same config instead of retraining, "
                        "and continue unfinished ones from their checkpoints")
    c.add_argument("--overwrite", action="store_true", help="train every run again, replacing existing folders")

    b = command("benchmark", "a whole domain: every env x criteria x seeds, then Table 1's row and its figures", [
        "lsrl-lab benchmark --domain mujoco --seeds 0 1 2 --jobs 2 --dry-run   # list the runs, train nothing",
        "lsrl-lab benchmark --domain atari --envs Pong,Breakout --preset quick --seeds 0",
        "lsrl-lab benchmark --domain atari --seeds 0 1 2 --shard 0/8           # machine 1 of 8"],
        with_set=True, parents=[scale])
    b.add_argument("--domain", required=True, choices=domains.names())
    b.add_argument("--envs", default=None, help="comma-separated subset of the domain's games or tasks "
                   "(default: all: the 56 games, the 6 tasks)")
    b.add_argument("--criteria", default=",".join(CRITERIA), help="comma-separated (default: all six)")
    b.add_argument("--preset", default="paper", choices=PRESETS, help=f"{presets} (default: paper)")
    b.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    b.add_argument("--jobs", type=int, default=2, help="runs in parallel, one process each (default: 2)")
    b.add_argument("--shard", default="0/1", metavar="K/N", help="run only the K-th of N equal slices of "
                   "the run list (for N machines sharing one results folder); default 0/1: all")
    b.add_argument("--out", default=None, help="results folder (default: runs/benchmark-<domain>-<preset>)")
    b.add_argument("--set", nargs="*", metavar="NAME=VALUE", default=[],
                   help="override config fields by name (the names are listed below)")
    b.add_argument("--dry-run", action="store_true", help="list the runs still to do and stop")

    rp = command("report", "Table 1's row, the per-task tables, the sigma sweep, the t-tests and the figures, "
                 "from run folders", ["lsrl-lab report results/gymic",
                                      "lsrl-lab report results/atari --score hns --out report-atari"])
    rp.add_argument("folders", nargs="+", help="folders of run folders, e.g. results/gymic")
    rp.add_argument("--out", default=None, help="where the tables and figures go (default: <folder>/report)")
    rp.add_argument("--score", default="raw", choices=["raw", "hns"], help="Atari: the scale of RSI's reward "
                    "test, raw game scores or human-normalised (default: raw)")

    lb = command("lab", "train your own criterion at the shipped runs' settings and place it in their Table 1 row", [
        "lsrl-lab lab examples/my_criterion.py --dry-run                  # plan the GYMIC runs, train nothing",
        "lsrl-lab lab examples/my_criterion.py --domain gymic --seeds 0",
        "lsrl-lab lab examples/my_criterion.py --board board.md          # the capstone: a row on the results board",
        "lsrl-lab lab examples/my_criterion.py --domain atari --envs Pong --dry-run",
        "lsrl-lab lab examples/my_criterion.py --domain mujoco --envs Hopper --seeds 0"])
    lb.add_argument("file", help="a .py file defining a Criterion subclass (e.g. examples/my_criterion.py)")
    lb.add_argument("--domain", default="gymic", choices=domains.names(),
                    help="whose shipped results: gymic (the paper preset), atari (Pong, Breakout) or mujoco "
                         "(Hopper, HalfCheetah), quick preset (default: gymic)")
    lb.add_argument("--envs", default=None, help="comma-separated subset of the shipped games or tasks, e.g. Pong "
                    "(default: every one the results hold)")
    lb.add_argument("--name", default=None, help="which criterion, if the file defines several")
    lb.add_argument("--results", default=None, help="the run folders to compare with (default: the shipped "
                    "results/<domain>)")
    lb.add_argument("--seeds", type=int, nargs="+", default=None, help="a subset of the shipped seeds (default: all)")
    lb.add_argument("--out", default=None, help="where your runs go (default: runs/lab-<name>-<domain>)")
    lb.add_argument("--dry-run", action="store_true", help="check the comparison is fair, list the runs, stop")
    lb.add_argument("--board", default=None, help="a Markdown results board (.md) to write your row into, below the "
                    "shipped criteria's rows; a rerun updates your row (docs/capstone.md)")

    pg = command("progress", "how far the runs in a folder are: running ones from the metrics they stream, "
                 "finished ones from their summary", ["lsrl-lab progress results/atari",
                                                      "lsrl-lab progress runs/gymic-feature-quick-seed0"])
    pg.add_argument("folder", help="a run folder, or the --out folder of run, compare or benchmark")

    e = command("exercises", "instructors: new (scaffold an exercise), sync (the .ipynb twins), build (exercises/ "
                "and the solutions' twins from solutions/), check (everything up to date, no marker slips), release "
                "(the student's tree, without solutions/)",
                ["lsrl-lab exercises new ex06_c51_projection", "lsrl-lab exercises sync",
                 "lsrl-lab exercises build", "lsrl-lab exercises check", "lsrl-lab exercises release ../course-2025"])
    e.add_argument("action", choices=["new", "sync", "build", "check", "release"])
    e.add_argument("name", nargs="?", help="new: the exercise's name, e.g. ex06_c51_projection; release: the new "
                   "folder to write the student's tree into")
    e.add_argument("--solutions", default="solutions", help="solutions folder (default: solutions)")
    e.add_argument("--exercises", default="exercises", help="exercises folder (default: exercises)")
    return p


def _names(text: str) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()]


def _out_dir(text: str | None, default: str) -> Path:
    """The results folder, checked before any work: not a file, its parent there, writable."""
    from .errors import LsrlError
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
    from .batch import estimate_seconds, format_seconds
    from .config import make_config
    from .runs import checkpoint_folder, run_name, train
    cfg = make_config(args.env, args.criterion, preset=args.preset, seed=args.seed, **_overrides(args.set))
    run_dir = _out_dir(args.out, "runs") / run_name(cfg)
    fresh = args.overwrite or not (run_dir.exists() or checkpoint_folder(run_dir).exists())
    if cfg.preset == "paper" and fresh:  # hours to days: say how long before it starts
        print(f"the paper preset: {cfg.total_steps:,} env steps; timing 1,500 steps of {cfg.env}/{cfg.criterion} "
              f"first ...", flush=True)
        print(f"about {format_seconds(estimate_seconds(cfg, device=args.device))} of training on this machine "
              f"(evaluations add to it); Ctrl-C stops it and --resume continues it; --preset quick is the short "
              f"budget", flush=True)
    result = train(cfg, run_dir, resume=args.resume, overwrite=args.overwrite, keep_checkpoint=args.keep_checkpoint,
                   device=args.device, tensorboard=args.tensorboard, threads=args.threads)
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
    from .errors import LsrlError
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
        print(f"Table 1's row in {plan.out / 'rsi_table.txt'}; every table and figure in {plan.out / 'report'}")
    return _report_failures(report.failures, plan.out)


def cmd_report(args) -> int:
    from .errors import LsrlError
    from .reporting import report
    for folder in args.folders:
        if not Path(folder).is_dir():
            raise LsrlError(f"no folder {folder} (give folders of run folders, e.g. results/gymic)")
    out = _out_dir(args.out, str(Path(args.folders[0]) / "report") if len(args.folders) == 1 else "report")
    print(report(*args.folders, out=out, score=args.score).text)
    return 0


def cmd_lab(args) -> int:
    from .criterion_lab import lab, load_criterion_file
    cls = load_criterion_file(args.file, args.name)
    out = None if args.out is None else _out_dir(args.out, args.out)
    result = lab(cls, args.domain, results=args.results, envs=_names(args.envs) if args.envs else None,
                 seeds=args.seeds, out=out, dry_run=args.dry_run, board=args.board)
    plan = result.plan
    envs = list(dict.fromkeys(c.env for c in plan.configs))
    seeds = sorted({c.seed for c in plan.configs})
    print(f"{cls.name}: {len(plan.configs)} run(s) at the settings of {len(plan.shipped)} shipped runs "
          f"({plan.configs[0].preset} preset, {plan.configs[0].total_steps:,} steps, {', '.join(envs)}, seeds "
          f"{', '.join(map(str, seeds))}) into {plan.out}")
    if args.dry_run:
        print("\n".join(f"  {name}" for name in plan.names))
        return 0
    print(result.table)
    print(result.text)
    print(f"figure: {result.figure}")
    if result.board is not None:
        print(f"board: {result.board}")
    return 0


def cmd_progress(args) -> int:
    from .live import progress_lines
    print("\n".join(progress_lines(args.folder)))
    return 0


def cmd_exercises(args) -> int:
    from . import course
    from .errors import LsrlError
    if args.action == "new":
        if not args.name:
            raise LsrlError("exercises new needs a name (e.g. lsrl-lab exercises new ex06_c51_projection)")
        py, nb = course.new(args.name, args.solutions)
        exercise = course.build(args.solutions, args.exercises)
        print(f"wrote {py} and {nb} (edit the .py; then `lsrl-lab exercises build`), and "
              f"{len(exercise)} exercise files in {args.exercises}/")
        return 0
    if args.action == "release":
        if not args.name:
            raise LsrlError("exercises release needs a folder (e.g. lsrl-lab exercises release ../course-2025)")
        written = course.release(args.name)
        print(f"{len(written)} files of the student's tree in {args.name}/ (no solutions/, no instructors' notes)")
        return 0
    if args.name:
        raise LsrlError(f"exercises {args.action} takes no name (only `exercises new NAME` and `release DIR` do)")
    if args.action == "sync":
        folders = ("notebooks",) if Path("notebooks").is_dir() else ()
        written = course.sync(args.solutions, *folders)
        print(f"{len(written)} notebook twin(s) rewritten" + "".join(f"\n  {p}" for p in written))
        return 0
    if args.action == "build":
        written = course.build(args.solutions, args.exercises)
        print(f"{len(written)} exercise files up to date in {args.exercises}/")
        return 0
    stale = course.check(args.solutions, args.exercises)
    if stale:
        print("not up to date (run `lsrl-lab exercises build`):\n  " + "\n  ".join(map(str, stale)))
        return 1
    print(f"{args.exercises}/ and the notebooks of {args.solutions}/ are up to date")
    return 0


def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a one-line usage error (2), already printed
        return int(e.code or 0)
    from .errors import LsrlError
    try:
        commands = {"run": cmd_run, "compare": cmd_compare, "benchmark": cmd_benchmark, "exercises": cmd_exercises,
                    "report": cmd_report, "lab": cmd_lab, "progress": cmd_progress}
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
