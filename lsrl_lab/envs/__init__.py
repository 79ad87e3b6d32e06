"""Environments of the benchmark and `make_env` (paper Sec. 5; protocol §4).

Names: "gymic" (the synthetic sepsis simulator), "atari:<Game>" for the 56 ALE games in ALE's
CamelCase spelling ("atari:Pong", "atari:MontezumaRevenge"), and "mujoco:<Task>" for Swimmer,
HalfCheetah, Ant, Walker2d, Hopper and Humanoid (Gymnasium's v5 tasks). `make_env(name)` builds the
training env, `make_env(name, evaluation=True)` the evaluation one (Atari: full games, no life-loss
terminal). The bare envs are returned: no Gymnasium checker wrappers on the hot path.
Importing lsrl_lab registers `gymnasium.make("lsrl_lab/GYMIC-v0")`.
"""

from __future__ import annotations

import gymnasium

from ..errors import LsrlError
from ..names import close_matches, name_key

GYMIC_ID = "lsrl_lab/GYMIC-v0"
if GYMIC_ID not in gymnasium.registry:
    gymnasium.register(id=GYMIC_ID, entry_point="lsrl_lab.envs.gymic:GymicEnv")

MUJOCO_TASKS = ("Swimmer", "HalfCheetah", "Ant", "Walker2d", "Hopper", "Humanoid")
MUJOCO_INSTALL = 'pip install "lsrl_lab[mujoco]"'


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
            hint = f" (did you mean {canonical_env(f'{prefix}:{name.strip()}')!r}?)"
            break
        except LsrlError:
            pass
    raise LsrlError(f"unknown env {name!r}{hint}; use 'gymic', 'atari:<Game>' (one of the 56 games in "
                    f"lsrl_lab.envs.atari.GAMES, e.g. 'atari:Pong') or 'mujoco:<Task>' with Task one of "
                    f"{', '.join(MUJOCO_TASKS)}")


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


def make_env(name: str, evaluation: bool = False):
    """A fresh environment for `name` ("gymic", "atari:Pong", "mujoco:Hopper"); see the module docstring."""
    domain, _, task = canonical_env(name).partition(":")
    return FACTORIES[domain](task, evaluation)
