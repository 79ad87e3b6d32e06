"""lsrl_lab: a course package that teaches and reproduces *A Benchmark for Low-Switching-Cost RL*.

Public entry points:

    cfg = lsrl_lab.make_config(env="gymic", criterion="feature", preset="smoke", seed=0)
    result = lsrl_lab.train(cfg)      # RunResult: switch_steps, switching_cost, eval_curve, ...
    lsrl_lab.compare([cfg, ...], "runs/mine", jobs=2)
    lsrl_lab.benchmark("mujoco", preset="paper", seeds=(0, 1, 2))
    lsrl_lab.report("results/gymic")  # Table 1's row, the tables and figures, from run folders
    lsrl_lab.lab(MyCriterion, domain="gymic")  # a criterion of your own, placed in the shipped row

Envs: "gymic", "atari:<Game>" (the 56 games, e.g. "atari:Pong"; needs the atari extra) and
"mujoco:<Task>" (Swimmer, HalfCheetah, Ant, Walker2d, Hopper, Humanoid; needs the mujoco extra).
The protocol the library follows is written out in docs/protocol.md.

The names above load on first use, so `import lsrl_lab` (and `lsrl-lab --help`) stays fast and does not
import torch. `lsrl_lab.envs`, which everything that makes a config or an env imports, registers the GYMIC
simulator as gymnasium.make("lsrl_lab/GYMIC-v0").
"""

import importlib

from ._version import __version__ as __version__  # re-exported: lsrl_lab.__version__

_MODULES = ("batch", "criteria", "envs", "metrics", "results", "runs")
_NAMES = {"benchmark": "batch", "compare": "batch", "Config": "config", "make_config": "config",
          "RunResult": "runs", "load_run": "runs", "load_runs": "runs", "train": "runs", "report": "reporting",
          "lab": "criterion_lab"}

__all__ = sorted([*_MODULES, *_NAMES, "__version__"])


def __getattr__(name: str):
    """Load a public name, or any submodule (lsrl_lab.plots, lsrl_lab.errors, ...), on first use (PEP 562)."""
    if name.startswith("__"):
        raise AttributeError(f"module 'lsrl_lab' has no attribute {name!r}")
    if name in _NAMES:
        value = getattr(importlib.import_module(f".{_NAMES[name]}", __name__), name)
    else:
        try:
            value = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module 'lsrl_lab' has no attribute {name!r}") from None
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
