"""Frozen run configurations and the paper / quick / smoke presets per domain (paper App. B; SPEC §3–5).

    cfg = make_config(env="gymic", criterion="feature", preset="paper", seed=0, sigma_f=0.98)
    cfg = make_config(env="atari:Pong", criterion="policy", preset="smoke")
    cfg = make_config(env="mujoco:Hopper", criterion="info", statistic="det")

The agent follows from the domain's action space: deterministic Rainbow for GYMIC and Atari, SAC for
MuJoCo.

An override reaches a run field, an agent field or a criterion parameter by its name (SPEC symbols:
n, sigma_p, sigma_f, batch_size, recent, check, check_every, force_interval, hash_dim, eta, lam,
bucket, statistic; the budget is total_steps, the warm-up learning_starts); an unknown name is an error.
Taught in notebooks/02_gymic, 03_atari and 04_mujoco.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from . import criteria
from .agents.rainbow import RainbowConfig
from .agents.sac import SACConfig
from .envs import canonical_env, domain_of
from .errors import LsrlError

AGENT_CONFIGS = {"rainbow": RainbowConfig, "sac": SACConfig}
DOMAIN_AGENT = {"gymic": "rainbow", "atari": "rainbow", "mujoco": "sac"}  # discrete vs continuous actions

PRESETS: dict[str, dict[str, dict]] = {
    "gymic": {
        # GYMIC paper budget (the paper gives none): the smallest at which None's evaluation curve
        # has clearly plateaued on this simulator. Measured: None, 2 seeds x 400K env steps, eval
        # every 10K over 100 episodes: the seed-mean return rises from 12.75 at step 0 to 14.25 at
        # 40K, then stays in [13.65, 15.0] (mean 14.6) at every eval from 60K to 400K. 100K env steps
        # puts the whole last-10% window (the R of RSI) on that plateau with a 40K-step margin.
        "paper": dict(total_steps=100_000, eval_every=10_000, eval_episodes=100,
                      learning_starts=20_000, target_update=1_000),
        # The main job's budget: all six criteria finish in minutes on a 2-core laptop.
        "quick": dict(total_steps=40_000, eval_every=5_000, eval_episodes=50,
                      learning_starts=5_000, target_update=1_000, replay_capacity=100_000),
        # Seconds per run, for tests and notebooks under CI: a short warm-up, FIX_100 and small
        # batches so that the criteria switch within 2K env steps.
        "smoke": dict(total_steps=2_000, eval_every=1_000, eval_episodes=5, learning_starts=400,
                      target_update=200, replay_capacity=5_000, n=100, batch_size=64, recent=1_000,
                      force_interval=300),
    },
    "atari": {
        # SPEC §3-5: 3M agent steps (12M frames), Nature CNN + 512-unit dueling streams, target copy
        # every 8K steps, 1M replay; the deployed policy plays 10 full games every 100K steps.
        "paper": dict(total_steps=3_000_000, eval_every=100_000, eval_episodes=10, learning_starts=20_000,
                      target_update=8_000, encoder="nature_cnn", stream_hidden=512),
        # A first look on a laptop: the start of the learning curve.
        "quick": dict(total_steps=100_000, eval_every=25_000, eval_episodes=3, learning_starts=10_000,
                      target_update=2_000, replay_capacity=100_000, encoder="nature_cnn", stream_hidden=512),
        # Seconds per run (CI, the lesson): about 150 updates, one full game at the start and the end.
        "smoke": dict(total_steps=800, eval_every=800, eval_episodes=1, learning_starts=200,
                      target_update=200, replay_capacity=2_000, encoder="nature_cnn", stream_hidden=512,
                      n=100, batch_size=32, recent=500, force_interval=300),
    },
    "mujoco": {
        # SPEC §3-5 and the paper's SAC table: 1.5M env steps, the deterministic deployed policy
        # evaluated every 10K steps over 10 episodes; SACConfig's defaults are the table's values.
        "paper": dict(total_steps=1_500_000, eval_every=10_000, eval_episodes=10),
        "quick": dict(total_steps=100_000, eval_every=10_000, eval_episodes=5, learning_starts=5_000,
                      replay_capacity=100_000),
        # Seconds per run: a 500-step warm-up, then 30 rounds of 50 updates.
        "smoke": dict(total_steps=2_000, eval_every=1_000, eval_episodes=2, learning_starts=500,
                      replay_capacity=5_000, n=100, batch_size=64, recent=1_000, force_interval=300),
    },
}

# Per-task values of the paper's tables, applied on top of every preset of the task's domain.
TASK_OVERRIDES = {"mujoco:Humanoid": {"alpha": 0.05}, "mujoco:Swimmer": {"lr": 3e-4}}

CRITERION_DEFAULTS = {
    "gymic": {"feature": {"sigma_f": 0.97}, "policy": {"sigma_p": 0.5}},
    "atari": {"feature": {"sigma_f": 0.98}, "policy": {"sigma_p": 0.5}},
    "mujoco": {"feature": {"sigma_f": 0.90}, "policy": {"sigma_p": 1.5}},  # sigma_p: a KL in nats
}


@dataclass(frozen=True)
class Config:
    """Everything one run needs; `make_config` builds it, `train` runs it."""

    env: str
    """Environment name: "gymic", "atari:Pong", "mujoco:Hopper"."""
    criterion: str
    """Switching criterion: none, fix, policy, feature, visitation or info."""
    seed: int = 0
    """Seeds the networks, replay, hashes, criterion batches and envs (one seed, one place)."""
    preset: str = "paper"
    """Which preset the values came from (paper, quick or smoke)."""
    total_steps: int = 100_000
    """K, the training budget in env steps."""
    eval_every: int = 10_000
    """Env steps between evaluations of the deployed policy."""
    eval_episodes: int = 100
    """Episodes per evaluation."""
    torch_threads: int = 1
    """Torch intra-op threads (1 is fastest for these small networks; leaves a core per run)."""
    progress: bool = True
    """Show a progress bar."""
    algo: str = "rainbow"
    """Agent: "rainbow" for discrete actions (GYMIC, Atari), "sac" for continuous ones (MuJoCo)."""
    agent: RainbowConfig | SACConfig = field(default_factory=RainbowConfig)
    """The agent's hyper-parameters."""
    criterion_params: dict = field(default_factory=dict)
    """Parameters of the criterion by their SPEC names (defaults filled in)."""

    def __post_init__(self):
        for name in ("total_steps", "eval_every", "eval_episodes", "torch_threads"):
            if int(getattr(self, name)) < 1:
                raise LsrlError(f"{name} must be a positive integer, got {getattr(self, name)}")
        criteria.make(self.criterion, **self.criterion_params)  # validates names and ranges

    def make_criterion(self):
        return criteria.make(self.criterion, **self.criterion_params)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["criterion_params"] = dict(self.criterion_params)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Config":
        d = dict(d)
        d["agent"] = AGENT_CONFIGS[d.get("algo", "rainbow")](**d["agent"])
        return cls(**d)


