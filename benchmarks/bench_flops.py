"""The arithmetic of the criteria's checks against the arithmetic of the updates they sit between.

    python benchmarks/bench_flops.py [--domains gymic,atari,mujoco]

Counts floating-point operations with torch's FlopCounterMode (matrix products and convolutions,
forward and backward; no timing, so the figures are the same on any machine) for one update of the
agent and for one policy and one feature check at the paper's settings (protocol §2: both networks on
a batch B of 512 states; Policy every 32 env steps, Feature at episode ends, which on GYMIC come
about every 9 env steps). Per check interval it prints None's update arithmetic, what the check adds,
and the SPS ratio criterion / None that this alone allows where the loop is bound by its arithmetic
(Pong: benchmarks/README.md), ratio = updates / (updates + check). The last column is that ratio with
the deployed side of the check taken from acting (`deployed="acting"`, docs/protocol.md §2) at best,
every row served by the record: the online pass alone. Where the loop is bound by overheads instead
(GYMIC, SAC), a check's share of the time is smaller than its share of the FLOPs.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from common import filled_agent, flops

import lsrl_lab
from lsrl_lab.interface import POLICY_LAYER

ENVS = {"gymic": "gymic", "atari": "atari:Pong", "mujoco": "mujoco:HalfCheetah"}
RESET_EVERY = {"gymic": 9.0}   # env steps between episode ends, where Feature's reset-check runs often


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domains", default="gymic,atari,mujoco")
    args = p.parse_args()
    torch.set_num_threads(1)
    print(f"{'domain':<7} {'check':<8} {'env steps':>9} {'updates':>8} {'update GFLOP':>13} {'check GFLOP':>12} "
          f"{'check / updates':>16} {'arithmetic-bound ratio':>23} {'from acting':>12}")
    for domain in args.domains.split(","):
        for name in ("policy", "feature"):
            cfg = lsrl_lab.make_config(ENVS[domain], name, preset="paper")
            agent, _ = filled_agent(cfg, 2_000)
            crit = lsrl_lab.criteria.make(name, **cfg.criterion_params)   # the preset's parameters
            rng = np.random.default_rng(0)
            states = agent.recent_states(crit.batch_size, crit.recent, rng)
            layer = POLICY_LAYER if name == "policy" else crit.layer
            check = flops(lambda: [agent.outputs(n, states, layer) for n in ("deployed", "online")])
            online_only = flops(lambda: agent.outputs("online", states, layer))
            if domain == "mujoco":   # SAC: gradient_steps updates every update_every env steps
                batch = agent.replay.sample(cfg.agent.minibatch_size)
                per_step = cfg.agent.gradient_steps / cfg.agent.update_every
            else:                    # Rainbow: one update every replay_period env steps
                batch = agent.replay.sample(cfg.agent.minibatch_size, 0.4)
                per_step = 1 / cfg.agent.replay_period
            update = flops(lambda: agent.learn(batch))
            interval = crit.check_every if crit.check == "periodic" else RESET_EVERY.get(domain)
            if interval is None:
                print(f"{domain:<7} {name:<8} {'(at episode ends: one per episode, negligible here)':>60}")
                continue
            updates = interval * per_step
            ratio = updates * update / (updates * update + check)
            acting = updates * update / (updates * update + online_only)
            print(f"{domain:<7} {name:<8} {interval:>9g} {updates:>8g} {updates * update / 1e9:>13.3f} "
                  f"{check / 1e9:>12.3f} {check / (updates * update):>15.0%} {ratio:>22.0%} {acting:>11.0%}")


if __name__ == "__main__":
    main()
