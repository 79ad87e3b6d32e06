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
            raise LsrlError(f"--set takes name=value, got {pair!r}")
        name, value = pair.split("=", 1)
        out[name.strip()] = _value(value.strip())
    return out


def _parser() -> argparse.ArgumentParser:
    from . import criteria
    p = argparse.ArgumentParser(prog="lsrl-lab", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--env", default="gymic", help="environment: gymic, atari:<Game> (e.g. atari:Pong) or mujoco:<Task> (e.g. mujoco:Hopper); default gymic")
    common.add_argument("--set", nargs="*", metavar="NAME=VALUE", default=[],
                        help="override config fields by name, e.g. --set sigma_f=0.98 total_steps=50000")

    r = sub.add_parser("run", parents=[common], help="train one env x criterion x seed")
    r.add_argument("--criterion", required=True, help=f"one of {', '.join(criteria.available())}")
    r.add_argument("--preset", default="paper", help="paper, quick or smoke (default: paper)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", default="runs", help="parent folder of the run folder (default: runs)")

    c = sub.add_parser("compare", parents=[common], help="several criteria x seeds, then Fig. 1 and the RSI table")
    c.add_argument("--criteria", default=",".join(criteria.available()),
                   help="comma-separated criteria (default: all six)")
    c.add_argument("--preset", default="quick", help="paper, quick or smoke (default: quick)")
    c.add_argument("--seeds", type=int, nargs="+", default=[0])
    c.add_argument("--jobs", type=int, default=2, help="runs in parallel, one process each (default: 2)")
    c.add_argument("--out", default=None, help="results folder (default: runs/compare-<env>-<preset>)")
    c.add_argument("--resume", action="store_true",
                   help="load runs already finished in the results folder with the same config instead of retraining")

    b = sub.add_parser("benchmark", help="a whole domain: every env x criteria x seeds, then Table 1's row and its figures")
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

    e = sub.add_parser("exercises", help="generate exercises/ from solutions/, or check it is up to date")
    e.add_argument("action", choices=["build", "check"])
    e.add_argument("--solutions", default="solutions", help="solutions folder (default: solutions)")
    e.add_argument("--exercises", default="exercises", help="exercises folder (default: exercises)")
    return p


def _for_criterion(criterion: str, overrides: dict) -> dict:
    """The overrides that apply to `criterion`: another criterion's parameter (say n of fix) is skipped
    when several criteria share one --set, so `--set n=200 sigma_f=0.98` tunes fix and feature at once."""
    from . import criteria
    criteria.get(criterion)
    own = set(criteria.parameters(criterion))
    others = {p for c in criteria.available() for p in criteria.parameters(c)} - own
    return {k: v for k, v in overrides.items() if k not in others}


def cmd_run(args) -> int:
    from .config import make_config
    from .experiment import run_name, train
    cfg = make_config(args.env, args.criterion, preset=args.preset, seed=args.seed, **_overrides(args.set))
    run_dir = Path(args.out) / run_name(cfg)
    result = train(cfg, run_dir)
    s = result.summary()
    print(f"{cfg.env}/{cfg.criterion} seed {cfg.seed}: switching cost {s['switching_cost']}, "
          f"final reward {s['final_reward']:.2f}, {s['sps']} env steps/s")
    print(f"run folder: {run_dir}")
    return 0


def cmd_compare(args) -> int:
    from .config import make_config
    from .experiment import compare, format_table, summarize
    from .plots import plot_comparison
    names = [n.strip() for n in args.criteria.split(",") if n.strip()]
    overrides = _overrides(args.set)
    configs = [make_config(args.env, n, preset=args.preset, seed=s, **_for_criterion(n, overrides))
               for n in names for s in args.seeds]
    out = Path(args.out or f"runs/compare-{configs[0].env.replace(':', '-')}-{args.preset}")
    if args.jobs < 1:
        raise LsrlError(f"--jobs must be >= 1, got {args.jobs}")
    results = compare(configs, out, jobs=args.jobs, resume=args.resume)
    table = format_table(summarize(results)) if "none" in names else None
    figure = out / "comparison.png"
    plot_comparison(results, figure, title=f"{configs[0].env}: {len(args.seeds)} seed(s), "
                                            f"{configs[0].total_steps:,} env steps")
    if table:
        print(table)
        (out / "rsi_table.txt").write_text(table + "\n")
    else:
        print("(no RSI table: it needs the 'none' runs as its reference)")
    print(f"figure: {figure}\nrun folders: {out}")
    return 0


def _shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise LsrlError(f"--shard takes K/N with integers, e.g. 0/4; got {text!r}") from None
    if not (n >= 1 and 0 <= k < n):
        raise LsrlError(f"--shard K/N needs 0 <= K < N, got {text!r}")
    return k, n


def cmd_benchmark(args) -> int:
    from .config import make_config
    from .envs import MUJOCO_TASKS, canonical_env
    from .experiment import finished_run, compare, format_domain_table, load_runs, run_name, summarize_domain
    if args.domain == "atari":
        from .envs.atari import GAMES
        names = [f"atari:{g}" for g in GAMES]
    else:
        names = ["gymic"] if args.domain == "gymic" else [f"mujoco:{t}" for t in MUJOCO_TASKS]
    if args.envs:
        prefix = "" if args.domain == "gymic" else f"{args.domain}:"
        names = [canonical_env(prefix + e.strip()) for e in args.envs.split(",") if e.strip()]
    k, n = _shard(args.shard)
    if args.jobs < 1:
        raise LsrlError(f"--jobs must be >= 1, got {args.jobs}")
    crits = [c.strip() for c in args.criteria.split(",") if c.strip()]
    overrides = _overrides(args.set)
    configs = [make_config(e, c, preset=args.preset, seed=s, **_for_criterion(c, overrides))
               for e in names for c in crits for s in args.seeds]
    out = Path(args.out or f"runs/benchmark-{args.domain}-{args.preset}")
    mine = configs[k::n]
    todo = [c for c in mine if finished_run(c, out / run_name(c)) is None]
    print(f"{len(configs)} runs in the benchmark ({len(names)} envs x {len(crits)} criteria x "
          f"{len(args.seeds)} seeds); shard {k}/{n}: {len(mine)}, of which {len(todo)} still to run")
    if args.dry_run:
        print("\n".join(f"  {run_name(c)}" for c in todo))
        return 0
    compare(mine, out, jobs=args.jobs, resume=True)
    wanted = {run_name(c): c for c in configs}
    done = [r for r in load_runs(out) if wanted.get(run_name(r.config)) == r.config]
    if len(done) < len(configs):
        print(f"{len(done)} of {len(configs)} runs are finished in {out}; the table and figures come when all are")
        return 0
    table = format_domain_table(summarize_domain(done))
    print(table)
    (out / "rsi_table.txt").write_text(table + "\n")
    from . import plots
    if args.domain == "atari":
        plots.plot_atari_summary(done, out / "fig3_atari_mean.png")
    plots.plot_grid(done, path=out / f"grid_{args.domain}.png", ncols=8 if args.domain == "atari" else 3)
    print(f"figures and table in {out}")
    return 0


def cmd_exercises(args) -> int:
    from . import course
    if args.action == "build":
        written = course.build(args.solutions, args.exercises)
        print(f"{len(written)} exercise files up to date in {args.exercises}/")
        return 0
    stale = course.check(args.solutions, args.exercises)
    if stale:
        print("exercises are stale (run `lsrl-lab exercises build`):\n  " + "\n  ".join(map(str, stale)))
        return 1
    print(f"{args.exercises}/ is up to date with {args.solutions}/")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        commands = {"run": cmd_run, "compare": cmd_compare, "benchmark": cmd_benchmark, "exercises": cmd_exercises}
        return commands[args.command](args)
    except LsrlError as e:
        print(f"lsrl-lab: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lsrl-lab: interrupted; finished run folders are kept, unfinished ones were not written",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
