"""Figures of the benchmark: Fig. 1-style reward and switching-cost curves (paper Sec. 5.3).

Taught in notebooks/02_gymic and 06_rsi_and_results.
"""

from __future__ import annotations

import numpy as np

COLORS = {"none": "#444444", "fix": "#1f77b4", "policy": "#ff7f0e", "feature": "#d62728",
          "visitation": "#2ca02c", "info": "#9467bd"}


def label(result) -> str:
    """The paper's name for a run's criterion: None, FIX_1000, Policy, Feature, Visitation, Info."""
    c = result.config.criterion
    if c == "fix":
        return f"FIX_{result.config.criterion_params.get('n', 1000)}"
    return c.capitalize()


def _group(results):
    groups: dict[str, list] = {}
    for r in results:
        groups.setdefault(label(r), []).append(r)
    return groups


def plot_comparison(results, path=None, title: str | None = None):
    """Reward of the deployed policy (top) and switching cost on a log scale (bottom), mean ± std over seeds."""
    import matplotlib
    if path is not None and matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
    for name, runs in _group(results).items():
        color = COLORS.get(runs[0].config.criterion)
        steps = runs[0].eval_curve[:, 0]
        curves = np.array([r.eval_curve[: len(steps), 1] for r in runs])
        mean = curves.mean(0)
        top.plot(steps, mean, color=color, label=name)
        if len(runs) > 1:
            top.fill_between(steps, mean - curves.std(0), mean + curves.std(0), color=color, alpha=0.15)
        grid = np.linspace(0, runs[0].config.total_steps, 400)
        cost = np.array([r.cost_curve(grid) for r in runs]).mean(0)
        bottom.plot(grid, np.maximum(cost, 0.8), color=color, label=name)
    top.set_ylabel("evaluation return\n(deployed policy)")
    top.legend(fontsize=8, ncol=3)
    top.grid(alpha=0.3)
    bottom.set_yscale("log")
    bottom.set_ylabel("switching cost")
    bottom.set_xlabel("env steps")
    bottom.grid(alpha=0.3, which="both")
    if title:
        top.set_title(title)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
