"""Algorithm 1, the low-switching-cost loop: the deployed policy acts, the online one learns (Sec. 4).

Agent-agnostic: any `interface.Agent` runs here, under any criterion, which sees the agent only as an
`interface.CriterionView`. Switching cost (Eq. 1) counts the env steps at which the deployed policy
changed: the initial deployment is not counted, and a deployment with no update since the last one
changes nothing, so it is not a switch (docs/protocol.md §1). Taught in notebooks/01_low_switching_cost_rl.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .criteria.base import Criterion, StepInfo
from .interface import Agent
from .replay import FrameStack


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


def evaluate(agent: Agent, env, episodes: int, seed: int) -> float:
    """Mean return of the deployed policy (greedy / deterministic) over `episodes` episodes (protocol §5).

    `env` is the evaluation env: on Atari it plays full games (no life-loss terminal).
    """
    stacker = FrameStack(agent.stack, env.observation_space.shape, agent.frame_dtype)
    total = 0.0
    for i in range(episodes):
        frame, _ = env.reset(seed=seed + i)
        obs, done = stacker.reset(frame), False
        while not done:
            frame, reward, terminated, truncated, _ = env.step(agent.act(obs, deterministic=True))
            total += float(reward)
            done = terminated or truncated
            obs = stacker.push(frame)
    return total / episodes


def run(agent: Agent, criterion: Criterion, env, eval_env, *, total_steps: int, eval_every: int,
        eval_episodes: int, seed: int = 0, progress=None) -> LoopResult:
    """Alg. 1 for k = 1 .. total_steps; `progress` is a tqdm-like bar or None.

    The agent acts with `act(obs)` (SAC samples from the deployed actor; Rainbow is greedy) and is
    evaluated with `act(obs, deterministic=True)`. Training-episode returns are logged per game: an env
    that ends an agent episode without ending the game (Atari's life loss) says so with
    info["game_over"] = False.
    """
    rng = np.random.default_rng([seed, 1])
    criterion.bind(agent, rng)
    log = SwitchLog()
    stacker = FrameStack(agent.stack, env.observation_space.shape, agent.frame_dtype)
    frame, _ = env.reset(seed=seed)
    obs, h, episode_return = stacker.reset(frame), 0, 0.0
    eval_seed = 1_000_000 * (seed + 1)
    curve = [(0, evaluate(agent, eval_env, eval_episodes, eval_seed))]
    returns = []
    updates_at_deploy = 0
    start = time.perf_counter()
    for k in range(1, total_steps + 1):
        action = agent.act(obs)                                        # a_k ~ pi_dep(x_k)
        frame, reward, terminated, truncated, info = env.step(action)
        episode_return += float(reward)
        ended = terminated or truncated
        agent.observe(obs, action, reward, frame, h, terminated, truncated)   # store in D
        agent.update(k)                                                # update theta_onl
        decision = criterion.decide(StepInfo(k, h, ended, obs, action, agent.updates - updates_at_deploy))
        if decision.statistic is not None:
            log.trace_steps.append(k)
            log.trace_values.append(decision.statistic)
        if decision.switch and agent.updates > updates_at_deploy:     # a copy that changes nothing is no switch
            agent.deploy()                                             # theta_dep <- theta_onl
            updates_at_deploy = agent.updates
            log.steps.append(k)
            log.forced.append(decision.forced)
            log.statistic.append(decision.statistic)
            criterion.on_switch(k)
        if ended:
            if info.get("game_over", True):  # an Atari life loss ends the agent's episode, not the game
                returns.append((k, episode_return))
                episode_return = 0.0
            frame, _ = env.reset()
            obs, h = stacker.reset(frame), 0
        else:
            obs, h = stacker.push(frame), h + 1
        if k % eval_every == 0 or k == total_steps:
            curve.append((k, evaluate(agent, eval_env, eval_episodes, eval_seed + k)))
        if progress is not None and (k % 500 == 0 or k == total_steps):
            elapsed = time.perf_counter() - start
            progress.set_postfix(SPS=f"{k / elapsed:.0f}", switches=log.cost, refresh=False)
            progress.update(k - progress.n)  # redraws with the postfix just set
    return LoopResult(log, np.array(curve, dtype=np.float64).reshape(-1, 2),
                      np.array(returns, dtype=np.float64).reshape(-1, 2), agent.updates,
                      time.perf_counter() - start)
