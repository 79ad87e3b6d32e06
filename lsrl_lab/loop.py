"""Algorithm 1, the low-switching-cost loop: the deployed policy acts, the online one learns (Sec. 4).

Agent-agnostic: any `interface.Agent` runs here, under any criterion, which sees the agent only as an
`interface.CriterionView`. Switching cost (Eq. 1) counts the env steps at which the deployed policy
changed: the initial deployment is not counted, and a deployment with no update since the last one
changes nothing, so it is not a switch (docs/protocol.md §1). Taught in notebooks/01_low_switching_cost_rl.
"""

from __future__ import annotations

import random
import time
from dataclasses import asdict, dataclass, field, fields

import numpy as np
import torch

from .criteria.base import NO_SWITCH, Criterion, StepInfo
from .errors import LsrlError
from .interface import Agent, agent_losses
from .replay import FrameStack
from .seeding import eval_seed


@dataclass
class SwitchLog:
    """Every switch (env step, forced?, statistic seen) and the adaptive criteria's trace at every check."""

    steps: list = field(default_factory=list)
    forced: list = field(default_factory=list)
    statistic: list = field(default_factory=list)
    trace_steps: list = field(default_factory=list)
    trace_values: list = field(default_factory=list)

    @property
    def cost(self) -> int:
        """C_switch of Eq. 1."""
        return len(self.steps)


@dataclass
class LoopResult:
    switches: SwitchLog
    eval_curve: np.ndarray       # (N, 2): env step, mean return of the deployed policy
    episode_returns: np.ndarray  # (M, 2): env step at episode end, undiscounted env return
    updates: int
    wall_time: float


def evaluate(agent: Agent, env, episodes: int, seed: int, max_steps: int = 0) -> float:
    """Mean return of the deployed policy (greedy / deterministic) over `episodes` episodes (protocol §5).

    `env` is the evaluation env: on Atari it plays full games (no life-loss terminal). `max_steps` > 0
    cuts each episode after that many env steps (`RunSettings.eval_max_steps`, set by the Atari smoke
    preset only); its return is then that of the part played.
    """
    stacker = FrameStack(agent.stack, env.observation_space.shape, agent.frame_dtype)
    total = 0.0
    for i in range(episodes):
        frame, _ = env.reset(seed=seed + i)
        obs, done, steps = stacker.reset(frame), False, 0
        while not done:
            frame, reward, terminated, truncated, _ = env.step(agent.act(obs, deterministic=True))
            total, steps = total + float(reward), steps + 1
            done = terminated or truncated or steps == max_steps
            obs = stacker.push(frame)
    return total / episodes


@dataclass
class LoopState:
    """Where Alg. 1 stands after env step k: all a checkpoint needs besides the agent, criterion and env."""

    k: int
    """Env steps taken."""
    h: int
    """Episode timestep of the next action."""
    obs: np.ndarray
    """The stacked observation the next action is taken from."""
    episode_return: float = 0.0
    """Env return of the game in progress."""
    updates_at_deploy: int = 0
    """agent.updates at the last deployment (Eq. 1: a copy with no update since is no switch)."""
    log: SwitchLog = field(default_factory=SwitchLog)
    curve: list = field(default_factory=list)
    """(env step, mean evaluation return) pairs."""
    returns: list = field(default_factory=list)
    """(env step, return) of each finished training game."""
    wall_time: float = 0.0
    """Seconds spent in the loop so far, across resumes."""


def env_state(env) -> dict:
    """The whole state of a training env, so that a resumed run continues it bit for bit: every env a
    domain's make_env returns says it itself (`get_state`; lsrl_lab.domains)."""
    get_state = getattr(env, "get_state", None)
    if get_state is None:
        raise LsrlError(f"cannot checkpoint an env of type {type(env).__name__} (it has no get_state/set_state; "
                        f"see lsrl_lab.domains): set checkpoint_every=0")
    return get_state()


def snapshot(state: LoopState, agent, criterion: Criterion, env, rng: np.random.Generator) -> dict:
    """The whole run state for a checkpoint: the loop's, the agent's, the criterion's, the env's and
    every random generator the run draws from (docs/checkpoints.md)."""
    loop = {f.name: getattr(state, f.name) for f in fields(state) if f.name != "log"}
    return {"loop": loop, "log": asdict(state.log), "agent": agent.state_dict(),
            "criterion": criterion.state_dict(), "env": env_state(env), "rng": rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(), "python_rng": random.getstate()}


def restore(saved: dict, agent, criterion: Criterion, env, rng: np.random.Generator) -> LoopState:
    """The inverse of `snapshot`, after the agent, criterion (bound) and env were built afresh."""
    agent.load_state_dict(saved["agent"])
    criterion.load_state_dict(saved["criterion"])
    env.set_state(saved["env"])
    rng.bit_generator.state = saved["rng"]
    torch.set_rng_state(saved["torch_rng"])
    random.setstate(saved["python_rng"])
    loop = dict(saved["loop"])
    return LoopState(**{**loop, "curve": [tuple(p) for p in loop["curve"]],
                        "returns": [tuple(p) for p in loop["returns"]]}, log=SwitchLog(**saved["log"]))


