"""Resident memory of a full 1M-transition Atari replay, and the cost of drawing a batch from it.

    python benchmarks/bench_atari_memory.py [--capacity 1000000] [--episode-steps 1000] [--samples 25]

Allocates `PrioritizedReplay(capacity, (84, 84), np.uint8, stack=4, multi_step=3)` (the Atari layout:
each frame stored once, stacks rebuilt when sampling) and FILLS it through `add` / `end_episode` exactly
as the agent does, with synthetic frames in episodes of about `--episode-steps` steps, so that every page
of the ring is touched (np.zeros pages are lazy: an unfilled buffer under-reports). Reports the resident
set size before, after allocation and after filling (peak via ru_maxrss and current VmRSS, in GB and
GiB), the bytes per transition, the fill time, and the median time of `sample(32)` from the full ring.

Target: the whole process's peak RSS with the full 1M buffer <= 7.5 GB (1 GB = 1e9 bytes).
Needs about 7.1 GB of free RAM at the default capacity; try `--capacity 20000` for a quick run.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import sys
import time

import numpy as np

from lsrl_lab.replay import PrioritizedReplay

FRAME_SHAPE, STACK, MULTI_STEP = (84, 84), 4, 3
TARGET_GB = 7.5
GB, GIB = 1e9, float(1 << 30)


def vm_rss_bytes() -> int:
    """Current resident set size (VmRSS of /proc/self/status); 0 where /proc is missing."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def peak_rss_bytes() -> int:
    """Peak resident set size of this process (ru_maxrss: KiB on Linux, bytes on macOS)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak if sys.platform == "darwin" else peak * 1024


def total_ram_bytes() -> int:
    try:
        with open("/proc/meminfo") as f:
            return int(f.readline().split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return 0


def fmt(nbytes: float) -> str:
    return f"{nbytes / GB:7.3f} GB = {nbytes / GIB:7.3f} GiB"


def report(label: str, rss: int, peak: int) -> None:
    print(f"  {label:<22} VmRSS {fmt(rss)}   peak (ru_maxrss) {fmt(peak)}")


def fill(rb: PrioritizedReplay, episode_steps: int, rng: np.random.Generator):
    """Write every ring entry through the agent's calls; returns (env steps, episodes, seconds)."""
    pool = rng.integers(0, 256, size=(256, *FRAME_SHAPE), dtype=np.uint8)  # synthetic frames, reused
    actions = rng.integers(0, 18, size=4096)
    rewards = rng.choice(np.array([-1.0, 0.0, 0.0, 0.0, 1.0]), size=4096)
    written = steps = episodes = 0
    t0 = time.perf_counter()
    while written < rb.capacity:
        length = int(rng.integers(episode_steps * 9 // 10, episode_steps * 11 // 10 + 1))
        for h in range(length):
            k = steps + h
            rb.add(pool[k % 256], int(actions[k % 4096]), float(rewards[k % 4096]), h)
            written += 1
            if written == rb.capacity:  # the ring is full: stop mid-episode, every entry written once
                return steps + h + 1, episodes, time.perf_counter() - t0
        rb.end_episode(pool[(steps + length) % 256], terminated=bool(episodes % 2))
        written += 1
        steps += length
        episodes += 1
    return steps, episodes, time.perf_counter() - t0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--capacity", type=int, default=1_000_000, help="ring entries (transitions + markers)")
    p.add_argument("--episode-steps", type=int, default=1_000, help="mean synthetic episode length")
    p.add_argument("--samples", type=int, default=25, help="sample(32) calls to time")
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, {total_ram_bytes() / GIB:.1f} GiB RAM; python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print(f"PrioritizedReplay({args.capacity:,}, {FRAME_SHAPE}, uint8, stack={STACK}, multi_step={MULTI_STEP})")

    rss0, peak0 = vm_rss_bytes(), peak_rss_bytes()
    report("before allocation", rss0, peak0)
    t = time.perf_counter()
    rb = PrioritizedReplay(args.capacity, FRAME_SHAPE, np.uint8, stack=STACK, multi_step=MULTI_STEP,
                           seed=args.seed)
    alloc_s = time.perf_counter() - t
    report("allocated, unfilled", vm_rss_bytes(), peak_rss_bytes())

    steps, episodes, fill_s = fill(rb, args.episode_steps, rng)
    assert len(rb) == rb.capacity and rb.pos == 0, "the ring is not exactly full"
    rss1, peak1 = vm_rss_bytes(), peak_rss_bytes()
    report("filled", rss1, peak1)
    arrays = (rb.frames, rb.actions, rb.rewards, rb.timestep, rb.is_marker, rb.terminal, rb.tree.tree)
    nbytes = sum(a.nbytes for a in arrays)
    print(f"  allocation {alloc_s * 1e3:.0f} ms; fill: {args.capacity:,} entries ({steps:,} add + "
          f"{episodes:,} end_episode) in {fill_s:.1f} s = {fill_s / args.capacity * 1e6:.1f} us/entry")

    delta = rss1 - rss0
    print(f"replay resident (filled VmRSS - before): {fmt(delta)} = {delta / args.capacity:,.0f} bytes/transition")
    print(f"replay arrays (nbytes): {fmt(nbytes)} = {nbytes / args.capacity:,.0f} bytes/transition "
          f"(frames {rb.frames.nbytes / args.capacity:,.0f})")
    if args.capacity == 1_000_000:
        verdict = "PASS" if peak1 <= TARGET_GB * GB else "FAIL"
        print(f"process peak RSS with the full buffer: {peak1 / GB:.3f} GB (target <= {TARGET_GB} GB): {verdict}")
    else:
        projected = peak0 + (peak1 - peak0) * 1_000_000 / args.capacity
        print(f"projected to 1M (linear in capacity): peak {projected / GB:.3f} GB "
              f"(target <= {TARGET_GB} GB, judged only at --capacity 1000000)")

    rb.sample(args.batch_size)  # warm-up, not timed
    times = []
    for _ in range(args.samples):
        t = time.perf_counter()
        batch = rb.sample(args.batch_size)
        times.append(time.perf_counter() - t)
    assert batch.obs.dtype == np.uint8 and batch.obs.shape == (args.batch_size, STACK, *FRAME_SHAPE)
    print(f"sample({args.batch_size}) from the full ring: median {statistics.median(times) * 1e6:,.0f} us "
          f"per batch over {args.samples} calls (min {min(times) * 1e6:,.0f}, max {max(times) * 1e6:,.0f})")


if __name__ == "__main__":
    main()
