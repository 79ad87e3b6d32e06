"""Deterministic Rainbow: dueling C51, double-Q, 3-step returns, PER and a count bonus (Sec. 3, App. B.1).

"Deterministic" (Sec. 3, footnote): no noisy nets and no epsilon-greedy; the deployed network acts
greedily on expected Q, and exploration comes from a count-based bonus 0.01 / sqrt(n(phi(x))) with a
SimHash phi (Tang et al. 2017), added to the env reward before rewards are clipped to [-1, 1].
The online network learns once every 4 env steps from 32 prioritised transitions after 20K warm-up
steps; a target network copies the online one every `target_update` env steps.
Taught in notebooks/02_gymic.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..devices import to_device
from ..errors import is_count, require
from ..hashing import CountTable, SimHash
from ..interface import POLICY_LAYER
from ..replay import PrioritizedReplay
from . import AgentSpec, register
from .acting import ActingRecord, RemembersActing
from .adam import make_adam
from .networks import ENCODERS, PRECISIONS, DuelingC51, autocast, make_encoder

BONUS_REFERENCES = ("none", "first")


@dataclass(frozen=True)
class RainbowConfig:
    """Hyper-parameters of deterministic Rainbow (App. B.1, Table 'basic hyper-parameters')."""

    lr: float = 6.25e-5
    """Adam learning rate."""
    adam_eps: float = 1.5e-4
    """Adam epsilon."""
    fused_adam: bool = True
    """Use torch's fused Adam kernel (same maths, faster on CPU where available; agents/adam.py)."""
    minibatch_size: int = 32
    """Transitions per gradient update."""
    gamma: float = 0.99
    """Discount factor."""
    multi_step: int = 3
    """n of the n-step return, in env steps."""
    atoms: int = 51
    """Support points of the C51 return distribution."""
    v_min: float = -10.0
    """Lowest support point."""
    v_max: float = 10.0
    """Highest support point."""
    replay_capacity: int = 1_000_000
    """Replay entries (about one per env step)."""
    priority_exponent: float = 0.5
    """omega: priorities are |TD|^omega."""
    beta_start: float = 0.4
    """Importance-sampling exponent at the start; annealed linearly to 1 over `beta_steps`."""
    beta_steps: int = 0
    """Env steps over which beta anneals from beta_start to 1, then stays there (0: the whole run,
    total_steps). Set, it lets a run be made longer without changing any step before its old end
    (runs.extend_checkpoint)."""
    replay_period: int = 4
    """Env steps between gradient updates."""
    learning_starts: int = 20_000
    """Env steps of warm-up (the random-init deployed net acts) before the first update."""
    target_update: int = 1_000
    """Env steps between hard target-network copies (GYMIC 1K, Atari 8K)."""
    grad_clip: float = 10.0
    """Max gradient L2 norm."""
    bonus: float = 0.01
    """Count-bonus scale beta in beta / sqrt(n)."""
    bonus_hash_dim: int = 32
    """k of the count bonus's SimHash, in bits."""
    bonus_reference: str = "none"
    """What the count bonus hashes: "none", the observation x itself (the authors' code); or "first",
    x - f_0, the run's first frame f_0 taken from each stacked frame. On Atari, sign(A x) of non-negative
    pixels is fixed by the unchanging background, so a Pong run met 7 codes in 125K states; x - f_0
    removes the background and the same states give thousands (docs/protocol.md §3). The criteria's
    hashes are not affected."""
    reward_clip: float = 1.0
    """Rewards (env reward + bonus) are clipped to [-reward_clip, reward_clip]."""
    encoder: str = "mlp"
    """"mlp" (GYMIC: 2 layers of `hidden` units on the flattened stack) or "nature_cnn" (Atari)."""
    hidden: int = 128
    """Units of the MLP encoder layers (GYMIC)."""
    stream_hidden: int = 128
    """Units of the dueling streams' hidden layer (GYMIC 128, Atari 512)."""
    stack: int = 4
    """Frames (GYMIC: states) stacked into one observation."""
    precision: str = "fp32"
    """"fp32", or "bf16": the update's forward and backward passes under bfloat16 autocast (weights, Adam,
    the C51 projection and the loss stay float32; acting and the criteria stay float32). Faster on CPUs
    with AMX or AVX-512-BF16 and on GPUs; it changes the numbers, so no preset turns it on
    (benchmarks/README.md gives its measured speed; its effect on returns has not been measured)."""
    channels_last: bool = False
    """Nature CNN only: conv weights and inputs in channels-last (NHWC) layout, which oneDNN runs faster on
    CPUs. Not bit-identical to the default layout (round-off differs), so no preset turns it on."""

    def __post_init__(self):
        for name in ("minibatch_size", "multi_step", "atoms", "replay_capacity", "replay_period",
                     "target_update", "hidden", "stream_hidden", "stack", "bonus_hash_dim"):
            require(is_count(getattr(self, name)), f"{name} must be a positive integer, got {getattr(self, name)!r}")
        require(self.bonus_reference in BONUS_REFERENCES,
                f"bonus_reference must be one of {', '.join(BONUS_REFERENCES)}, got {self.bonus_reference!r}")
        require(self.encoder in ENCODERS, f"encoder must be one of {', '.join(ENCODERS)}, got {self.encoder!r}")
        require(self.precision in PRECISIONS,
                f"precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        require(not self.channels_last or self.encoder == "nature_cnn",
                "channels_last applies to the Nature CNN only (encoder='nature_cnn'); leave it False for the MLP")
        require(is_count(self.beta_steps, 0), f"beta_steps must be an integer >= 0 env steps, got {self.beta_steps!r}")
        require(is_count(self.learning_starts, 0),
                f"learning_starts must be an integer >= 0 env steps, got {self.learning_starts!r}")
        require(self.v_min < self.v_max, f"v_min ({self.v_min}) must be below v_max ({self.v_max})")
        require(0 <= self.beta_start <= 1, f"beta_start must lie in [0, 1], got {self.beta_start}")
        require(self.lr > 0 and self.bonus >= 0, "lr must be positive and bonus non-negative")
        require(0 < self.gamma <= 1, f"gamma must lie in (0, 1], got {self.gamma} (the paper's is 0.99)")
        window = self.minibatch_size + self.multi_step + self.stack
        require(self.replay_capacity >= window,
                f"replay_capacity ({self.replay_capacity}) must hold one batch plus the n-step window and a stack "
                f"(at least {window} entries)")

    def pinned(self, total_steps: int) -> "RainbowConfig":
        """This config with the one schedule that follows the run's length (beta over the whole run,
        beta_steps=0) pinned to total_steps: runs whose pinned configs agree compute the same steps up to
        the shorter one's end (runs.extend_checkpoint)."""
        return dataclasses.replace(self, beta_steps=self.beta_steps or total_steps)

    def learning_steps(self, total_steps: int) -> np.ndarray:
        """Env steps at which the agent updates: every replay_period steps after learning_starts."""
        first = (self.learning_starts // self.replay_period + 1) * self.replay_period
        return np.arange(first, total_steps + 1, self.replay_period, dtype=np.int64)


def project_distribution(next_probs: torch.Tensor, returns: torch.Tensor, discounts: torch.Tensor,
                         support: torch.Tensor) -> torch.Tensor:
    """C51 projection of the target distribution onto the fixed support (Bellemare et al. 2017, Alg. 1).

    The shifted atoms T z = G + discount * z, clamped to [v_min, v_max], split their probability between
    the two neighbouring support points in proportion to closeness; an atom landing exactly on a
    support point (l == u) gives it all of its mass.

    Args:
        next_probs: (B, atoms) probabilities of the bootstrap distribution.
        returns: (B,) n-step returns G.
        discounts: (B,) gamma^m, or 0 where the bootstrap state is terminal.
        support: (atoms,) evenly spaced support points z.
    """
    atoms = support.numel()
    v_min, v_max = float(support[0]), float(support[-1])
    dz = (v_max - v_min) / (atoms - 1)
    tz = (returns[:, None] + discounts[:, None] * support[None, :]).clamp(v_min, v_max)
    b = ((tz - v_min) / dz).clamp(0, atoms - 1)
    lower, upper = b.floor(), b.ceil()
    w_lower = (upper - b) + (lower == upper).to(b.dtype)
    w_upper = b - lower
    offset = (torch.arange(len(b), device=b.device) * atoms)[:, None]
    target = torch.zeros(len(b) * atoms, dtype=next_probs.dtype, device=b.device)
    target.index_add_(0, (lower.long() + offset).flatten(), (next_probs * w_lower).flatten())
    target.index_add_(0, (upper.long() + offset).flatten(), (next_probs * w_upper).flatten())
    return target.view(len(b), atoms)


class RainbowAgent(RemembersActing):
    """Online, target and deployed dueling-C51 networks, the replay and the count bonus.

    Only `deployed` acts (Alg. 1); `online` learns; `deploy()` copies online into deployed.
    Implements `interface.Agent`.
    """

    action_kind = "discrete"
    action_dim = 1  # psi's action part is the scalar action index

    def __init__(self, config: RainbowConfig, frame_shape, num_actions: int, total_steps: int,
                 seed: int = 0, frame_dtype=np.float32, device: str | torch.device = "cpu"):
        self.config = config
        self.device = torch.device(device)
        self.num_actions = int(num_actions)
        self.beta_steps = int(config.beta_steps or total_steps)  # env steps of beta's annealing
        self.stack = config.stack
        self.frame_dtype = frame_dtype
        self.obs_shape = (config.stack, *frame_shape)
        self.obs_dim = int(np.prod(self.obs_shape))
        torch.manual_seed(seed)
        self.online = self._network()
        self.deployed = self._network()
        self.target = self._network()
        for net in (self.deployed, self.target):
            net.load_state_dict(self.online.state_dict())
            net.requires_grad_(False)
        for net in (self.online, self.deployed, self.target):  # initialised on the CPU: the same weights anywhere
            net.to(self.device)
        self._deployed_params = list(self.deployed.parameters())
        self._online_params = list(self.online.parameters())
        self.optimizer = make_adam(self.online.parameters(), config.lr, config.adam_eps, config.fused_adam)
        self.support = torch.linspace(config.v_min, config.v_max, config.atoms, device=self.device)
        rng = np.random.default_rng(seed)
        self.replay = PrioritizedReplay(
            config.replay_capacity, frame_shape, frame_dtype, stack=config.stack,
            multi_step=config.multi_step, gamma=config.gamma,
            priority_exponent=config.priority_exponent, seed=int(rng.integers(2**31)))
        self.acting = ActingRecord(config.replay_capacity, self.device)
        self.bonus_hash = SimHash(self.obs_dim, config.bonus_hash_dim, rng)
        self.bonus_counts = CountTable()
        self.bonus_origin: np.ndarray | None = None  # f_0 under bonus_reference="first", set by observe
        self.updates = 0
        self.last_loss = float("nan")

    def _network(self) -> nn.Module:
        c = self.config
        return DuelingC51(make_encoder(c.encoder, self.obs_shape, c.hidden, c.channels_last), self.num_actions,
                          c.atoms, c.stream_hidden)

    # --- acting: only the deployed network touches the environment -----------------------------
    def act(self, obs: np.ndarray, deterministic: bool = False) -> int:
        """Greedy action of the deployed policy on expected Q (no noise, no epsilon: always deterministic)."""
        with torch.inference_mode():
            x = to_device(obs, self.device).unsqueeze(0)
            if deterministic or not self.acting.active:
                return int((self.deployed(x)[0] * self.support).sum(-1).argmax())
            probs, features = self.deployed.with_features(x, self.acting.layers)
            q = (probs[0] * self.support).sum(-1)
            self.acting.stash({**features, POLICY_LAYER: q})  # for the criteria (agents/acting.py)
            return int(q.argmax())

    # --- learning ----------------------------------------------------------------------------
    def observe(self, obs: np.ndarray, action, reward: float, next_frame: np.ndarray, h: int,
                terminated: bool, truncated: bool) -> None:
        """Store x_k (its newest frame), a_k and the clipped, bonus-augmented r_k in the replay."""
        c = self.config
        n = self.bonus_counts.visit(self.bonus_key(obs))
        r = min(max(reward + c.bonus / np.sqrt(n), -c.reward_clip), c.reward_clip)
        slot = self.replay.pos
        self.replay.add(obs[-1], action, r, h)
        if terminated or truncated:
            self.replay.end_episode(next_frame, terminated)
        self.acting.observed(slot, terminated or truncated)

    def bonus_key(self, obs: np.ndarray) -> int:
        """phi(g(x)), the key the count bonus counts: g(x) = x, or under bonus_reference="first" x - f_0,
        the first frame the run observed taken from each of x's stacked frames."""
        if self.config.bonus_reference == "none":
            return self.bonus_hash.key(obs)
        x = np.asarray(obs, dtype=np.float32)
        if self.bonus_origin is None:
            self.bonus_origin = x[-1].copy()  # the newest frame: older slots of a first stack are padding
        return self.bonus_hash.key(x - self.bonus_origin)

    def update(self, step: int) -> bool:
        """One gradient step every `replay_period` env steps after warm-up; returns whether it learned."""
        c = self.config
        if step <= c.learning_starts:
            return False
        if step % c.target_update == 0:
            self.target.load_state_dict(self.online.state_dict())
        if step % c.replay_period != 0 or not self.replay.ready:
            return False
        progress = min(1.0, step / self.beta_steps)
        self.learn(self.replay.sample(c.minibatch_size, c.beta_start + (1 - c.beta_start) * progress))
        return True

    def losses(self) -> dict[str, float]:
        """The last update's C51 loss (CleanRL's c51.py logs it as losses/loss)."""
        return {"losses/loss": self.last_loss}

    def learn(self, batch) -> float:
        """Distributional double-Q loss with importance weights; priorities become the per-sample loss."""
        dev = self.device  # the replay is in host memory: each field crosses once (devices.to_device)
        loss, per_sample = self.batch_loss(*(to_device(x, dev) for x in (batch.obs, batch.next_obs, batch.action,
                                                                     batch.returns, batch.discount, batch.weights)))
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.online.parameters(), self.config.grad_clip)
        self.optimizer.step()
        self.replay.update_priorities(batch.idx, per_sample.detach().cpu().numpy())
        self.updates += 1
        self.last_loss = loss.item()
        return self.last_loss

    def batch_loss(self, obs, next_obs, actions, returns, discount, weights) -> tuple[torch.Tensor, torch.Tensor]:
        """(the importance-weighted mean loss, the per-sample loss) of one batch, on the agent's device.

        Frames come in the replay's dtype (the encoder converts). A pure function of the batch and the
        networks, so it can be wrapped whole, e.g. by torch.compile (benchmarks/bench_gymic.py --compile)."""
        actions = actions.long()
        rows = torch.arange(len(actions), device=actions.device)
        precision = self.config.precision  # the networks' outputs are float32 in either precision
        with torch.no_grad():
            with autocast(self.device, precision):
                best = (self.online(next_obs) * self.support).sum(-1).argmax(1)   # double-Q: online picks
                next_probs = self.target(next_obs)[rows, best]                      # target evaluates
            target = project_distribution(next_probs, returns, discount, self.support)
        with autocast(self.device, precision):
            log_p = self.online(obs, log=True)[rows, actions]
        per_sample = -(target * log_p).sum(1)
        return (weights * per_sample).mean(), per_sample

    def deploy(self) -> None:
        """theta_dep <- theta_onl (Alg. 1, line 7): an in-place parameter copy."""
        with torch.no_grad():  # one fused copy of all tensors: None deploys after every update
            torch._foreach_copy_(self._deployed_params, self._online_params)
        self.acting.deployed_changed()

    # --- checkpoints (docs/checkpoints.md) --------------------------------------------------------
    def state_dict(self) -> dict:
        """The three networks, the optimizer, the replay and the count bonus's table and f_0."""
        return {"online": self.online.state_dict(), "deployed": self.deployed.state_dict(),
                "target": self.target.state_dict(), "optimizer": self.optimizer.state_dict(),
                "replay": self.replay.state_dict(), "bonus_counts": self.bonus_counts.state_dict(),
                "updates": self.updates, "last_loss": self.last_loss, "acting": self.acting.state_dict(),
                "bonus_origin": self.bonus_origin}

    def load_state_dict(self, state: dict) -> None:
        for name in ("online", "deployed", "target", "optimizer"):
            getattr(self, name).load_state_dict(state[name])
        self.replay.load_state_dict(state["replay"])
        self.bonus_counts.load_state_dict(state["bonus_counts"])
        self.updates, self.last_loss = int(state["updates"]), float(state["last_loss"])
        self.acting.load_state_dict(state.get("acting", {}))
        self.bonus_origin = state.get("bonus_origin")

    # --- what the criteria read (Alg. 2; interface.CriterionView) -----------------------------------
    def _states(self, states: np.ndarray) -> torch.Tensor:
        return to_device(states, self.device)

    def _outputs(self, net: nn.Module, states: torch.Tensor, layer: str) -> torch.Tensor:
        """Expected Q per action (layer "policy"), or the features f(x) at "encoder" / "hidden"."""
        with torch.inference_mode():
            if layer == POLICY_LAYER:
                return (net(states) * self.support).sum(-1)
            return net.features(states, layer)

    def action_vector(self, action) -> np.ndarray:
        """The action as it enters psi = [phi(x), a]: the scalar action index (protocol §2)."""
        return np.array([float(action)], dtype=np.float32)


def _build(config: RainbowConfig, env, *, total_steps: int, seed: int, device) -> RainbowAgent:
    return RainbowAgent(config, env.observation_space.shape, env.action_space.n, total_steps=total_steps,
                        seed=seed, frame_dtype=env.observation_space.dtype, device=device)


register(AgentSpec("rainbow", RainbowConfig, "discrete", _build))