RUN_FIELDS = tuple(f.name for f in dataclasses.fields(Config)
                   if f.name not in ("env", "criterion", "seed", "preset", "algo", "agent", "criterion_params"))


def _criterion_owner(name: str) -> list[str]:
    return [c for c in criteria.available() if name in criteria.parameters(c)]


def make_config(env: str = "gymic", criterion: str = "feature", preset: str = "paper", seed: int = 0,
                **overrides) -> Config:
    """A frozen Config from a domain preset plus overrides by field name (see module docstring)."""
    env = canonical_env(env)
    domain = domain_of(env)
    criteria.get(criterion)
    presets = PRESETS[domain]
    if preset not in presets:
        raise LsrlError(f"unknown preset {preset!r} for env {env!r}; choose one of {', '.join(presets)}")
    algo = DOMAIN_AGENT[domain]
    agent_cls = AGENT_CONFIGS[algo]
    agent_fields = {f.name for f in dataclasses.fields(agent_cls)}
    crit_fields = set(criteria.parameters(criterion))
    run, agent, crit = {}, {}, dict(CRITERION_DEFAULTS.get(domain, {}).get(criterion, {}))

    def place(name, value, strict):
        if name in RUN_FIELDS:
            run[name] = value
        elif name in agent_fields:
            agent[name] = value
        elif name in crit_fields:
            crit[name] = value
        elif strict:
            owners = _criterion_owner(name)
            hint = (f"; {name!r} is a parameter of criterion {', '.join(map(repr, owners))}, not {criterion!r}"
                    if owners else "")
            raise LsrlError(
                f"unknown config field {name!r}{hint}. Valid fields: run: {', '.join(RUN_FIELDS)}; "
                f"agent: {', '.join(sorted(agent_fields))}; criterion {criterion!r}: "
                f"{', '.join(sorted(crit_fields)) or 'none'}")

    for name, value in {**presets[preset], **TASK_OVERRIDES.get(env, {})}.items():
        place(name, value, strict=False)  # a preset may tune parameters other criteria do not have
    for name, value in overrides.items():
        place(name, value, strict=True)
    try:
        agent_config = agent_cls(**agent)
    except TypeError as e:
        raise LsrlError(f"bad agent setting: {e}") from None
    return Config(env=env, criterion=criterion, seed=int(seed), preset=preset, algo=algo,
                  agent=agent_config, criterion_params=crit, **run)
