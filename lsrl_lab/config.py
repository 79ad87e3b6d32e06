"""Frozen run configurations from each domain's presets (paper App. B; docs/protocol.md §3-5).

    cfg = make_config(env="gymic", criterion="feature", preset="paper", seed=0, sigma_f=0.98)
    cfg = make_config(env="atari:Pong", criterion="policy", preset="smoke")
    cfg = make_config(env="mujoco:Hopper", criterion="info", statistic="det")

A config has three layers: the run (`RunSettings`: budget and evaluation), the agent (`RainbowConfig` for
GYMIC and Atari, `SACConfig` for MuJoCo: the domain names its agent) and the criterion's
parameters. A preset gives each layer typed values; values are filled in this order: the dataclasses'
defaults, the criterion's own per-domain defaults (`Criterion.defaults`), the preset, the task's values
from the paper's tables (`Domain.task_overrides`), then the caller's overrides. An override names a field of
any layer by its flat name (n, sigma_p, sigma_f, batch_size, recent, check, check_every, force_interval,
hash_dim, eta, lam, bucket, statistic; the budget total_steps, the warm-up learning_starts); an unknown
name is an error that lists the valid ones. How a run is executed (progress bar, threads) is not part
of a config: they are an `Execution` (execution.py), given to `train` and `compare`.
Taught in notebooks/02_gymic, 03_atari and 04_mujoco.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

from . import agents, criteria, domains
from .errors import LsrlError, check_types, is_count, require
from .seeding import MAX_EVAL_EPISODES, MAX_STEPS

MAX_SEED = 2**32 - 1  # numpy and torch seeds are unsigned 32-bit here


@dataclass(frozen=True)
class RunSettings:
    """The run layer: how long to train and how to evaluate the deployed policy (protocol §5)."""

    total_steps: int = 100_000
    """K, the training budget, in env steps (Atari: agent steps of 4 frames)."""
    eval_every: int = 10_000
    """Env steps between evaluations of the deployed policy."""
    eval_episodes: int = 100
    """Episodes per evaluation (Atari: full games)."""
    eval_max_steps: int = 0
    """Cap on each evaluation episode, in env steps (0: none but the env's own limit, Atari's 108K frames).
    Only Atari's smoke preset sets one: an untrained agent's game of Pong lasts about 760 agent steps, most
    of a smoke run's time, and a smoke run shows mechanics, not returns (a cut game scores what was played)."""
    checkpoint_every: int = field(default=0, compare=False)
    """Env steps between checkpoints of the whole run state (0: none); see docs/checkpoints.md. How a run
    is saved, not what it is: configs that differ only here are equal, share a run folder name, and a
    run resumes under another cadence (`Config.identity`)."""

    def __post_init__(self):
        for name in ("total_steps", "eval_every", "eval_episodes"):
            value = getattr(self, name)
            require(is_count(value), f"{name} must be a positive integer, got {value!r}")
        require(self.total_steps < MAX_STEPS and self.eval_episodes < MAX_EVAL_EPISODES,
                f"total_steps must be below {MAX_STEPS:,} and eval_episodes below {MAX_EVAL_EPISODES} "
                f"(so that every evaluation episode has a seed of its own)")
        require(is_count(self.eval_max_steps, 0),
                f"eval_max_steps must be an integer >= 0 env steps, got {self.eval_max_steps!r} (0: no cap)")
        require(is_count(self.checkpoint_every, 0),
                f"checkpoint_every must be an integer >= 0 env steps, got {self.checkpoint_every!r} (0 turns them off)")


@dataclass(frozen=True)
class Preset:
    """One budget of one domain, layer by layer."""

    run: RunSettings
    """Budget and evaluation."""
    agent: Any
    """The agent's hyper-parameters (its `AgentSpec.config`: RainbowConfig, SACConfig)."""
    criteria: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Criterion parameters by criterion name, on top of each criterion's per-domain defaults."""


def small_batches(n: int = 100, batch_size: int = 64, recent: int = 1_000, force_interval: int = 300):
    """Smoke presets: FIX_n and B-drawing criteria sized so that every criterion switches within seconds."""
    batch = {"batch_size": batch_size, "recent": recent, "force_interval": force_interval}
    return {"fix": {"n": n}, "policy": batch, "feature": batch}


def presets(domain: str) -> Mapping[str, Preset]:
    """{preset name: Preset} of a domain; each domain's module defines its own (envs/gymic.py, ...)."""
    return domains.get(domain).presets()


RUN_FIELDS = tuple(f.name for f in dataclasses.fields(RunSettings))


