"""A fresh process's start-up: from `import torch` to an agent's first update, with torch.optim.Adam(fused=True)
against the library's FusedAdam (lsrl_lab/agents/adam.py), which skips the torch._dynamo import that the
first call of a torch.optim.Optimizer method makes. Every lesson kernel, worker process and CLI command
pays this once.

    python benchmarks/bench_startup.py [--repeats 5]

Each round starts one fresh Python process per variant, interleaved; the figures are medians of the rounds.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys

# A short GYMIC run (300 warm-up steps, 75 updates, one 1-episode evaluation at each end): the same in both
# variants but for the optimizer class, so the difference is the optimizer's first calls and its steps.
CHILD = r"""
import sys, time
t0 = time.perf_counter()
import torch
import lsrl_lab
from lsrl_lab.agents import rainbow
if sys.argv[1] == "torch":
    rainbow.make_adam = lambda params, lr, eps, fused: torch.optim.Adam(params, lr=lr, eps=eps, fused=True)
t1 = time.perf_counter()
cfg = lsrl_lab.make_config("gymic", "none", preset="smoke", total_steps=600, learning_starts=300, eval_every=600,
                           eval_episodes=1)
lsrl_lab.train(cfg, progress=False)
t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {'torch._dynamo' in sys.modules}")
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    times = {"torch": [], "fused": []}
    dynamo = {}
    for _ in range(args.repeats):
        for variant in times:
            out = subprocess.run([sys.executable, "-c", CHILD, variant], capture_output=True, text=True, check=True)
            imports, first_update, loaded = out.stdout.split()
            times[variant].append(float(first_update))
            dynamo[variant] = loaded
    med = {v: statistics.median(t) for v, t in times.items()}
    for v, label in (("torch", "torch.optim.Adam(fused=True)"), ("fused", "lsrl_lab FusedAdam")):
        print(f"{label:>30}: a 600-step run {med[v]:.2f} s (median of {args.repeats}; "
              f"torch._dynamo imported: {dynamo[v]})")
    print(f"start-up saved per process: {med['torch'] - med['fused']:.2f} s ({med['torch'] / med['fused']:.1f}x)")


if __name__ == "__main__":
    main()
