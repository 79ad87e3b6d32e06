"""The MuJoCo tasks of the paper (Sec. 5.3; protocol §4): Gymnasium's v5 Swimmer, HalfCheetah, Ant, Walker2d,
Hopper and Humanoid, made bare (no env checker) and wrapped in `Stateful` so that a checkpoint captures
MuJoCo's integration state, the env's RNG and the wrappers' counters. Needs `pip install "lsrl_lab[mujoco]"`.
Taught in notebooks/04_mujoco.
"""

from __future__ import annotations

import functools

import gymnasium
import numpy as np

from .. import domains
from ..errors import LsrlError
from ..names import close_matches, name_key

__all__ = ["MUJOCO_TASKS", "Stateful", "make_mujoco", "resolve_task"]

MUJOCO_TASKS = ("Swimmer", "HalfCheetah", "Ant", "Walker2d", "Hopper", "Humanoid")
MUJOCO_INSTALL = 'pip install "lsrl_lab[mujoco]" (from a clone: pip install -e ".[mujoco]")'


def resolve_task(task: str) -> str:
    """The canonical spelling of a MuJoCo task ("hopper", "Hopper-v5" -> "Hopper")."""
    by_key = {name_key(t): t for t in MUJOCO_TASKS}
    key = name_key(task.strip().removesuffix("-v5"))
    if key not in by_key:
        close = close_matches(task, MUJOCO_TASKS)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise LsrlError(f"unknown MuJoCo task {task!r}{hint}; choose one of: {', '.join(MUJOCO_TASKS)}")
    return by_key[key]


def _mujoco_warning(msg: str) -> None:
    import logging
    import warnings
    if "deprecated" in msg:  # e.g. HalfCheetah's XML uses 'settotalmass': harmless, and said at every make
        logging.getLogger("lsrl_lab.mujoco").debug("MuJoCo: %s", msg)
    else:
        warnings.warn(f"MuJoCo: {msg}", RuntimeWarning, stacklevel=2)


def _route_mujoco_warnings() -> None:
    """Send MuJoCo's warnings to Python (`warnings`; deprecation notes to the debug log) instead of a
    MUJOCO_LOG.TXT in the working folder."""
    import mujoco
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_mujoco_warning)


_WRAPPER_COUNTERS = ("_elapsed_steps", "_has_reset")  # TimeLimit, OrderEnforcing


class Stateful(gymnasium.Wrapper):
    """A gymnasium.make'd MuJoCo task with `get_state` / `set_state`: MuJoCo's integration state (qpos,
    qvel, act, warm start, time), the env's RNG and the counters of the wrappers below this one."""

    def _chain(self):
        core, wrappers, w = self.env.unwrapped, [], self.env
        while w is not core:
            wrappers.append(w)
            w = w.env
        return core, wrappers

    def get_state(self) -> dict:
        import mujoco
        core, wrappers = self._chain()
        physics = np.empty(mujoco.mj_stateSize(core.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(core.model, core.data, physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        return {"physics": physics, "rng": core.np_random.bit_generator.state,
                "wrappers": {type(w).__name__: {k: v for k, v in vars(w).items() if k in _WRAPPER_COUNTERS}
                             for w in wrappers}}

    def set_state(self, state: dict) -> None:
        import mujoco
        core, wrappers = self._chain()
        mujoco.mj_setState(core.model, core.data, state["physics"], mujoco.mjtState.mjSTATE_INTEGRATION)
        core.np_random.bit_generator.state = state["rng"]
        for w in wrappers:
            for name, value in state["wrappers"].get(type(w).__name__, {}).items():
                setattr(w, name, value)


def make_mujoco(task: str, evaluation: bool = False) -> Stateful:
    """A fresh `<Task>-v5` env (the same for training and evaluation)."""
    try:
        import imageio  # noqa: F401  (Gymnasium's MuJoCo package imports it)
        import mujoco  # noqa: F401
    except ImportError as e:
        raise LsrlError(f"the MuJoCo tasks need the mujoco extra ({e.name} is missing): {MUJOCO_INSTALL}") from None
    _route_mujoco_warnings()
    return Stateful(gymnasium.make(f"{resolve_task(task)}-v5", disable_env_checker=True))


# --- the domain (lsrl_lab.domains) ------------------------------------------------------------------

@functools.cache
def presets() -> dict:
    """MuJoCo's budgets (docs/protocol.md §3-5)."""
    from ..agents.sac import SACConfig
    from ..config import Preset, RunSettings, small_batches
    return {
        # The paper's SAC table: 1.5M env steps, the deterministic deployed policy evaluated every 10K
        # env steps over 10 episodes; SACConfig's defaults are the table's values.
        "paper": Preset(RunSettings(total_steps=1_500_000, eval_every=10_000, eval_episodes=10,
                                    checkpoint_every=50_000), SACConfig()),
        # A laptop's look at the paper's curves: 100K env steps, the deployed policy evaluated every 2K
        # (5 episodes), so the last 10% (the R of RSI) holds 5 evaluations, 25 episodes. Evaluation runs
        # on its own env and seeds and never touches training (tests/test_domains.py checks it).
        "quick": Preset(RunSettings(total_steps=100_000, eval_every=2_000, eval_episodes=5, checkpoint_every=25_000),
                        SACConfig(learning_starts=5_000, replay_capacity=100_000)),
        # Seconds per run: a 500-step warm-up, then 30 rounds of 50 updates.
        "smoke": Preset(RunSettings(total_steps=2_000, eval_every=1_000, eval_episodes=2),
                        SACConfig(learning_starts=500, replay_capacity=5_000), small_batches()),
    }


domains.register(domains.Domain(
    name="mujoco", agent="sac", make=make_mujoco, presets=presets, tasks=MUJOCO_TASKS, resolve=resolve_task,
    naming=f"'mujoco:<Task>' with Task one of {', '.join(MUJOCO_TASKS)}",
    figures=(domains.Figure("fig5_mujoco.png", "Fig. 5, MuJoCo", "plot_grid", {"ncols": 3}),),
    # the paper's per-task values (App. B's SAC table)
    task_overrides={"Humanoid": {"alpha": 0.05}, "Swimmer": {"lr": 3e-4}},
    requires=("mujoco", "imageio")))
