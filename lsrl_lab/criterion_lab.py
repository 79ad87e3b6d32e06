"""The criterion lab: a seventh criterion placed in the shipped results without rerunning them.

    lsrl-lab lab examples/my_criterion.py --domain gymic     # a small example criterion file
    lsrl_lab.lab(MyCriterion, domain="gymic")

It registers the user's criterion class, reads the shipped run folders (`results/<domain>/`, or any
folder of run folders), and trains the new criterion at exactly the settings those runs record
(env, preset, budget, agent, seeds), then prints where it lands in Table 1's row and draws it in the
domain's figure next to the shipped criteria. It refuses, before training, when the comparison would
not be fair: shipped runs made by another library version, runs whose settings differ from each other
or from what this library's preset gives now. Taught at the end of notebooks/06_rsi_and_results.

`board=PATH` (`--board PATH`) also writes the new criterion's row into a Markdown results board, the
capstone's (docs/capstone.md): the shipped criteria's rows at the top, then one row per criterion label,
updated when that criterion is run again.
"""

from __future__ import annotations

import dataclasses
import datetime
import importlib.util
import inspect
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from . import criteria, domains, metrics
from ._version import __version__
from .config import Config, make_config
from .criteria.base import Criterion
from .errors import LsrlError, require
from .results import domain_table, format_domain_table, summarize_domain
from .runs import RunResult, load_runs, run_name
from .shipped import shipped_results

__all__ = ["lab", "load_criterion_file", "shipped_results", "LabPlan", "LabReport"]


def load_criterion_file(path: str | os.PathLike, name: str | None = None) -> type:
    """The Criterion subclass defined in a Python file (the one named `name` if it defines several)."""
    path = Path(path)
    require(path.is_file() and path.suffix == ".py", f"{path} is not a Python file (give the .py file that "
                                                     f"defines your Criterion subclass)")
    module_name = f"lsrl_lab_user_{path.stem}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except LsrlError:
        raise
    except Exception as e:  # noqa: BLE001  (the user's file: say where it broke, in one line)
        raise LsrlError(f"{path} raised {type(e).__name__}: {e} when imported (fix the file and rerun)") from None
    found = [c for _, c in inspect.getmembers(module, inspect.isclass)
             if issubclass(c, Criterion) and c.__module__ == module_name and getattr(c, "name", None)]
    if name is not None:
        found = [c for c in found if c.name == name]
    if len(found) != 1:
        names = ", ".join(c.name for c in found) or "none"
        what = ("pass --name to pick one" if found else
                "define one: a dataclass subclass of lsrl_lab.criteria.base.Criterion with name, label and order")
        raise LsrlError(f"{path} defines {len(found)} criterion classes with a name ({names}); {what}")
    return found[0]


@dataclass
class LabPlan:
    """What the lab will train and what it compares with."""

    criterion: str
    configs: list[Config]
    """The new criterion's runs, at the shipped runs' settings and seeds (each shipped env in turn)."""
    shipped: list[RunResult]
    out: Path
    names: list[str] = field(default_factory=list)
    """The run folder names of `configs` (they need the criterion registered, as it is only inside `lab`)."""


@dataclass
class LabReport:
    plan: LabPlan
    runs: list[RunResult] = field(default_factory=list)
    rows: list[dict] = field(default_factory=list)
    """Table 1's row with the new criterion in it."""
    table: str = ""
    figure: Path | None = None
    text: str = ""
    means: dict = field(default_factory=dict)
    """{env: {criterion: (seed-mean R, seed-mean C)}}: the numbers RSI is computed from (results.domain_table)."""
    board: Path | None = None


def _layers(config: Config) -> dict:
    return {"env": config.env, "preset": config.preset, "run": dataclasses.asdict(config.run),
            "agent": dataclasses.asdict(config.agent)}


EVALUATION = ("eval_every", "eval_episodes", "checkpoint_every")
"""Run fields that never change training (tests/test_domains.py: evaluation; test_checkpoints: cadence)."""


