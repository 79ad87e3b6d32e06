"""Interactive pieces for the lessons (ipywidgets), each with a static fallback (paper Sec. 4.2-4.4).

The *threshold explorer*: an adaptive criterion records its statistic at every check (`RunResult.trace`),
so one can ask "how often would this run have switched with another sigma_f (or sigma_p)?" without
retraining. `replay_threshold` is the pure function; `plot_threshold_replay` the static figure;
`threshold_explorer` a slider in a live kernel, the static figure elsewhere. Which rule and threshold a
run used comes from its criterion class (`Criterion.threshold`). A replay is exact only up to the first
switch that differs from the recorded run: docs/threshold_explorer.md says why, and what the counts
after that step mean. Taught in notebooks/02_gymic.
"""

from __future__ import annotations

import os
from typing import NamedTuple, Sequence

import numpy as np

from . import criteria
from .errors import LsrlError

__all__ = ["Replay", "RULES", "replay_threshold", "update_schedule", "first_divergence", "criterion_rule",
           "plot_threshold_replay", "threshold_explorer", "ThresholdExplorer", "interactive_available"]

#: How each threshold rule fires: "le" for the feature criterion (sim(B) <= sigma_f), "ge" for the
#: policy criterion (delta >= sigma_p) and the info criterion (growth of lambda_min >= 2).
RULES = {"le": np.less_equal, "ge": np.greater_equal}


class Replay(NamedTuple):
    """What a threshold would have done on a recorded trace: switch steps (env steps) and their count."""

    steps: np.ndarray
    count: int


def _as_trace(trace) -> np.ndarray:
    tr = np.asarray(trace, dtype=np.float64)
    if tr.size == 0:
        return tr.reshape(0, 2)
    if tr.ndim != 2 or tr.shape[1] != 2:
        raise LsrlError(f"a trace is an (T, 2) array of (env step, statistic), got shape {tr.shape}")
    return tr


def _check_rule(rule: str) -> None:
    if rule not in RULES:
        raise LsrlError(f"rule must be 'le' (feature: switch when sim <= sigma_f) or 'ge' "
                        f"(policy: switch when delta >= sigma_p), got {rule!r}")


def replay_threshold(trace, threshold: float, rule: str, update_steps=None) -> Replay:
    """Env steps of a recorded trace at which `threshold` would have switched, and their count.

    Args:
        trace: (T, 2) array of (env step, statistic), e.g. ``RunResult.trace``.
        threshold: the threshold to try (sigma_f for "le", sigma_p for "ge").
        rule: "le" -- switch where statistic <= threshold (feature criterion, inclusive as in the
            paper); "ge" -- switch where statistic >= threshold (policy criterion; info's growth
            factor against 2).
        update_steps: optional sorted env steps at which the online network was updated
            (:func:`update_schedule` gives them for a run's config). Eq. 1
            counts a deployment only if the online net changed since the last one, so with this a
            firing check counts only if an update lies after the previous replayed switch (the
            policy and feature criteria record no statistic then anyway; info does, e.g. during the
            warm-up). None counts every firing check.

    Returns:
        ``Replay(steps, count)``: the env steps (int64, in trace order) and ``len(steps)``.

    Exact only up to the first switch that differs from the recorded run (docs/threshold_explorer.md;
    :func:`first_divergence` finds that step). NaN statistics never switch.

    Examples:
        >>> replay_threshold([[10, 0.99], [20, 0.96], [30, 0.97]], 0.97, "le")
        Replay(steps=array([20, 30]), count=2)
        >>> replay_threshold([[10, 2.5], [20, 2.2], [30, 2.1]], 2.0, "ge", update_steps=[12, 16, 24])
        Replay(steps=array([20, 30]), count=2)
    """
    _check_rule(rule)
    tr = _as_trace(trace)
    with np.errstate(invalid="ignore"):
        fires = RULES[rule](tr[:, 1], float(threshold))
    steps = tr[fires, 0].astype(np.int64)
    if update_steps is not None:
        updates = np.asarray(update_steps, dtype=np.int64)
        kept, last = [], None
        for k in steps.tolist():
            # updates in (last, k]: the deployed net would change
            done_before_k = np.searchsorted(updates, k, side="right")
            done_before_last = 0 if last is None else np.searchsorted(updates, last, side="right")
            if done_before_k > done_before_last:
                kept.append(k)
                last = k
        steps = np.asarray(kept, dtype=np.int64)
    return Replay(steps, int(steps.size))


def update_schedule(config) -> np.ndarray | None:
    """Env steps at which the run's agent updated the online net (Rainbow: every replay_period env
    steps after learning_starts; SAC: every update_every); None if the agent's config does not say."""
    schedule = getattr(getattr(config, "agent", None), "learning_steps", None)
    return None if schedule is None else schedule(config.total_steps)


def first_divergence(replayed: Sequence[int], recorded: Sequence[int]) -> int | None:
    """First env step at which two switch lists differ (a switch in one and not the other); None if equal.

    A replay is exact up to and including this step (docs/threshold_explorer.md).
    """
    a, b = set(np.asarray(replayed, dtype=np.int64).tolist()), set(np.asarray(recorded, dtype=np.int64).tolist())
    diff = a ^ b
    return min(diff) if diff else None


