"""What a checkpoint costs: bytes and seconds to write and read one, and the training loop's slowdown at
the paper presets' default interval (target: under 2 %).

    python benchmarks/bench_checkpoint.py [--capacity 1000000] [--repeats 2] [--sps-steps 2000]

For each domain it builds the paper preset's agent, fills its replay to the size it has at the
checkpoint that matters most (Atari: the full 1M ring, 84x84 uint8 frames; GYMIC: the 100K steps of a
whole run; MuJoCo Humanoid, the largest observation: the full 1M ring), fills the count tables likewise,
and times `Checkpoints.save` of the whole run state (agent, criterion, env, loop) and `Checkpoints.latest`.
The slowdown is save time / (interval / SPS + save time), with the SPS of a short training loop on the
same machine in the same run. Needs about 2 x 7.1 GB of RAM and 7.1 GB of disk at the default capacity.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from common import loop_sps, machine_line

import lsrl_lab
from lsrl_lab.checkpoint import Checkpoints
from lsrl_lab.envs import make_env
from lsrl_lab.loop import LoopState, snapshot
from lsrl_lab.runs import build_agent

DOMAINS = {  # env, replay entries at the checkpoint timed, distinct hashed states in the count tables
    "atari": ("atari:Pong", None, 1_000_000),
    "gymic": ("gymic", 100_000, 100_000),
    "mujoco": ("mujoco:Humanoid", None, 0),
}


def filled(env_name: str, criterion: str, entries: int | None, keys: int, capacity: int):
    """A paper-preset agent whose replay holds `entries` entries (None: the full ring) of random data."""
    cfg = lsrl_lab.make_config(env_name, criterion, preset="paper", replay_capacity=capacity)
    env = make_env(cfg.env)
    env.reset(seed=0)
    agent = build_agent(cfg, env)
    rb, rng = agent.replay, np.random.default_rng(0)
    n = rb.capacity if entries is None else min(entries, rb.capacity)
    for name in ("frames", "actions", "rewards"):
        arr = getattr(rb, name)
        arr[:n] = (rng.integers(0, 256, arr[:n].shape, dtype=np.uint8) if arr.dtype == np.uint8
                   else rng.standard_normal(arr[:n].shape).astype(arr.dtype))
    rb.timestep[:n] = np.arange(n) % 1000
    rb.tree.update(np.arange(n), rng.random(n) + 0.1)
    rb.pos, rb.size = n % rb.capacity, n
    counts = getattr(agent, "bonus_counts", None)
    if counts is not None:
        counts.counts = dict(zip(rng.integers(0, 2**62, keys).tolist(), rng.integers(1, 9, keys).tolist()))
    criterion_obj = cfg.make_criterion()
    criterion_obj.bind(agent, np.random.default_rng(1))
    obs = np.zeros((agent.stack, *env.observation_space.shape), dtype=agent.frame_dtype)
    return cfg, agent, criterion_obj, env, LoopState(k=n, h=0, obs=obs)


def time_checkpoint(parts, repeats: int) -> tuple[float, float, int]:
    """Median seconds to save and to load one checkpoint of these run parts, and its bytes."""
    cfg, agent, criterion, env, state = parts
    folder = Path(tempfile.mkdtemp(prefix="lsrl-bench-ckpt-"))
    try:
        ck = Checkpoints(folder, cfg.run.checkpoint_every, cfg.to_dict())
        saves, loads = [], []
        for i in range(repeats):
            t = time.perf_counter()
            ck.save(state.k + i, snapshot(state, agent, criterion, env, np.random.default_rng(2)))
            saves.append(time.perf_counter() - t)
            t = time.perf_counter()
            ck.latest()
            loads.append(time.perf_counter() - t)
        return statistics.median(saves), statistics.median(loads), ck.last_bytes
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--capacity", type=int, default=1_000_000, help="replay capacity (default: the paper's 1M)")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--sps-steps", type=int, default=2_000, help="env steps of the short loops that measure SPS")
    args = p.parse_args()
    torch.set_num_threads(1)  # as train() runs
    print(machine_line(args.repeats))
    worst = 0.0
    for domain, (env_name, entries, keys) in DOMAINS.items():
        criterion = "visitation" if domain == "atari" else "info"      # the criteria with the largest state
        parts = filled(env_name, criterion, entries, keys, args.capacity)
        cfg = parts[0]
        save_s, load_s, size = time_checkpoint(parts, args.repeats)
        del parts
        short = lsrl_lab.make_config(env_name, "none", preset="paper", total_steps=args.sps_steps,
                                     learning_starts=args.sps_steps // 2, eval_every=args.sps_steps,
                                     eval_episodes=1, replay_capacity=50_000)
        sps, _ = loop_sps(short)
        interval = cfg.run.checkpoint_every
        slowdown = save_s / (interval / sps + save_s)
        worst = max(worst, slowdown)
        replay = min(entries or args.capacity, args.capacity)
        print(f"{env_name}: checkpoint of {size / 1e9:.3f} GB (replay at {replay:,} entries): "
              f"save {save_s:.2f} s, load {load_s:.2f} s; loop {sps:.0f} SPS, every {interval:,} env steps "
              f"-> slowdown {100 * slowdown:.2f} %")
    print(f"worst loop slowdown from checkpoints at the paper presets' intervals: {100 * worst:.2f} % "
          f"(target < 2 %: {'met' if worst < 0.02 else 'NOT met'})")


if __name__ == "__main__":
    main()
