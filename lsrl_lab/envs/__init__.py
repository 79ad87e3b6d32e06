"""Environments of the benchmark and `make_env` (paper Sec. 5.1; SPEC §4).

Importing lsrl_lab registers `gymnasium.make("lsrl_lab/GYMIC-v0")`. `make_env(name)` is the factory the
experiments use; it returns the bare env (no Gymnasium checker wrappers on the hot path).
"""

from __future__ import annotations

import gymnasium

from ..errors import LsrlError

GYMIC_ID = "lsrl_lab/GYMIC-v0"
if GYMIC_ID not in gymnasium.registry:
    gymnasium.register(id=GYMIC_ID, entry_point="lsrl_lab.envs.gymic:GymicEnv")

ENVS = ("gymic",)  # the Atari and MuJoCo domains come with their own issues


def domain_of(name: str) -> str:
    """The domain ("gymic") an env name belongs to; presets are per domain."""
    if not isinstance(name, str) or name.lower() not in ENVS:
        raise LsrlError(f"unknown env {name!r}; choose one of: {', '.join(ENVS)}")
    return name.lower()


def _gymic():
    from .gymic import GymicEnv
    return GymicEnv()


FACTORIES = {"gymic": _gymic}


def make_env(name: str):
    """A fresh environment instance for `name` (e.g. "gymic")."""
    return FACTORIES[domain_of(name)]()