@dataclass(frozen=True)
class Config:
    """Everything one run is: `make_config` builds it, `train` runs it."""

    env: str
    """Environment name: "gymic", "atari:Pong", "mujoco:Hopper"."""
    criterion: str
    """Switching criterion: one of criteria.available()."""
    seed: int = 0
    """Seeds the networks, replay, hashes, criterion batches and envs (one seed, one place)."""
    preset: str = "paper"
    """Which preset the values came from (paper, quick or smoke)."""
    run: RunSettings = field(default_factory=RunSettings)
    """Budget and evaluation."""
    algo: str = "rainbow"
    """Agent, by its name in `lsrl_lab.agents` (the domain's): "rainbow" for discrete actions (GYMIC, Atari),
    "sac" for continuous ones (MuJoCo)."""
    agent: Any = field(default_factory=lambda: agents.get("rainbow").config())
    """The agent's hyper-parameters."""
    criterion_params: dict = field(default_factory=dict)
    """Parameters of the criterion by name (values that differ from its field defaults)."""

    def __post_init__(self):
        require(is_count(self.seed, 0) and self.seed <= MAX_SEED,
                f"seed must be an integer from 0 to {MAX_SEED}, got {self.seed!r} (e.g. --seed 0)")
        require(self.agent.learning_starts < self.run.total_steps,
                f"learning_starts ({self.agent.learning_starts}) must be below total_steps ({self.run.total_steps}) "
                f"env steps (else the run never learns; lower learning_starts or raise total_steps)")
        criteria.get(self.criterion).check_action_kind(self.criterion_params, agents.get(self.algo).action_kind)
        criteria.make(self.criterion, **self.criterion_params)  # validates names, types and ranges

    @property
    def total_steps(self) -> int:
        """K, the training budget in env steps."""
        return self.run.total_steps

    @property
    def eval_every(self) -> int:
        return self.run.eval_every

    @property
    def eval_episodes(self) -> int:
        return self.run.eval_episodes

    def make_criterion(self):
        return criteria.make(self.criterion, **self.criterion_params)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["criterion_params"] = dict(self.criterion_params)
        return d

    def identity(self) -> dict:
        """`to_dict` without what does not change the run (the checkpoint cadence): what run folder names,
        finished-run lookups and checkpoint matching compare."""
        d = self.to_dict()
        d["run"].pop("checkpoint_every")
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Config":
        d = dict(d)
        d["run"] = RunSettings(**d["run"])
        d["agent"] = agents.get(d.get("algo", "rainbow")).config(**d["agent"])
        return cls(**d)


def _unknown(name: str, criterion: str, agent_fields, crit_fields) -> LsrlError:
    owners = [c for c in criteria.available() if name in criteria.parameters(c)]
    hint = (f"; {name!r} is a parameter of criterion {', '.join(map(repr, owners))}, not {criterion!r}"
            if owners else "")
    return LsrlError(f"unknown config field {name!r}{hint} (valid fields: run: {', '.join(RUN_FIELDS)}; "
                     f"agent: {', '.join(sorted(agent_fields))}; criterion {criterion!r}: "
                     f"{', '.join(sorted(crit_fields)) or 'none'})")


def make_config(env: str = "gymic", criterion: str = "feature", preset: str = "paper", seed: int = 0,
                **overrides) -> Config:
    """A frozen Config from a domain preset plus overrides by field name (see module docstring)."""
    env = domains.canonical_env(env)
    domain = domains.of(env)
    cls = criteria.get(criterion)
    if preset not in (offered := domain.presets()):
        raise LsrlError(f"unknown preset {preset!r} for env {env!r} (choose one of {', '.join(offered)})")
    chosen = offered[preset]
    agent_fields = {f.name for f in dataclasses.fields(chosen.agent)}
    crit_fields = set(criteria.parameters(criterion))
    run, agent = {}, dict(domain.task_overrides.get(env.partition(":")[2], {}))
    crit = {**cls.defaults.get(domain.name, {}), **chosen.criteria.get(criterion, {})}
    for name, value in overrides.items():
        layer = run if name in RUN_FIELDS else agent if name in agent_fields else crit if name in crit_fields else None
        if layer is None:
            raise _unknown(name, criterion, agent_fields, crit_fields)
        layer[name] = value
    check_types(RunSettings, run)
    check_types(type(chosen.agent), agent)
    return Config(env=env, criterion=criterion, seed=seed, preset=preset, algo=domain.agent,
                  run=dataclasses.replace(chosen.run, **run), agent=dataclasses.replace(chosen.agent, **agent),
                  criterion_params=crit)
