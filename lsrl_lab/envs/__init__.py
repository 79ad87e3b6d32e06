"""Environments of the benchmark and `make_env` (paper Sec. 5; protocol §4).

Names: "gymic" (the synthetic sepsis simulator), "atari:<Game>" for the 56 ALE games in ALE's
CamelCase spelling ("atari:Pong", "atari:MontezumaRevenge"), and "mujoco:<Task>" for Swimmer,
HalfCheetah, Ant, Walker2d, Hopper and Humanoid (Gymnasium's v5 tasks). `make_env(name)` builds the
training env, `make_env(name, evaluation=True)` the evaluation one (Atari: full games, no life-loss
terminal). The bare envs are returned: no Gymnasium checker wrappers on the hot path. Each domain is
described by its own module (gymic.py, atari.py, mujoco.py) in `lsrl_lab.domains`' registry, which
`canonical_env`, `domain_of` and `make_env` read.
Importing lsrl_lab.envs (as making any config or env does) registers `gymnasium.make("lsrl_lab/GYMIC-v0")`.
"""

from __future__ import annotations

import gymnasium

from ..domains import canonical_env, domain_of, make_env
from .mujoco import MUJOCO_TASKS

__all__ = ["GYMIC_ID", "MUJOCO_TASKS", "canonical_env", "domain_of", "make_env"]

GYMIC_ID = "lsrl_lab/GYMIC-v0"
if GYMIC_ID not in gymnasium.registry:
    gymnasium.register(id=GYMIC_ID, entry_point="lsrl_lab.envs.gymic:GymicEnv")
