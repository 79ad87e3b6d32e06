"""Throughput of the GYMIC vertical slice: raw env steps/s, Rainbow training SPS vs its compute bound,
and each criterion's SPS relative to `none` at the paper's check schedule.

    python benchmarks/bench_gymic.py [--repeats 3] [--steps 12000]

Every figure is the median of `--repeats` runs in this one process (torch with one thread, as `train`
uses). Targets: env >= 20,000 steps/s; the loop reaches >= 90% of its compute bound
(env time + acting time + a quarter of the update time, each measured alone); every criterion within 5%
of `none`'s SPS.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import time

import numpy as np
import torch

import lsrl_lab
from lsrl_lab.envs.gymic import GymicEnv
from lsrl_lab.experiment import build_agent
from lsrl_lab.loop import FrameStack, run


def median_of(repeats, fn):
    return statistics.median(fn() for _ in range(repeats))


def env_seconds_per_step(n=50_000) -> float:
    env = GymicEnv()
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 25, size=n)
    env.reset(seed=0)
    t = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - t) / n


def filled_agent(config, steps: int):
    """An agent whose replay holds `steps` random GYMIC transitions."""
    env = GymicEnv()
    agent = build_agent(config, env)
    stacker = FrameStack(agent.stack, env.observation_space.shape)
    rng = np.random.default_rng(1)
    obs, h = stacker.reset(env.reset(seed=1)[0]), 0
    for _ in range(steps):
        a = int(rng.integers(25))
        frame, r, term, trunc, _ = env.step(a)
        agent.observe(obs, a, r, frame, h, term, trunc)
        if term or trunc:
            obs, h = stacker.reset(env.reset()[0]), 0
        else:
            obs, h = stacker.push(frame), h + 1
    return agent, obs


def act_seconds(agent, obs, n=5_000) -> float:
    t = time.perf_counter()
    for _ in range(n):
        agent.act(obs)
    return (time.perf_counter() - t) / n


def update_seconds(agent, n=500) -> float:
    c = agent.config
    t = time.perf_counter()
    for _ in range(n):
        agent.learn(agent.replay.sample(c.minibatch_size, 0.5))
    return (time.perf_counter() - t) / n


def loop_run(config):
    """One training loop; returns (env steps/s, updates)."""
    env, eval_env = GymicEnv(), GymicEnv()
    agent = build_agent(config, env)
    out = run(agent, config.make_criterion(), env, eval_env, total_steps=config.total_steps,
              eval_every=config.eval_every, eval_episodes=config.eval_episodes, seed=config.seed)
    return config.total_steps / out.wall_time, out.updates


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--steps", type=int, default=12_000, help="env steps per training loop")
    p.add_argument("--learning-starts", type=int, default=2_000)
    args = p.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"torch {torch.__version__}, python {platform.python_version()}; median of {args.repeats}")

    env_s = median_of(args.repeats, env_seconds_per_step)
    print(f"GYMIC raw env: {1 / env_s:,.0f} steps/s (target >= 20,000)")

    base = lsrl_lab.make_config("gymic", "none", preset="paper", total_steps=args.steps,
                                learning_starts=args.learning_starts, eval_every=args.steps,
                                eval_episodes=1, replay_capacity=100_000, progress=False)
    for fused in (False, True):
        cfg = dataclasses.replace(base, agent=dataclasses.replace(base.agent, fused_adam=fused))
        agent, _ = filled_agent(cfg, 5_000)
        u = median_of(args.repeats, lambda: update_seconds(agent))
        print(f"Rainbow update ({'fused' if fused else 'default'} Adam, batch 32, incl. sampling): {u * 1e3:.2f} ms")
    agent, obs = filled_agent(base, 5_000)
    act_s = median_of(args.repeats, lambda: act_seconds(agent, obs))
    upd_s = median_of(args.repeats, lambda: update_seconds(agent))
    print(f"acting (deployed net, batch 1): {act_s * 1e6:.0f} us/step")

    runs = [loop_run(base) for _ in range(args.repeats)]
    sps = statistics.median(r[0] for r in runs)
    updates = runs[0][1]
    bound_s = args.steps * (env_s + act_s) + updates * upd_s
    bound = args.steps / bound_s
    print(f"Rainbow on GYMIC under none: {sps:,.0f} SPS; compute bound {bound:,.0f} SPS "
          f"({updates} updates in {args.steps} env steps) -> {sps / bound:.1%} of bound (target >= 90%)")

    for name in ("fix", "policy", "feature", "visitation", "info"):
        cfg = lsrl_lab.make_config("gymic", name, preset="paper", total_steps=args.steps,
                                   learning_starts=args.learning_starts, eval_every=args.steps,
                                   eval_episodes=1, replay_capacity=100_000, progress=False)
        c_sps = statistics.median(loop_run(cfg)[0] for _ in range(args.repeats))
        print(f"  {name:<10} {c_sps:,.0f} SPS = {c_sps / sps:.1%} of none (target >= 95%)")


if __name__ == "__main__":
    main()
