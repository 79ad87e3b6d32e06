"""Environments of the benchmark and `make_env` (paper Sec. 5; protocol §4).

Names: "gymic" (the synthetic sepsis simulator), "atari:<Game>" for the 56 ALE games in ALE's
CamelCase spelling ("atari:Pong", "atari:MontezumaRevenge"), and "mujoco:<Task>" for Swimmer,
HalfCheetah, Ant, Walker2d, Hopper and Humanoid (Gymnasium's v5 tasks). `make_env(name)` builds the
training env, `make_env(name, evaluation=True)` the evaluation one (Atari: full games, no life-loss
terminal). The bare envs are returned: no Gymnasium checker wrappers on the hot path.
Importing lsrl_lab.envs (as making any config or env does) registers `gymnasium.make("lsrl_lab/GYMIC-v0")`.
"""

from __future__ import annotations

import gymnasium
import numpy as np

from ..errors import LsrlError
from ..names import close_matches, name_key

GYMIC_ID = "lsrl_lab/GYMIC-v0"
if GYMIC_ID not in gymnasium.registry:
    gymnasium.register(id=GYMIC_ID, entry_point="lsrl_lab.envs.gymic:GymicEnv")

MUJOCO_TASKS = ("Swimmer", "HalfCheetah", "Ant", "Walker2d", "Hopper", "Humanoid")
MUJOCO_INSTALL = 'pip install "lsrl_lab[mujoco]" (from a clone: pip install -e ".[mujoco]")'


def _mujoco_task(task: str) -> str:
    by_key = {name_key(t): t for t in MUJOCO_TASKS}
    key = name_key(task.strip().removesuffix("-v5"))
    if key not in by_key:
        close = close_matches(task, MUJOCO_TASKS)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise LsrlError(f"unknown MuJoCo task {task!r}{hint}; choose one of: {', '.join(MUJOCO_TASKS)}")
    return by_key[key]


def canonical_env(name: str) -> str:
    """The canonical spelling of an env name: "gymic", "atari:Pong", "mujoco:HalfCheetah".

    Accepts any case and the data table's snake_case game names ("atari:montezuma_revenge").
    """
    if not isinstance(name, str) or not name.strip():
        raise LsrlError(f"env must be a name like 'gymic', 'atari:Pong' or 'mujoco:Hopper', got {name!r}")
    domain, _, rest = name.strip().partition(":")
    domain = domain.lower()
    if domain == "gymic" and not rest:
        return "gymic"
    if domain == "atari" and rest:
        from .atari import resolve_game
        return f"atari:{resolve_game(rest)}"
    if domain == "mujoco" and rest:
        return f"mujoco:{_mujoco_task(rest)}"
    hint = ""
    for prefix in ("atari", "mujoco"):  # a bare game or task name: say which prefix it needs
        try:
            hint = f"did you mean {canonical_env(f'{prefix}:{name.strip()}')!r}? "
            break
        except LsrlError:
            pass
    raise LsrlError(f"unknown env {name!r} ({hint}use 'gymic', 'atari:<Game>' with one of the 56 games in "
                    f"lsrl_lab.envs.atari.GAMES, e.g. 'atari:Pong', or 'mujoco:<Task>' with Task one of "
                    f"{', '.join(MUJOCO_TASKS)})")


def domain_of(name: str) -> str:
    """The domain ("gymic", "atari" or "mujoco") an env name belongs to; presets are per domain."""
    return canonical_env(name).partition(":")[0]


def _gymic(_task, evaluation):
    from .gymic import GymicEnv
    return GymicEnv()


def _atari(game, evaluation):
    from .atari import make_atari
    return make_atari(game, evaluation=evaluation)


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


def _mujoco(task, evaluation):
    try:
        import imageio  # noqa: F401  (Gymnasium's MuJoCo package imports it)
        import mujoco  # noqa: F401
    except ImportError as e:
        raise LsrlError(f"the MuJoCo tasks need the mujoco extra ({e.name} is missing): {MUJOCO_INSTALL}") from None
    _route_mujoco_warnings()
    return gymnasium.make(f"{task}-v5", disable_env_checker=True)


FACTORIES = {"gymic": _gymic, "atari": _atari, "mujoco": _mujoco}


def _mujoco_state(env, state: dict | None = None):
    """Get (state=None) or set MuJoCo's integration state (qpos, qvel, act, warm start, time), the env's
    RNG and the Gymnasium wrappers' counters of a gymnasium.make'd task."""
    import mujoco
    core, spec = env.unwrapped, mujoco.mjtState.mjSTATE_INTEGRATION
    wrappers = []
    w = env
    while w is not core:
        wrappers.append(w)
        w = w.env
    if state is None:
        physics = np.empty(mujoco.mj_stateSize(core.model, spec))
        mujoco.mj_getState(core.model, core.data, physics, spec)
        return {"physics": physics, "rng": core.np_random.bit_generator.state,
                "wrappers": {type(w).__name__: {k: v for k, v in vars(w).items() if k in _WRAPPER_COUNTERS}
                             for w in wrappers}}
    mujoco.mj_setState(core.model, core.data, state["physics"], spec)
    core.np_random.bit_generator.state = state["rng"]
    for w in wrappers:
        for name, value in state["wrappers"].get(type(w).__name__, {}).items():
            setattr(w, name, value)
    return None


_WRAPPER_COUNTERS = ("_elapsed_steps", "_has_reset")  # TimeLimit, OrderEnforcing


def env_state(env) -> dict:
    """The whole state of a training env from make_env, so that a resumed run continues it bit for bit.

    GYMIC and Atari envs say it themselves (`get_state`); MuJoCo tasks through MuJoCo's own state
    functions. Any other env cannot be checkpointed: run it with checkpoint_every=0.
    """
    if hasattr(env, "get_state"):
        return env.get_state()
    if type(env.unwrapped).__module__.startswith("gymnasium.envs.mujoco"):
        return _mujoco_state(env)
    raise LsrlError(f"cannot checkpoint an env of type {type(env.unwrapped).__name__} (only GYMIC, Atari and "
                    f"MuJoCo envs can be captured); set checkpoint_every=0")


def set_env_state(env, state: dict) -> None:
    """Restore `env_state(env)` into an env made by the same make_env call."""
    if hasattr(env, "set_state"):
        env.set_state(state)
    else:
        _mujoco_state(env, state)


def make_env(name: str, evaluation: bool = False):
    """A fresh environment for `name` ("gymic", "atari:Pong", "mujoco:Hopper"); see the module docstring."""
    domain, _, task = canonical_env(name).partition(":")
    return FACTORIES[domain](task, evaluation)
