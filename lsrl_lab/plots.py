"""Figures of the benchmark from run results (paper Sec. 5.3): Fig. 1 (one env's reward and switching
cost), Fig. 2 (action difference vs feature similarity per update on Pong), Fig. 3 (Atari mean
human-normalised score and switching cost normalised by None), Figs. 4 / 5 (a grid of per-game or
per-task reward and switching-cost curves), and the bootstrap intervals of R and RSI (beyond the paper).

Every function takes `RunResult`s (from `train`, `compare` or `load_runs`), averages over seeds, returns
the matplotlib figure and saves it when given a path.
Taught in notebooks/02_gymic, 03_atari, 04_mujoco and 06_rsi_and_results.
"""

from __future__ import annotations

import numpy as np

from . import criteria
from .errors import LsrlError


def label(result) -> str:
    """The paper's name for a run's criterion (its class's label): None, FIX_1000, Policy, Feature, ..."""
    return criteria.label(result.config.criterion, result.config.criterion_params)


def color_of(result) -> str | None:
    """The criterion's colour in every figure (its class's `color`; None: matplotlib's next one)."""
    return criteria.get(result.config.criterion).color


def linestyle_of(result) -> str:
    """Solid for a criterion, dashed for a named ablation of it (criteria.row: info's text form), which
    shares its criterion's colour."""
    ablation = criteria.row(result.config.criterion, result.config.criterion_params) != result.config.criterion
    return "--" if ablation else "-"


def _group(results, key=label) -> dict[str, list]:
    """Runs grouped by `key`; grouped by criterion label, in the paper's order (for the legends)."""
    groups: dict[str, list] = {}
    for r in results:
        groups.setdefault(key(r), []).append(r)
    if key is label:
        groups = dict(sorted(groups.items(), key=lambda g: criteria.get(g[1][0].config.criterion).order))
    return groups


def _pyplot(path):
    import matplotlib
    if path is not None and matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _finish(fig, path, rect=None):
    fig.tight_layout(rect=rect)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def step_label(x, _pos=None) -> str:
    """A step count as a tick label: 0, 500, 20K, 1.5M (full counts overlap on narrow panels)."""
    for scale, suffix in ((1e6, "M"), (1e3, "K")):
        if abs(x) >= scale:
            return f"{x / scale:g}{suffix}"
    return f"{x:g}"


def _steps_axis(ax, xlabel=True):
    from matplotlib.ticker import FuncFormatter
    if xlabel:
        ax.set_xlabel("env steps")
    ax.xaxis.set_major_formatter(FuncFormatter(step_label))


def _curves(runs) -> dict[str, np.ndarray]:
    """What the figures draw of a group of runs: the evaluation steps, the seed-mean and std of the
    evaluation returns, and the seed-mean switching cost on a 400-point grid of env steps."""
    n = min(len(r.eval_curve) for r in runs)
    returns = np.array([r.eval_curve[:n, 1] for r in runs])
    grid = np.linspace(0, runs[0].config.total_steps, 400)
    return {"steps": runs[0].eval_curve[:n, 0], "mean": returns.mean(0), "std": returns.std(0), "grid": grid,
            "cost": np.array([r.cost_curve(grid) for r in runs]).mean(0)}


def identical_groups(groups: dict[str, list]) -> list[list[str]]:
    """The labels whose drawn curves coincide exactly (reward and switching cost), e.g. [["None", "Visitation"]]:
    one line lies under the other, so the figures say so."""
    curves = {name: _curves(runs) for name, runs in groups.items()}
    found: list[list[str]] = []
    for name, c in curves.items():
        same = next((g for g in found if all(np.array_equal(c[k], curves[g[0]][k]) for k in c)), None)
        if same is not None:
            same.append(name)
        else:
            found.append([name])
    return [g for g in found if len(g) > 1]


def identical_note(groups: dict[str, list]) -> str:
    """"None = Visitation (identical)" for each set of coinciding curves; "" when none coincide."""
    return "; ".join(" = ".join(g) + " (identical)" for g in identical_groups(groups))


def _draw_reward(ax, runs, color, name):
    """Seed-mean (± std) evaluation curve of a group of runs."""
    c = _curves(runs)
    ax.plot(c["steps"], c["mean"], color=color, ls=linestyle_of(runs[0]), label=name)
    if len(runs) > 1:
        ax.fill_between(c["steps"], c["mean"] - c["std"], c["mean"] + c["std"], color=color, alpha=0.15)


def _draw_cost(ax, runs, color, name):
    c = _curves(runs)
    ax.plot(c["grid"], c["cost"], color=color, ls=linestyle_of(runs[0]), label=name)


def _cost_axis(ax, linthresh: float = 1.0):
    """Log above `linthresh`, linear below it down to 0: a zero cost lies on the axis, not under it."""
    ax.set_yscale("symlog", linthresh=linthresh, linscale=0.5)
    ax.set_ylim(bottom=0)


