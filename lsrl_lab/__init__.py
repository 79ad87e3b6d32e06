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

Importing the package registers the GYMIC simulator as gymnasium.make("lsrl_lab/GYMIC-v0").
"""

__version__ = "0.1.0"

from . import batch, criteria, envs, metrics, results, runs  # noqa: E402  (envs registers GYMIC)
from .batch import benchmark, compare  # noqa: E402
from .config import Config, make_config  # noqa: E402
from .runs import RunResult, load_run, load_runs, train  # noqa: E402
from .reporting import report  # noqa: E402
from .criterion_lab import lab  # noqa: E402

__all__ = ["Config", "RunResult", "batch", "benchmark", "compare", "criteria", "envs", "load_run", "load_runs",
           "lab", "make_config", "metrics", "report", "results", "runs", "train", "__version__"]
