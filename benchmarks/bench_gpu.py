"""The GPU next to the CPU, in one run: Rainbow on Pong and SAC on HalfCheetah under `none` and `feature`.

    python benchmarks/bench_gpu.py [--repeats 2] [--atari-steps 3000] [--mujoco-steps 3000]

For each domain: acting alone at batch 1 and one update alone on each device, then short training runs
(`train`, the paper preset's networks and batches, a shortened warm-up) on the CPU and on the GPU, with
SPS per device and the GPU/CPU ratio; then the determinism check on the GPU (the same seed twice gives
the same switches, evaluation curve and returns) and the cost of deterministic kernels (SPS with
`deterministic=False` against the default). Without a CUDA GPU it measures the CPU and says so. A few
minutes on one GPU machine; the last line carries the figures the README quotes.
"""

from __future__ import annotations

import argparse
import statistics
import sys

import numpy as np
import torch
from common import act_seconds, filled_agent, machine_line, update_seconds

import lsrl_lab


def config(env: str, criterion: str, steps: int, learning_starts: int):
    return lsrl_lab.make_config(env, criterion, preset="paper", total_steps=steps, learning_starts=learning_starts,
                                eval_every=steps, eval_episodes=1, replay_capacity=100_000,
                                **({"target_update": 1_000} if env.startswith("atari") else {}))


def train_sps(cfg, device: str, deterministic: bool = True):
    result = lsrl_lab.train(cfg, progress=False, device=device, deterministic=deterministic)
    return cfg.total_steps / result.wall_time, result


def same(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in ((a.switch_steps, b.switch_steps), (a.eval_curve, b.eval_curve),
                                                  (a.episode_returns, b.episode_returns), (a.trace, b.trace)))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--atari-steps", type=int, default=3_000, help="agent steps per Pong run (1,000 warm-up)")
    p.add_argument("--mujoco-steps", type=int, default=3_000, help="env steps per HalfCheetah run (1,000 warm-up)")
    args = p.parse_args()
    torch.set_num_threads(1)
    print(machine_line(args.repeats))
    cuda = torch.cuda.is_available()
    devices = ["cpu", "cuda"] if cuda else ["cpu"]
    print(f"GPU: {torch.cuda.get_device_name(0)}" if cuda else
          "GPU: none visible to this torch; CPU figures only (the GPU figures are still to be measured)")
    last = []
    for env, steps in (("atari:Pong", args.atari_steps), ("mujoco:HalfCheetah", args.mujoco_steps)):
        for device in devices:
            agent, obs = filled_agent(config(env, "none", steps, 1_000), 2_000, device)
            act_s = statistics.median(act_seconds(agent, obs, 500) for _ in range(args.repeats))
            upd_s = statistics.median(update_seconds(agent, 50) for _ in range(args.repeats))
            print(f"{env} on {device}: acting {act_s * 1e6:.0f} us/step (batch 1), one update {upd_s * 1e3:.2f} ms")
        for criterion in ("none", "feature"):
            cfg = config(env, criterion, steps, 1_000)
            sps = {d: statistics.median(train_sps(cfg, d)[0] for _ in range(args.repeats)) for d in devices}
            ratio = f", GPU/CPU {sps['cuda'] / sps['cpu']:.2f}x" if cuda else ""
            print(f"{env} {criterion:<8} " + ", ".join(f"{d} {v:,.1f} SPS" for d, v in sps.items()) + ratio)
            last.append(f"{env.split(':')[1]}/{criterion} " + "/".join(f"{sps[d]:,.0f}" for d in devices))
        if cuda:
            cfg = config(env, "feature", steps, 1_000)
            (s1, r1), (s2, r2) = train_sps(cfg, "cuda"), train_sps(cfg, "cuda")
            s_free, _ = train_sps(cfg, "cuda", deterministic=False)
            print(f"{env} on cuda, same seed twice: {'identical' if same(r1, r2) else 'DIFFERENT'}; "
                  f"deterministic kernels cost {1 - statistics.median([s1, s2]) / s_free:+.1%} of SPS")
    print("SPS (" + "/".join(devices) + "): " + "; ".join(last))


if __name__ == "__main__":
    sys.exit(main())