def _style_pair(top, bottom, ylabel="evaluation return\n(deployed policy)", legend=True, note=""):
    top.set_ylabel(ylabel)
    if legend:
        if note:  # an empty handle: the note reads as the legend's last entry
            top.plot([], [], " ", label=note)
        top.legend(fontsize=8, ncol=3)
    top.grid(alpha=0.3)
    _steps_axis(top, xlabel=False)
    _cost_axis(bottom)
    bottom.set_ylabel("switching cost")
    _steps_axis(bottom)
    bottom.grid(alpha=0.3, which="both")


def plot_comparison(results, path=None, title: str | None = None):
    """Fig. 1: reward of the deployed policy (top) and switching cost on a log scale (bottom), mean ± std over seeds."""
    plt = _pyplot(path)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
    groups = _group(results)
    for name, runs in groups.items():
        color = color_of(runs[0])
        _draw_reward(top, runs, color, name)
        _draw_cost(bottom, runs, color, name)
    _style_pair(top, bottom, note=identical_note(groups))
    if title:
        top.set_title(title)
    return _finish(fig, path)


def plot_grid(results, envs=None, path=None, ncols: int = 4, title: str | None = None):
    """Figs. 4 and 5: for each env (game or task) its reward curves above its switching-cost curves (log).

    `envs` picks and orders the envs shown (default: all in `results`, in order of appearance).
    """
    plt = _pyplot(path)
    by_env = _group(results, key=lambda r: r.config.env)
    envs = list(by_env) if envs is None else list(envs)
    missing = [e for e in envs if e not in by_env]
    if missing or not envs:
        raise LsrlError(f"no runs for env(s) {', '.join(missing) or '(none given)'}; the results hold "
                        f"{', '.join(by_env) or 'no runs'}")
    ncols = max(1, min(ncols, len(envs)))
    nrows = -(-len(envs) // ncols)
    fig, axes = plt.subplots(2 * nrows, ncols, figsize=(3.6 * ncols, 4.6 * nrows), squeeze=False,
                             gridspec_kw={"height_ratios": [3, 2] * nrows})
    # one colour per criterion across the panels (one a criterion class leaves open: the next of the
    # cycle), and a legend naming every criterion of any panel: a benchmark under way may lack some
    shown = _group(r for r in results if r.config.env in envs)
    colors = {name: color_of(runs[0]) or f"C{k}" for k, (name, runs) in enumerate(shown.items())}
    for i, env in enumerate(envs):
        top, bottom = axes[2 * (i // ncols), i % ncols], axes[2 * (i // ncols) + 1, i % ncols]
        groups = _group(by_env[env])
        for name, runs in groups.items():
            _draw_reward(top, runs, colors[name], name)
            _draw_cost(bottom, runs, colors[name], name)
        _style_pair(top, bottom, ylabel="return" if i % ncols == 0 else "", legend=False)
        note = identical_note(groups)
        if note:  # one line under another: say so in the panel
            top.text(0.02, 0.98, note, transform=top.transAxes, fontsize=7, va="top")
        if i % ncols:
            bottom.set_ylabel("")
        top.set_title(env.partition(":")[2] or env, fontsize=10)
    for j in range(len(envs), nrows * ncols):
        axes[2 * (j // ncols), j % ncols].axis("off")
        axes[2 * (j // ncols) + 1, j % ncols].axis("off")
    fig.legend([plt.Line2D([], [], color=c) for c in colors.values()], list(colors), loc="lower center",
               ncol=6, fontsize=9, frameon=False)
    if title:
        fig.suptitle(title)
    return _finish(fig, path, rect=(0, 0.04, 1, 1))  # room for the shared legend below


def atari_summary(results, points: int = 50) -> dict[str, dict[str, np.ndarray]]:
    """The numbers behind Fig. 3, per criterion label: mean HNS across games vs env steps, and the
    switching cost normalised per game by None's final cost on that game, averaged across games.

    Every game must have its None runs (the normaliser). Curves are seed-means per game, then means
    over games, on a common grid of `points` env steps.
    """
    from .metrics import human_normalized_score

    by_env = _group(results, key=lambda r: r.config.env)
    if not by_env or not all(e.startswith("atari:") for e in by_env):
        raise LsrlError("atari_summary needs Atari runs (env 'atari:<Game>')")
    no_none = [e for e, runs in by_env.items() if not any(r.config.criterion == "none" for r in runs)]
    if no_none:
        raise LsrlError(f"normalising the switching cost needs the 'none' runs of every game; missing for "
                        f"{', '.join(no_none)}")
    horizon = min(r.config.total_steps for r in results)
    grid = np.linspace(0, horizon, points)
    per_label: dict[str, dict[str, list]] = {}
    for env, runs in by_env.items():
        game = env.partition(":")[2]
        none_cost = np.mean([r.switching_cost for r in runs if r.config.criterion == "none"])
        for name, group in _group(runs).items():
            hns = np.mean([np.interp(grid, r.eval_curve[:, 0], human_normalized_score(game, r.eval_curve[:, 1]))
                           for r in group], axis=0)
            cost = np.mean([r.cost_curve(grid) for r in group], axis=0) / max(none_cost, 1.0)
            entry = per_label.setdefault(name, {"hns": [], "cost": [], "criterion": group[0].config.criterion,
                                                "ls": linestyle_of(group[0])})
            entry["hns"].append(hns)
            entry["cost"].append(cost)
    return {name: {"steps": grid, "hns": np.mean(e["hns"], axis=0), "cost": np.mean(e["cost"], axis=0),
                   "games": len(e["hns"]), "criterion": e["criterion"], "ls": e["ls"]} for name, e in per_label.items()}


def plot_atari_summary(results, path=None, title: str | None = None):
    """Fig. 3: mean human-normalised score across games (left) and switching cost normalised by None (right, log)."""
    plt = _pyplot(path)
    summary = atari_summary(results)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for name, s in summary.items():
        color = criteria.get(s["criterion"]).color
        left.plot(s["steps"], s["hns"], color=color, ls=s["ls"], label=name)
        right.plot(s["steps"], s["cost"], color=color, ls=s["ls"], label=name)
    games = max(s["games"] for s in summary.values())
    left.set_ylabel(f"human-normalised score\n(mean over {games} game{'s' * (games > 1)})")
    right.set_ylabel("switching cost / None's")
    positive = [c[c > 0].min() for c in (s["cost"] for s in summary.values()) if (c > 0).any()]
    _cost_axis(right, linthresh=10.0 ** np.floor(np.log10(min(positive, default=1.0))))  # 0: on the axis
    for ax in (left, right):
        _steps_axis(ax)
        ax.grid(alpha=0.3, which="both")
    left.legend(fontsize=8, ncol=2)
    if title:
        fig.suptitle(title)
    return _finish(fig, path)


def plot_intervals(rows, path=None, title: str | None = None):
    """Each task's R (interquartile mean over runs) and the domain-average RSI, with stratified-bootstrap
    intervals (`results.intervals` rows): one panel per task, then the RSI panel; a dot per criterion,
    its bar the interval, labelled with its number of runs."""
    plt = _pyplot(path)
    envs = list(dict.fromkeys(r["env"] for r in rows if r["env"] != "all"))
    if not envs:
        raise LsrlError("no interval rows to draw (build them with results.intervals(runs))")
    panels = [(env, [r for r in rows if r["env"] == env], "reward_iqm", "reward_ci", "R, IQM over runs")
              for env in envs] + [("domain average", [r for r in rows if r["env"] == "all"], "rsi", "rsi_ci",
                                   "RSI (C^ = None's cost)")]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 0.45 * len(panels[-1][1]) + 1.6),
                             squeeze=False, sharey=True)
    for ax, (name, panel, key, ci, xlabel) in zip(axes[0], panels):
        for y, r in enumerate(panel):
            color = criteria.get(r["criterion"].partition("-")[0]).color if r["criterion"].partition("-")[0] \
                in criteria.available() else None
            lo, hi = r[ci]
            ax.errorbar([r[key]], [y], xerr=[[r[key] - lo], [hi - r[key]]], fmt="o", color=color, capsize=3,
                        mfc="white" if "-" in r["criterion"] else color)
        ax.set_yticks(range(len(panel)), [f"{r['criterion']} ({r.get('seeds', r.get('envs'))})" for r in panel])
        ax.set_title(name.partition(":")[2] or name, fontsize=10)
        ax.set_xlabel(xlabel, fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    axes[0][0].invert_yaxis()
    if title:
        fig.suptitle(title, fontsize=10)
    return _finish(fig, path)


def plot_update_differences(record, path=None, title: str | None = None, smooth: int = 1):
    """Fig. 2: action difference and feature similarity between successive online networks, per update.

    `record` is a `diagnostics.UpdateDifferences`; `smooth` > 1 adds a running mean over that many points.
    """
    plt = _pyplot(path)
    fig, ax = plt.subplots(figsize=(7, 3.8))
    series = (("action difference", record.action_difference, "#ff7f0e"),
              ("feature similarity", record.feature_similarity, "#d62728"))
    for name, values, color in series:
        ax.plot(record.steps, values, color=color, alpha=0.35 if smooth > 1 else 1.0, lw=0.8,
                label=name if smooth <= 1 else f"{name} (per update)")
        if smooth > 1 and len(values) >= smooth:
            kernel = np.ones(smooth) / smooth
            ax.plot(record.steps[smooth - 1:], np.convolve(values, kernel, mode="valid"), color=color,
                    label=f"{name} (mean of {smooth})")
    _steps_axis(ax)
    ax.set_ylabel("between successive online networks")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return _finish(fig, path)
