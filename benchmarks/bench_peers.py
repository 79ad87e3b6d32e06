"""lsrl_lab against Stable-Baselines3 at equal settings: SAC on HalfCheetah, and Rainbow against SB3's DQN
on Pong. Each loop runs in this one process, interleaved (ours, SB3, ours, SB3, ...), and each figure is
the steady-state slope of env steps against wall time after the warm-up, the median of `--repeats`.

    pip install -e ".[bench]"
    python benchmarks/bench_peers.py [--repeats 3] [--only sac|rainbow] [--threads 1]

Equal settings. SAC: 2x256 MLPs, batch 128, 50 gradient steps every 50 env steps, lr 1e-3, fixed
alpha 0.2, tau 0.005, gamma 0.99, the same env (lsrl_lab's HalfCheetah). Pong: Nature CNN, batch 32,
one update every 4 agent steps, lr 6.25e-5, a target copy every 8K steps, 50K replay, both on ALE Pong
with action repeat 4 and 84x84 grey frames stacked 4 (SB3 through its AtariWrapper).

SB3 has no Rainbow: its DQN does less per update than deterministic Rainbow (one Q-value per action
instead of 51 atoms, no dueling streams (one 512-unit layer instead of two), no double-Q, no C51
projection, uniform instead of prioritised replay, 1-step instead of 3-step returns, no count bonus),
so that ratio understates what the same Rainbow would cost in SB3. The CleanRL comparison is in
benchmarks/README.md. The last line prints both ratios.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from common import loop_sps, machine_line, slope

import lsrl_lab

SAC_ENV, ATARI_ENV = "mujoco:HalfCheetah", "atari:Pong"


def sb3():
    try:
        import stable_baselines3
    except ImportError:
        raise SystemExit('bench_peers.py needs Stable-Baselines3: pip install -e ".[bench]"') from None
    return stable_baselines3


def _clock_callback(points):
    from stable_baselines3.common.callbacks import BaseCallback

    class Clock(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % 500 == 0:
                points.append((self.num_timesteps, time.perf_counter()))
            return True

    return Clock()


def ours(env, replay_capacity):
    """lsrl_lab's loop on `env` at the paper preset under none: steady-state SPS for (steps, warm-up)."""
    def sps(steps, learning_starts):
        cfg = lsrl_lab.make_config(env, "none", preset="paper", total_steps=steps, learning_starts=learning_starts,
                                   eval_every=steps, eval_episodes=1, replay_capacity=replay_capacity)
        return loop_sps(cfg)[0]
    return sps


def peer_sac(steps, learning_starts):
    from lsrl_lab.envs import make_env
    SAC = sb3().SAC
    points = []
    model = SAC("MlpPolicy", make_env(SAC_ENV), learning_rate=1e-3, buffer_size=100_000,
                learning_starts=learning_starts, batch_size=128, tau=0.005, gamma=0.99, train_freq=50,
                gradient_steps=50, ent_coef=0.2, policy_kwargs={"net_arch": [256, 256]}, seed=0, device="cpu")
    model.learn(steps, callback=_clock_callback(points))
    return slope(points, after=learning_starts + 500)


def peer_dqn(steps, learning_starts):
    import ale_py
    import gymnasium
    from stable_baselines3.common.atari_wrappers import AtariWrapper
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack
    DQN = sb3().DQN
    gymnasium.register_envs(ale_py)

    def make():
        env = gymnasium.make("ALE/Pong-v5", frameskip=1, repeat_action_probability=0.0,
                             full_action_space=False)
        return AtariWrapper(env, frame_skip=4, screen_size=84, terminal_on_life_loss=True)

    env = VecFrameStack(DummyVecEnv([make]), 4, channels_order="last")
    points = []
    model = DQN("CnnPolicy", env, learning_rate=6.25e-5, buffer_size=50_000, learning_starts=learning_starts,
                batch_size=32, gamma=0.99, train_freq=4, gradient_steps=1, target_update_interval=8_000,
                optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False},
                seed=0, device="cpu")
    model.learn(steps, callback=_clock_callback(points))
    return slope(points, after=learning_starts + 500)


PAIRS = {
    "sac": ("SAC, HalfCheetah", ours(SAC_ENV, 100_000), "SB3 SAC", peer_sac, 4_000, 1_000),
    "rainbow": ("Rainbow, Pong", ours(ATARI_ENV, 50_000), "SB3 DQN (less work per update)", peer_dqn, 4_000, 1_000),
}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--only", choices=sorted(PAIRS), help="time one pair only")
    p.add_argument("--threads", type=int, default=1, help="torch threads of both libraries")
    p.add_argument("--scale", type=float, default=1.0, help="multiply each loop's env steps (longer, steadier)")
    args = p.parse_args()
    sb3()
    torch.set_num_threads(args.threads)
    print(machine_line(args.repeats))
    ratios = []
    for key in ([args.only] if args.only else PAIRS):
        title, ours, peer_name, peer, steps, starts = PAIRS[key]
        steps = int(steps * args.scale)
        a, b = [], []
        for _ in range(args.repeats):  # interleaved: a change of the machine's load hits both alike
            a.append(ours(steps, starts))
            b.append(peer(steps, starts))
        ratio = statistics.median(a) / statistics.median(b)
        ratios.append(f"{title}: {ratio:.2f}x {peer_name}")
        print(f"{title}: lsrl_lab {statistics.median(a):.1f} SPS, {peer_name} {statistics.median(b):.1f} SPS "
              f"-> {ratio:.2f}x (runs: {', '.join(f'{x:.1f}' for x in a)} | {', '.join(f'{x:.1f}' for x in b)})")
    print("steady-state SPS ratios, lsrl_lab / peer: " + "; ".join(ratios))


if __name__ == "__main__":
    main()