def criterion_rule(result) -> tuple[str, float]:
    """(rule, threshold the run used), from the run's criterion class; LsrlError if it has no threshold."""
    name = result.config.criterion
    cls = criteria.get(name)
    if cls.threshold is None:
        replayable = [c for c in criteria.available() if criteria.get(c).threshold is not None]
        raise LsrlError(f"criterion {name!r} has no threshold to replay; the explorer works on runs of "
                        f"{', '.join(replayable)}")
    return cls.threshold.rule, cls.threshold.value(result.config.criterion_params, criteria.parameters(name))


def _split(result_or_trace):
    """(trace, recorded switch steps or None, update steps or None, the run or None)."""
    if hasattr(result_or_trace, "trace") and hasattr(result_or_trace, "switch_steps"):
        run = result_or_trace
        return _as_trace(run.trace), np.asarray(run.switch_steps), update_schedule(run.config), run
    return _as_trace(result_or_trace), None, None, None


def plot_threshold_replay(result_or_trace, thresholds: Sequence[float], rule: str | None = None, ax=None):
    """Static figure: the trace over env steps, a line per threshold, a mark where each would switch.

    Args:
        result_or_trace: a ``RunResult`` (its trace, and its switches to find each replay's
            divergence step) or a bare (T, 2) trace.
        thresholds: thresholds to draw; the legend gives each one's replayed switch count.
        rule: "le" or "ge"; None takes it from the run's criterion (needs a RunResult).
        ax: a matplotlib Axes to draw on; None makes a new figure.

    Given a RunResult, the replay skips firing checks with no update since the previous replayed
    switch (see :func:`replay_threshold`), and each threshold's switches are filled up to its first
    divergence from the recorded switches (exact) and hollow after it (what the recorded trace says;
    a real run would have differed). Returns the Axes.
    """
    import matplotlib.pyplot as plt

    trace, recorded, updates, run = _split(result_or_trace)
    if rule is None:
        if run is None:
            raise LsrlError("pass rule='le' or 'ge' with a bare trace")
        rule = criterion_rule(run)[0]
    _check_rule(rule)
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.8))
    ax.plot(trace[:, 0], trace[:, 1], ".", ms=3, color="0.55", zorder=1, label="statistic at each check")
    if recorded is not None:
        for k in recorded:
            ax.axvline(k, color="k", lw=0.6, alpha=0.25, zorder=0)
    colors = plt.get_cmap("tab10")
    order = np.argsort(trace[:, 0], kind="stable")
    # A looser threshold's switches include a stricter one's: draw the loosest first, in the largest
    # rings, so that every threshold's marks stay visible.
    loosest_first = sorted(range(len(thresholds)), key=lambda i: thresholds[i], reverse=(rule == "le"))
    sizes = {i: 4 + 3 * rank for rank, i in enumerate(reversed(loosest_first))}
    replays = []
    for i, thr in enumerate(thresholds):
        rep = replay_threshold(trace, thr, rule, update_steps=updates)
        exact, label = np.ones(rep.count, dtype=bool), f"{thr:g}: {rep.count} switches"
        if recorded is not None:
            div = first_divergence(rep.steps, recorded)
            exact = rep.steps <= div if div is not None else exact
            label += f" (exact to step {div})" if div is not None else " (= recorded)"
        ax.axhline(thr, color=colors(i % 10), lw=1.2, ls="--", label=label, zorder=2)
        replays.append((rep, exact))
    for z, i in enumerate(loosest_first):
        (rep, exact), color = replays[i], colors(i % 10)
        y = trace[order[np.searchsorted(trace[order, 0], rep.steps)], 1] if rep.count else np.zeros(0)
        ax.plot(rep.steps[exact], y[exact], "o", ms=sizes[i], color=color, zorder=3 + z)
        ax.plot(rep.steps[~exact], y[~exact], "o", ms=sizes[i], mfc="none", color=color, zorder=3 + z)
    ax.set_title(_title(run, rule), fontsize=9)
    ax.set_xlabel("env steps")
    ax.set_ylabel("statistic")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best", framealpha=0.85, title="threshold: replayed switches", title_fontsize=7)
    return ax


def _title(run, rule: str) -> str:
    sym = "≤" if rule == "le" else "≥"
    title = f"replayed thresholds: switch where statistic {sym} threshold"
    if run is None:
        return title
    param = criteria.get(run.config.criterion).threshold
    params = f"{param.param} = {criterion_rule(run)[1]:g}, " if param and param.param else ""
    return (f"{run.config.criterion} run ({params}seed {run.config.seed}, {run.switching_cost} recorded switches "
            f"in grey)\n{title}; filled: exact, hollow: after divergence")