def _metrics_row(metrics, s: LoopState, agent: Agent, wall: float, evaluated: bool) -> None:
    """One row of the run's live metrics (live.MetricsLog) after env step s.k."""
    metrics.row(s.k, {"wall_s": wall, "sps": s.k / wall if wall > 0 else 0.0, "switches": s.log.cost,
                      "updates": agent.updates, "charts/episodic_return": s.returns[-1][1] if s.returns else None,
                      "eval/episodic_return": s.curve[-1][1] if evaluated else None, **agent_losses(agent)})


def run(agent: Agent, criterion: Criterion, env, eval_env, *, total_steps: int, eval_every: int,
        eval_episodes: int, eval_max_steps: int = 0, seed: int = 0, progress=None, checkpoints=None,
        metrics=None, metrics_every: int = 1_000) -> LoopResult:
    """Alg. 1 for k = 1 .. total_steps; `progress` is a tqdm-like bar or None.

    The agent acts with `act(obs)` (SAC samples from the deployed actor; Rainbow is greedy) and is
    evaluated with `act(obs, deterministic=True)`. Training-episode returns are logged per game: an env
    that ends an agent episode without ending the game (Atari's life loss) says so with
    info["game_over"] = False. `checkpoints` (a `checkpoint.Checkpoints`) saves the run state on its
    schedule and, when it holds one, the run continues from its newest checkpoint. `metrics` (a
    `live.MetricsLog`) gets a row every `metrics_every` env steps and at every evaluation.
    """
    rng = np.random.default_rng([seed, 1])
    criterion.bind(agent, rng)
    stacker = FrameStack(agent.stack, env.observation_space.shape, agent.frame_dtype)
    resumed = checkpoints.latest() if checkpoints is not None else None
    if resumed is None:
        frame, _ = env.reset(seed=seed)
        s = LoopState(k=0, h=0, obs=stacker.reset(frame))
        s.curve.append((0, evaluate(agent, eval_env, eval_episodes, eval_seed(seed, 0, 0), eval_max_steps)))
    else:
        s = restore(resumed[1], agent, criterion, env, rng)
        stacker.obs[:] = s.obs
    start = time.perf_counter() - s.wall_time
    if metrics is not None:
        metrics.start(s.k)
        if s.k == 0:
            _metrics_row(metrics, s, agent, 0.0, evaluated=True)
    deploy_after = getattr(agent, "deploy_after", 0)  # SAC's update_starts option; 0 for every default
    for k in range(s.k + 1, total_steps + 1):
        action = agent.act(s.obs)                                      # a_k ~ pi_dep(x_k)
        frame, reward, terminated, truncated, info = env.step(action)
        s.episode_return += float(reward)
        ended = terminated or truncated
        agent.observe(s.obs, action, reward, frame, s.h, terminated, truncated)   # store in D
        agent.update(k)                                                # update theta_onl
        decision = criterion.decide(StepInfo(k, s.h, ended, s.obs, action, agent.updates - s.updates_at_deploy))
        if k <= deploy_after:  # an agent that learns during its random warm-up deploys nothing in it
            decision = NO_SWITCH
        if decision.statistic is not None:
            s.log.trace_steps.append(k)
            s.log.trace_values.append(decision.statistic)
        if decision.switch and agent.updates > s.updates_at_deploy:   # a copy that changes nothing is no switch
            agent.deploy()                                             # theta_dep <- theta_onl
            s.updates_at_deploy = agent.updates
            s.log.steps.append(k)
            s.log.forced.append(decision.forced)
            s.log.statistic.append(decision.statistic)
            criterion.on_switch(k)
        if ended:
            if info.get("game_over", True):  # an Atari life loss ends the agent's episode, not the game
                s.returns.append((k, s.episode_return))
                s.episode_return = 0.0
            frame, _ = env.reset()
            s.obs, s.h = stacker.reset(frame), 0
        else:
            s.obs, s.h = stacker.push(frame), s.h + 1
        evaluated = k % eval_every == 0 or k == total_steps
        if evaluated:
            s.curve.append((k, evaluate(agent, eval_env, eval_episodes, eval_seed(seed, k, 0), eval_max_steps)))
        s.k = k
        if metrics is not None and (evaluated or k % metrics_every == 0):
            _metrics_row(metrics, s, agent, time.perf_counter() - start, evaluated)
        if checkpoints is not None and checkpoints.due(k, total_steps):
            s.wall_time = time.perf_counter() - start
            checkpoints.save(k, snapshot(s, agent, criterion, env, rng))
        if progress is not None and (k % 500 == 0 or k == total_steps):
            progress.set_postfix(SPS=f"{k / (time.perf_counter() - start):.0f}", switches=s.log.cost, refresh=False)
            progress.update(k - progress.n)  # redraws with the postfix just set
    s.wall_time = time.perf_counter() - start
    return LoopResult(s.log, np.array(s.curve, dtype=np.float64).reshape(-1, 2),
                      np.array(s.returns, dtype=np.float64).reshape(-1, 2), agent.updates, s.wall_time)