def _training(config: Config) -> dict:
    """`_layers` without the evaluation schedule and the checkpoint cadence: what training depends on."""
    layers = _layers(config)
    layers["run"] = {k: v for k, v in layers["run"].items() if k not in EVALUATION}
    return layers


def _difference(a: dict, b: dict, prefix: str = "", skip: tuple = ()) -> str | None:
    for key in sorted((set(a) | set(b)) - set(skip)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            found = _difference(x, y, f"{prefix}{key}.", skip)
            if found:
                return found
        elif x != y:
            return f"{prefix}{key}: {x!r} vs {y!r}"
    return None


def _budget(config: Config) -> dict:
    """What every env of a domain's row shares: the preset and the run layer (agents differ per task)."""
    return {"preset": config.preset, "run": dataclasses.asdict(config.run)}


def _check_fair(by_env: dict[str, list[RunResult]], folder: Path) -> None:
    """Refuse, with the reason, when the shipped runs cannot be matched by this library."""
    shipped = [r for runs in by_env.values() for r in runs]
    versions = sorted({str(r.versions.get("lsrl_lab")) for r in shipped})
    require(versions == [__version__],
            f"the runs in {folder} were made with lsrl_lab {', '.join(versions)} and this is {__version__}: the "
            f"comparison would not be fair (install that version, or rerun the shipped benchmark with this one)")
    for runs in by_env.values():  # one game or task: every layer that training depends on shared
        reference = _training(runs[0].config)
        for r in runs[1:]:
            diff = _difference(reference, _training(r.config))
            require(diff is None, f"the runs in {folder} do not share one setting ({run_name(r.config)} differs "
                                  f"in {diff}); point --results at runs of one budget")
    first = shipped[0].config
    for r in shipped:  # across games or tasks: one budget
        diff = _difference(_budget(first), _budget(r.config), skip=EVALUATION)
        require(diff is None, f"the runs in {folder} mix budgets ({run_name(r.config)} differs from "
                              f"{run_name(first)} in {diff}); point --results at runs of one budget")
    for r in shipped:  # the evaluation schedule may have changed since: the new runs take the shipped one
        now = make_config(r.config.env, r.config.criterion, preset=r.config.preset, seed=r.config.seed)
        diff = _difference(_training(r.config), _training(now))
        require(diff is None, f"{run_name(r.config)} in {folder} no longer matches this library's "
                              f"{r.config.preset!r} preset ({diff}, shipped vs now): the comparison would not be "
                              f"fair (rerun the shipped benchmark with this library)")


def _pick_envs(shipped: list[RunResult], domain: str, envs: Sequence[str] | None, folder: Path) -> list[str]:
    """The shipped envs to train on: all of them, or the named subset ("Pong" or "atari:Pong")."""
    held = list(dict.fromkeys(r.config.env for r in shipped))
    if not envs:
        return held
    chosen = domains.get(domain).envs(envs)
    other = [e for e in chosen if e not in held]
    require(not other, f"{', '.join(other)}: not among the shipped {domain} runs in {folder} "
                       f"(choose from {', '.join(e.partition(':')[2] or e for e in held)})")
    return list(dict.fromkeys(chosen))


def lab(criterion: type, domain: str = "gymic", *, results: str | os.PathLike | None = None,
        envs: Sequence[str] | None = None, seeds: Sequence[int] | None = None, out: str | os.PathLike | None = None,
        dry_run: bool = False, progress: bool = True, board: str | os.PathLike | None = None) -> LabReport:
    """Train `criterion` (a Criterion subclass) at the shipped runs' settings and place it in their Table 1 row.

    `results` is the folder of shipped run folders (default: this repository's results/<domain>). The
    new criterion is trained on each game or task they hold (`envs`: a subset, e.g. ["Pong"]) at that
    env's settings, with `seeds` a subset of their seeds (default: all of them); the new runs go to `out`
    (default: runs/lab-<name>-<domain>) and are reused when rerun. `dry_run=True` checks and plans, and
    trains nothing. `board`: a Markdown results board to write the new row into (created if absent; checked
    before any training, and not written on a dry run).
    """
    from .batch import compare

    require(inspect.isclass(criterion) and issubclass(criterion, Criterion),
            f"lab takes a Criterion subclass, got {criterion!r} (see lsrl_lab.criteria.base.Criterion)")
    name = criterion.name
    domains.get(domain)  # an unknown domain fails here, before anything is read
    if board is not None:
        board = Path(board)
        _read_board(board)  # a bad board path fails here, before any training
    folder = Path(results) if results is not None else shipped_results(domain)
    require(folder.is_dir(), f"no shipped results at {folder} (pass --results with a folder of run folders)")
    shipped = [r for r in load_runs(folder) if domains.domain_of(r.config.env) == domain]
    require(shipped, f"no {domain} run folders under {folder} (pass --results with a folder of {domain} runs)")
    by_env = {env: [r for r in shipped if r.config.env == env] for env in _pick_envs(shipped, domain, envs, folder)}
    for env, runs in by_env.items():
        require(any(r.config.criterion == "none" for r in runs),
                f"the {env} runs in {folder} hold no 'none' run, the reference every RSI needs (add them, or "
                f"pick another folder)")
    require(all(r.config.criterion != name for r in shipped) and
            (name not in criteria.available() or criteria.get(name) is criterion),
            f"criterion name {name!r} is taken (by the library or the shipped runs); give your class another name")
    _check_fair(by_env, folder)
    shipped_seeds = sorted(set.intersection(*({r.config.seed for r in runs if r.config.criterion == "none"}
                                              for runs in by_env.values())))
    seeds = list(shipped_seeds if seeds is None else seeds)
    missing = sorted(set(seeds) - set(shipped_seeds))
    require(seeds and not missing, f"seed(s) {missing or seeds} are not among the shipped seeds "
                                   f"{shipped_seeds} (the new runs must match shipped ones)")
    shipped = [r for runs in by_env.values() for r in runs if r.config.seed in seeds]
    template = shipped[0].config
    added = name not in criteria.available()
    if added:
        criteria.register(criterion)
    try:
        configs = []
        for env, runs in by_env.items():
            for s in seeds:
                none = next(r for r in runs if r.config.criterion == "none")  # evaluated as its reference
                c = make_config(env, name, preset=runs[0].config.preset, seed=s,
                                **{k: getattr(none.config.run, k) for k in EVALUATION})
                diff = _difference(_training(runs[0].config), _training(c))
                require(diff is None, f"criterion {name!r} changes the run's settings ({diff}); a criterion "
                                      f"must leave the budget and the agent as they are")
                configs.append(c)
        out = Path(out) if out is not None else Path("runs") / f"lab-{name}-{domain}"
        report = LabReport(LabPlan(name, configs, shipped, out, [run_name(c) for c in configs]))
        if dry_run:
            return report
        report.runs = compare(configs, out, jobs=1, resume=True, progress=progress)
        every = shipped + report.runs
        report.rows = summarize_domain(every)
        report.table = format_domain_table(report.rows)
        report.figure = out / f"lab_{domain}.png"
        title = f"{criterion.label} among the shipped criteria ({template.preset} preset, seeds {seeds})"
        fig = domains.get(domain).report_figures()[0].draw(every, report.figure, title)  # the domain's first figure
        import matplotlib.pyplot as plt
        plt.close(fig)  # written to report.figure
        report.text = _placement(report.rows, name)
        report.means, _ = domain_table(every)
        if board is not None:
            report.board = write_board(board, report, criterion.label, domain, seeds)
        return report
    finally:
        if added:
            criteria.unregister(name)


def _placement(rows: list[dict], name: str) -> str:
    """One line per convention: the new criterion's RSI, its rank, and its neighbours in the row."""
    lines = []
    for key, what in (("rsi", "C^ = None's cost"), ("rsi_env_steps", "C^ = K minus warm-up")):
        ranked = sorted(rows, key=lambda r: -r[key])
        place = next(i for i, r in enumerate(ranked) if r["criterion"] == name)
        above = ranked[place - 1]["criterion"] if place > 0 else None
        below = ranked[place + 1]["criterion"] if place + 1 < len(ranked) else None
        mine = ranked[place][key]
        where = ", ".join(x for x in (f"below {above} ({ranked[place - 1][key]:.2f})" if above else "first",
                                      f"above {below} ({ranked[place + 1][key]:.2f})" if below else "last") if x)
        lines.append(f"{name}: RSI {mine:.2f} ({what}): rank {place + 1} of {len(ranked)}, {where}")
    return "\n".join(lines)


BOARD_MARK = "<!-- lsrl-lab results board (written by `lsrl-lab lab --board`; one row per criterion label) -->"
BOARD_COLUMNS = ("criterion", "entry", "domain", "budget", "seeds", "R", "switching cost", "RSI (C^=None)",
                 "reward test", "date", "lsrl_lab")


def _read_board(path: Path) -> list[dict]:
    """The rows of a results board ([] for a board not written yet); a path that cannot be one fails."""
    require(path.suffix == ".md", f"--board {path}: a board is a Markdown file (give a path ending in .md)")
    require(path.parent.is_dir(), f"--board {path}: its folder {path.parent} does not exist (create it first)")
    if not path.exists():
        return []
    lines = path.read_text().splitlines() if path.is_file() else []
    require(lines[:1] == [BOARD_MARK], f"--board {path} is not a results board: its first line is not the "
                                       f"board's mark (give a new file, or one that `lsrl-lab lab --board` wrote)")
    rows = [[cell.strip() for cell in line.strip().strip("|").split("|")] for line in lines[3:] if line.startswith("|")]
    return [dict(zip(BOARD_COLUMNS, cells)) for cells in rows if len(cells) == len(BOARD_COLUMNS)]


def _board_row(report: LabReport, criterion: str, label: str, entry: str, domain: str, seeds: list) -> dict:
    """One board row from the lab's own numbers: Table 1's RSI, and the seed-mean R and C it came from
    (averaged over the envs), the reward test passed on every env (Eq. 2's indicator, as no-log RSI > 0)."""
    row = next(r for r in report.rows if r["criterion"] == criterion)
    means = report.means
    passed = all(metrics.rsi(*means[e][criterion], *means[e]["none"], log=False) > 0 for e in means)
    config = report.plan.configs[0]
    return {"criterion": label, "entry": entry, "domain": domain,
            "budget": f"{config.preset}, {config.total_steps:,} env steps", "seeds": " ".join(map(str, seeds)),
            "R": f"{sum(means[e][criterion][0] for e in means) / len(means):.4g}",
            "switching cost": f"{sum(means[e][criterion][1] for e in means) / len(means):.4g}",
            "RSI (C^=None)": f"{row['rsi']:.2f}", "reward test": "passed" if passed else "failed",
            "date": datetime.date.today().isoformat(), "lsrl_lab": __version__}


def write_board(path: Path, report: LabReport, label: str, domain: str, seeds: list) -> Path:
    """Write the board: this domain's shipped criteria first (refreshed), then every student row, the
    row labelled `label` replaced by this run's (or added)."""
    old = _read_board(path)
    mine = report.plan.criterion
    baseline = [_board_row(report, r["criterion"], r["criterion"], "baseline", domain, seeds)
                for r in report.rows if r["criterion"] != mine]
    kept = [r for r in old if r.get("entry") == "baseline" and r.get("domain") != domain]
    students = [r for r in old if r.get("entry") != "baseline"]
    new = _board_row(report, mine, label, "student", domain, seeds)
    at = next((i for i, r in enumerate(students) if r["criterion"] == label), None)
    if at is None:
        students.append(new)
    else:
        students[at] = new
    lines = [BOARD_MARK, "| " + " | ".join(BOARD_COLUMNS) + " |", "|" + "---|" * len(BOARD_COLUMNS)]
    lines += ["| " + " | ".join(r.get(c, "") for c in BOARD_COLUMNS) + " |" for r in kept + baseline + students]
    path.write_text("\n".join(lines) + "\n")
    return path