def interactive_available() -> bool:
    """Whether a slider can work here: ipywidgets importable, a live Jupyter kernel, not a test or smoke run.

    Falls back (False) under ``LSRL_SMOKE=1``, under pytest/nbmake (``PYTEST_CURRENT_TEST`` is set in
    the kernel it starts), with ``LSRL_STATIC_WIDGETS=1``, outside IPython, or in a terminal IPython.
    Whether a browser frontend renders widgets cannot be detected from the kernel; if the slider
    does not appear, pass ``interactive=False``.
    """
    if os.environ.get("LSRL_SMOKE") == "1" or os.environ.get("LSRL_STATIC_WIDGETS") == "1":
        return False
    if "PYTEST_CURRENT_TEST" in os.environ:
        return False
    try:
        import ipywidgets  # noqa: F401
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


def _default_thresholds(trace: np.ndarray, recorded_threshold: float, rule: str) -> list[float]:
    """The run's own threshold and two others from the trace: its median and a stricter quantile."""
    values = trace[np.isfinite(trace[:, 1]), 1] if trace.size else np.array([])
    picks = [recorded_threshold]
    if values.size:
        for q in ((0.1, 0.5) if rule == "le" else (0.5, 0.9)):
            v = float(np.quantile(values, q))
            v = float(f"{v:.4g}")
            if all(abs(v - p) > 1e-9 for p in picks):
                picks.append(v)
    return sorted(picks)


class ThresholdExplorer:
    """What :func:`threshold_explorer` returns; displays itself as the slider or as the static figure.

    Attributes: ``mode`` ("interactive" or "static"), ``figure`` (the static figure, or the latest
    one drawn by the slider), ``widget`` (the ipywidgets box, None when static), ``rule``.
    """

    def __init__(self, mode: str, figure, widget, rule: str):
        self.mode, self.figure, self.widget, self.rule = mode, figure, widget, rule

    def _ipython_display_(self):
        from IPython.display import display
        display(self.widget if self.widget is not None else self.figure)

    def __repr__(self) -> str:
        return f"ThresholdExplorer(mode={self.mode!r}, rule={self.rule!r})"


def threshold_explorer(result, rule: str | None = None, thresholds: Sequence[float] | None = None,
                       interactive: bool | None = None) -> ThresholdExplorer:
    """A slider over the threshold of a recorded run, or the static figure where no slider can work.

    Args:
        result: a ``RunResult`` of a feature, policy or info run (``trace`` must be non-empty to be
            informative).
        rule: "le" / "ge"; None takes it from the run's criterion (feature "le", policy and info "ge").
        thresholds: for the static figure; None uses the run's own threshold and two taken from
            the trace. The slider starts at the run's own threshold.
        interactive: None decides with :func:`interactive_available`; False forces the static figure.

    Returns a :class:`ThresholdExplorer`; leave it as the last expression of a cell to show it. It
    never blocks: the slider only redraws on change, and anything that cannot build a widget falls
    back to the static figure. Read docs/threshold_explorer.md before trusting the counts: a replay
    is exact only up to the first switch that differs from the recorded run.
    """
    import matplotlib.pyplot as plt

    run_rule, own = criterion_rule(result)
    rule = rule or run_rule
    _check_rule(rule)
    trace = _as_trace(result.trace)
    if interactive is None:
        interactive = interactive_available()
    if interactive:
        try:
            return _slider(result, rule, own, trace)
        except Exception:  # noqa: BLE001  (no frontend machinery: fall back, never fail a lesson)
            pass
    picks = list(thresholds) if thresholds is not None else _default_thresholds(trace, own, rule)
    fig, ax = plt.subplots(figsize=(8, 3.8))
    plot_threshold_replay(result, picks, rule, ax=ax)
    fig.tight_layout()
    plt.close(fig)  # shown once, by the explorer's display, not again by the inline backend
    return ThresholdExplorer("static", fig, None, rule)


def _slider_name(result) -> str:
    param = criteria.get(result.config.criterion).threshold.param
    return {"sigma_f": "σ_f", "sigma_p": "σ_p"}.get(param, param or "threshold")


def _slider(result, rule: str, own: float, trace: np.ndarray) -> ThresholdExplorer:
    import ipywidgets as widgets
    import matplotlib.pyplot as plt
    from IPython.display import clear_output, display

    values = trace[np.isfinite(trace[:, 1]), 1] if trace.size else np.array([own])
    lo, hi = float(min(values.min(), own)), float(max(values.max(), own))
    if hi - lo < 1e-9:
        lo, hi = lo - 0.01, hi + 0.01
    slider = widgets.FloatSlider(value=own, min=lo, max=hi, step=(hi - lo) / 200, readout_format=".4f",
                                 description=_slider_name(result), continuous_update=False,
                                 layout=widgets.Layout(width="70%"))
    out = widgets.Output()
    box = widgets.VBox([slider, out])
    explorer = ThresholdExplorer("interactive", None, box, rule)

    def draw(change=None):
        with out:
            clear_output(wait=True)
            fig, ax = plt.subplots(figsize=(8, 3.8))
            plot_threshold_replay(result, [own, slider.value] if slider.value != own else [own], rule, ax=ax)
            fig.tight_layout()
            explorer.figure = fig
            display(fig)
            plt.close(fig)

    slider.observe(draw, names="value")
    draw()
    return explorer
