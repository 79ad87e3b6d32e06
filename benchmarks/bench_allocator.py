"""What keeping freed host memory for reuse buys (`lsrl_lab.devices.keep_host_memory`, on in every loop):
one update and the policy and feature checks on 512 states, per domain, with glibc's default allocator
and with the library's thresholds, in alternating child processes (the setting is per process).

    python benchmarks/bench_allocator.py [--repeats 3] [--domains gymic,mujoco,atari]

Each child builds the same agent with a filled replay and times the update and both checks; the
parent alternates default / kept (LSRL_KEEP_HOST_MEMORY=0 / 1) for `--repeats` rounds and prints the
medians and their ratio. The arithmetic is the same either way (tests/test_pinned_runs.py).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ENVS = {"gymic": "gymic", "mujoco": "mujoco:HalfCheetah", "atari": "atari:Pong"}


def child(env: str) -> dict:
    import numpy as np
    import torch
    from common import filled_agent, update_seconds

    import lsrl_lab
    from lsrl_lab.criteria.feature import feature_similarity
    from lsrl_lab.criteria.policy import policy_difference
    torch.set_num_threads(1)
    cfg = lsrl_lab.make_config(env, "none", preset="paper", total_steps=10_000, learning_starts=1_000,
                               eval_every=10_000, eval_episodes=1, replay_capacity=20_000)
    agent, _ = filled_agent(cfg, 3_000)
    n = 10 if env.startswith("atari") else 100
    update_seconds(agent, 2)
    states = agent.recent_states(512, 10_000, np.random.default_rng(0))

    def timed(fn, k):
        fn()
        t = time.perf_counter()
        for _ in range(k):
            fn()
        return (time.perf_counter() - t) / k

    k = 3 if env.startswith("atari") else 20
    return {"update": update_seconds(agent, n), "policy check": timed(lambda: policy_difference(agent, states), k),
            "feature check": timed(lambda: feature_similarity(agent, states), k)}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--domains", default="gymic,mujoco,atari")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(child(args.child)))
        return
    from common import machine_line
    print(machine_line(args.repeats) + " (alternating child processes)")
    summary = []
    for domain in args.domains.split(","):
        env = ENVS[domain]
        runs = {"0": [], "1": []}
        for _ in range(args.repeats):
            for keep in ("0", "1"):
                out = subprocess.run([sys.executable, __file__, "--child", env], capture_output=True, text=True,
                                     env={**os.environ, "LSRL_KEEP_HOST_MEMORY": keep}, check=True)
                runs[keep].append(json.loads(out.stdout.strip().splitlines()[-1]))
        for part in runs["0"][0]:
            default = statistics.median(r[part] for r in runs["0"])
            kept = statistics.median(r[part] for r in runs["1"])
            print(f"{env:<20} {part:<14} default allocator {default * 1e3:8.2f} ms, memory kept "
                  f"{kept * 1e3:8.2f} ms -> {default / kept:.2f}x")
            summary.append(f"{domain} {part} {default / kept:.2f}x")
    print("speed-up from keeping host memory: " + "; ".join(summary))


if __name__ == "__main__":
    main()
