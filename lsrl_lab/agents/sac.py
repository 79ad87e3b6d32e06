"""Soft actor-critic with a fixed temperature for the MuJoCo tasks (Sec. 3, App. B, Table 'SAC'; protocol §3).

Twin Q networks with Polyak-averaged targets (tau = 0.005 after every gradient update), a tanh-squashed
diagonal Gaussian actor, 2 x 256 ReLU MLPs everywhere, Adam lr 1e-3, fixed alpha = 0.2 (Humanoid 0.05),
gamma 0.99, uniform replay of 1M, batches of 128, 10K uniform-random warm-up env steps, then 50 gradient
updates every 50 env steps ("50/50"). No count bonus.

Low switching cost (Alg. 1): there are two actors. `online` is trained, and it is the policy inside the
SAC losses (including the next action a' ~ pi_onl(x') of the critic target); `deployed` is the only one
that ever acts, and `deploy()` copies online into it in place. The critics belong to learning only.

Conventions:
- The actor outputs (mean, log_std) of u = pre-tanh action; log_std is clamped to [log_std_min,
  log_std_max] = [-20, 2] (the usual SAC range). The squashed action tanh(u) in [-1, 1]^d is scaled
  to the env's Box bounds: a_env = center + half_range * tanh(u).
- The critics see actions in tanh space [-1, 1] (replay actions, stored in env units, are mapped back),
  so one critic input scale serves every task's bounds.
- log pi(a|x) is the density of the action in env units (log_prob="env", the authors' code and CleanRL):
  the density of tanh(u) minus c = sum_i log(half_range_i), the Jacobian of the scaling to the bounds.
  c leaves the actor's gradient alone but enters the critic target as an offset of gamma * alpha * c per
  bootstrapped step: zero for bounds of +-1, about -0.77 per step on Humanoid (17 dims of +-0.4, alpha
  0.05). log_prob="tanh" scores tanh(u) in [-1, 1]^d instead.
- Linear layers start Xavier-uniform with zero biases (init="xavier", the authors' code); init="torch"
  keeps PyTorch's default initialisation.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ..devices import to_device
from ..errors import is_count, require
from ..interface import FEATURE_LAYERS, POLICY_LAYER
from ..replay import Batch, UniformReplay
from . import AgentSpec, register
from .acting import ActingRecord, RemembersActing
from .adam import make_adam
from .networks import MLPEncoder, mlp

LOG2 = math.log(2.0)
HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


@dataclass(frozen=True)
class SACConfig:
    """Hyper-parameters of SAC (App. B, Table 'Hyper-parameters of SAC algorithms on MuJoCo')."""

    lr: float = 1e-3
    """Adam learning rate of the actor and of the critics (Swimmer 3e-4)."""
    alpha: float = 0.2
    """Fixed entropy temperature (Humanoid 0.05); no automatic tuning."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak coefficient: target <- (1 - tau) target + tau online, after every gradient update."""
    minibatch_size: int = 128
    """Transitions per gradient update."""
    replay_capacity: int = 1_000_000
    """Replay entries (about one per env step)."""
    learning_starts: int = 10_000
    """Env steps of uniform-random warm-up actions; no update (and no deployment) at or before this step."""
    update_starts: int | None = None
    """Env steps after which the updates begin, if earlier than learning_starts: the authors' SAC code
    updated from 2,000 transitions on during its 10,000 random steps (then nothing is deployed before
    learning_starts, as there). None: at learning_starts (the paper's table)."""
    update_every: int = 50
    """Env steps between bursts of gradient updates."""
    gradient_steps: int = 50
    """Gradient updates per burst ("50/50": 50 updates every 50 env steps)."""
    hidden: int = 256
    """Units of every hidden layer (actor and critics)."""
    layers: int = 2
    """Hidden layers of every MLP."""
    log_std_min: float = -20.0
    """Lower clamp of the actor's log standard deviation."""
    log_std_max: float = 2.0
    """Upper clamp of the actor's log standard deviation."""
    stack: int = 1
    """States stacked into one observation (MuJoCo: 1)."""
    fused_adam: bool = True
    """Use torch's fused Adam kernel (same maths, faster on CPU where available; agents/adam.py)."""
    init: str = "xavier"
    """Initial weights: "xavier" (Xavier-uniform, zero biases: the authors' code) or "torch" (PyTorch's default)."""
    log_prob: str = "env"
    """Where log pi is a density: "env" (actions in env units, the authors' code) or "tanh" (tanh(u) in [-1, 1])."""

    def __post_init__(self):
        for name in ("minibatch_size", "replay_capacity", "update_every", "gradient_steps", "hidden",
                     "layers", "stack"):
            require(is_count(getattr(self, name)), f"{name} must be a positive integer, got {getattr(self, name)!r}")
        require(is_count(self.learning_starts, 0),
                f"learning_starts must be an integer >= 0 env steps, got {self.learning_starts!r}")
        require(self.update_starts is None
                or (is_count(self.update_starts, 0) and self.update_starts <= self.learning_starts),
                f"update_starts must be None or an integer from 0 to learning_starts ({self.learning_starts}) "
                f"env steps, got {self.update_starts!r} (the authors' code: 2000)")
        window = self.minibatch_size + 1 + self.stack
        require(self.replay_capacity >= window,
                f"replay_capacity ({self.replay_capacity}) must hold one batch plus a transition and a stack "
                f"(at least {window} entries)")
        require(self.lr > 0, f"lr must be positive, got {self.lr}")
        require(self.alpha >= 0, f"alpha (the temperature) must be >= 0, got {self.alpha}")
        require(0 < self.gamma <= 1, f"gamma must lie in (0, 1], got {self.gamma} (the paper's is 0.99)")
        require(0 < self.tau <= 1, f"tau must lie in (0, 1], got {self.tau}")
        require(self.log_std_min < self.log_std_max,
                f"log_std_min ({self.log_std_min}) must be below log_std_max ({self.log_std_max})")
        require(self.init in ("xavier", "torch"), f"init must be 'xavier' or 'torch', got {self.init!r}")
        require(self.log_prob in ("env", "tanh"), f"log_prob must be 'env' or 'tanh', got {self.log_prob!r}")

    @property
    def first_update_after(self) -> int:
        """The env step after which the updates begin: update_starts if set, else learning_starts."""
        return self.learning_starts if self.update_starts is None else self.update_starts

    def learning_steps(self, total_steps: int) -> np.ndarray:
        """Env steps at which the agent learns (a burst of gradient_steps updates each): every
        update_every steps after learning_starts (or update_starts)."""
        first = (self.first_update_after // self.update_every + 1) * self.update_every
        return np.arange(first, total_steps + 1, self.update_every, dtype=np.int64)


# --- the maths as pure functions --------------------------------------------------------------------
def tanh_gaussian_log_prob(pre_tanh: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(a) of a = tanh(u), u ~ N(mean, exp(log_std)^2) per dimension, summed over the last axis.

    log pi(a) = sum_i [log N(u_i; mean_i, std_i^2) - log(1 - tanh(u_i)^2)], the second term being the
    change of variables of the tanh. It is computed as log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)),
    exact and finite for any u (the naive form gives log(0) = -inf once tanh(u) rounds to +-1, about
    |u| > 9 in float32). The density is that of tanh(u) in [-1, 1]^d, before scaling to the env bounds.

    Args:
        pre_tanh: (..., d) samples u.
        mean, log_std: (..., d) parameters of the Gaussian of u.

    Returns:
        (...,) log-densities.
    """
    z = (pre_tanh - mean) * torch.exp(-log_std)
    gaussian = -0.5 * z * z - log_std - HALF_LOG_2PI
    log_det = 2.0 * (LOG2 - pre_tanh - F.softplus(-2.0 * pre_tanh))
    return (gaussian - log_det).sum(-1)


def sac_target(reward: torch.Tensor, discount: torch.Tensor, next_q1: torch.Tensor, next_q2: torch.Tensor,
               next_log_prob: torch.Tensor, alpha: float) -> torch.Tensor:
    """The soft Bellman target y = r + discount * (min(Q1'(x', a'), Q2'(x', a')) - alpha log pi(a'|x')).

    `discount` is gamma, or 0 where x' is terminal (a truncated episode still bootstraps), so the soft
    value of a terminal state is never added. All arguments are (B,) tensors.
    """
    return reward + discount * (torch.minimum(next_q1, next_q2) - alpha * next_log_prob)


# --- networks -------------------------------------------------------------------------------------
class TanhGaussianActor(nn.Module):
    """pi(a|x): an MLP encoder (layers x hidden ReLU) and one linear head giving mean and log_std of u.

    The encoder output is the actor's last hidden layer, the f(x) of the feature criterion.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, layers: int, log_std_min: float,
                 log_std_max: float):
        super().__init__()
        self.encoder = MLPEncoder(obs_dim, hidden, layers)
        self.head = nn.Linear(hidden, 2 * act_dim)
        self.log_std_min, self.log_std_max = float(log_std_min), float(log_std_max)

    def forward(self, x: torch.Tensor):
        """(mean, log_std) of the pre-tanh Gaussian, each (B, act_dim); log_std clamped."""
        mean, log_std = F.linear(self.encoder(x), self.head.weight, self.head.bias).chunk(2, dim=-1)
        return mean, log_std.clamp(self.log_std_min, self.log_std_max)

    def linear_layers(self):
        """[(weight, bias), ...] of the hidden layers (Linear + ReLU pairs), then the head. `act` runs these
        with F.linear + relu: the same ops as `forward` without the per-module call overhead (most of its
        ~55 us at batch 1), on the very tensors `deploy` writes."""
        hidden = [(m.weight, m.bias) for m in self.encoder.net if isinstance(m, nn.Linear)]
        return hidden + [(self.head.weight, self.head.bias)]

    def features(self, x: torch.Tensor, layer: str = "encoder") -> torch.Tensor:
        """f(x): the last hidden layer. "encoder" and "hidden" name the same layer for an MLP actor."""
        if layer not in FEATURE_LAYERS:
            raise ValueError(f"unknown feature layer {layer!r}; choose one of {FEATURE_LAYERS}")
        return self.encoder(x)


def _xavier(module: nn.Module) -> None:
    if isinstance(module, nn.Linear):
        nn.init.xavier_uniform_(module.weight)
        nn.init.zeros_(module.bias)


def q_network(input_dim: int, hidden: int, layers: int) -> nn.Sequential:
    """Q(x, a) on the concatenated [x; a]: layers x hidden ReLU units, then one linear output."""
    return mlp(input_dim, hidden, layers, output_dim=1)


class SACAgent(RemembersActing):
    """Online and deployed actors, twin critics with their Polyak targets, and a uniform replay.

    Only `deployed` acts (Alg. 1); `online` and the critics learn; `deploy()` copies online into deployed.

    Args:
        config: the hyper-parameters.
        obs_shape: shape of one env observation (MuJoCo: (obs_dim,)).
        action_low, action_high: the env's Box bounds, (act_dim,) each (Humanoid: +-0.4).
        seed: seeds the network initialisation, the warm-up actions, the actor's sampling and the replay.
    """

    action_kind = "continuous"

    def __init__(self, config: SACConfig, obs_shape, action_low, action_high, seed: int = 0,
                 device: str | torch.device = "cpu"):
        low = np.asarray(action_low, dtype=np.float64)
        high = np.asarray(action_high, dtype=np.float64)
        require(low.ndim == 1 and low.shape == high.shape and low.size > 0,
                f"action bounds must be two equal 1-D arrays, got shapes {low.shape} and {high.shape}")
        require(bool(np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)),
                f"action bounds must be finite with low < high, got low={low}, high={high}")
        self.config = config
        self.device = dev = torch.device(device)
        self.stack = config.stack
        self.frame_dtype = np.float32
        self.obs_shape = (config.stack, *obs_shape)
        self.obs_dim = int(np.prod(self.obs_shape))
        self.action_dim = act_dim = int(low.size)
        self.action_low, self.action_high = low.astype(np.float32), high.astype(np.float32)
        self._low_t, self._high_t = (torch.from_numpy(self.action_low).to(dev),
                                     torch.from_numpy(self.action_high).to(dev))
        self._center = torch.from_numpy(((high + low) / 2).astype(np.float32)).to(dev)
        self._half_range = torch.from_numpy(((high - low) / 2).astype(np.float32)).to(dev)

        rng = np.random.default_rng(seed)
        with torch.random.fork_rng(devices=[]):  # seeded initialisation that leaves torch's global RNG alone
            torch.manual_seed(int(rng.integers(2**62)))
            self.online = self._actor()
            self.q1 = q_network(self.obs_dim + act_dim, config.hidden, config.layers)
            self.q2 = q_network(self.obs_dim + act_dim, config.hidden, config.layers)
            if config.init == "xavier":
                for net in (self.online, self.q1, self.q2):
                    net.apply(_xavier)
        for net in (self.online, self.q1, self.q2):  # initialised on the CPU: the same weights on any device
            net.to(dev)
        # the Jacobian of the scaling to env units, subtracted from every log pi (log_prob="env")
        self._log_scale = float(torch.log(self._half_range).sum()) if config.log_prob == "env" else 0.0
        self.deployed = copy.deepcopy(self.online)
        self.q1_target, self.q2_target = copy.deepcopy(self.q1), copy.deepcopy(self.q2)
        for net in (self.deployed, self.q1_target, self.q2_target):
            net.requires_grad_(False)
        self._online_params = list(self.online.parameters())
        self._deployed_params = list(self.deployed.parameters())
        self._deployed_layers = self.deployed.linear_layers()
        self._critic_params = list(self.q1.parameters()) + list(self.q2.parameters())
        self._target_params = list(self.q1_target.parameters()) + list(self.q2_target.parameters())
        self.actor_optimizer = make_adam(self._online_params, config.lr, fused=config.fused_adam)
        self.critic_optimizer = make_adam(self._critic_params, config.lr, fused=config.fused_adam)

        self.rng = rng  # warm-up actions
        # the actors' sampling; it draws on the CPU, so a seed gives the same noise on any device
        self.generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
        self.replay = UniformReplay(
            config.replay_capacity, tuple(obs_shape), np.float32, stack=config.stack, multi_step=1,
            gamma=config.gamma, action_shape=(act_dim,), action_dtype=np.float32, seed=int(rng.integers(2**31)))
        self.acting = ActingRecord(config.replay_capacity, self.device)
        self.updates = 0
        self.env_steps = 0
        self.last_losses: dict = {}
        # the loop deploys nothing at or before this env step (the updates of update_starts come earlier)
        self.deploy_after = 0 if config.update_starts is None else config.learning_starts

    def _actor(self) -> TanhGaussianActor:
        c = self.config
        return TanhGaussianActor(self.obs_dim, self.action_dim, c.hidden, c.layers, c.log_std_min,
                                 c.log_std_max)

    def _to_env(self, squashed: torch.Tensor) -> torch.Tensor:
        """tanh(u) in [-1, 1] -> env units, clamped so that round-off never leaves [low, high]."""
        return torch.clamp(torch.addcmul(self._center, squashed, self._half_range), self._low_t, self._high_t)

    # --- acting: only the deployed actor touches the environment -----------------------------------
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """a_k for observation obs of shape (stack, *obs_shape), in env units, float32 (act_dim,).

        Training (deterministic=False): uniform in [low, high] during the first `learning_starts` env
        steps, then a sample of the deployed actor. deterministic=True (evaluation): the deployed
        actor's tanh(mean), never random.
        """
        if not deterministic and self.env_steps < self.config.learning_starts:
            return self.rng.uniform(self.action_low, self.action_high).astype(np.float32)
        with torch.inference_mode():
            x = torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1).to(self.device)
            *hidden, (w, b) = self._deployed_layers  # self.deployed(x) minus nn.Module call overhead
            for hw, hb in hidden:
                x = torch.relu(F.linear(x, hw, hb))
            mean, log_std = F.linear(x, w, b).chunk(2, dim=-1)
            if not deterministic:
                noise = torch.randn(mean.shape, generator=self.generator).to(self.device)
                log_std = log_std.clamp(self.config.log_std_min, self.config.log_std_max)
                if self.acting.active:  # the deployed actor's outputs, for the criteria (agents/acting.py)
                    self.acting.stash({"policy": torch.cat((mean, log_std), dim=-1), "encoder": x, "hidden": x})
                mean = torch.addcmul(mean, log_std.exp(), noise)
            return self._to_env(torch.tanh(mean[0])).cpu().numpy()

    # --- learning --------------------------------------------------------------------------------
    def observe(self, obs: np.ndarray, action, reward: float, next_frame: np.ndarray, h: int,
                terminated: bool, truncated: bool) -> None:
        """Store x_k (its newest frame), a_k (env units) and r_k; close the episode in the replay at its end."""
        slot = self.replay.pos
        self.replay.add(obs[-1], action, reward, h)
        if terminated or truncated:
            self.replay.end_episode(next_frame, terminated)
        self.acting.observed(slot, terminated or truncated)
        self.env_steps += 1

    def update(self, step: int) -> bool:
        """`gradient_steps` updates every `update_every` env steps after warm-up (or after update_starts);
        returns whether it learned.

        The burst's minibatches are drawn together (one uniform draw of gradient_steps x minibatch_size
        transitions, with replacement, then split): the same distribution as one `replay.sample` per
        update, since the replay does not change within a burst, at one scan of the ring instead of 50.
        """
        c = self.config
        if step <= c.first_update_after or step % c.update_every != 0 or not self.replay.ready:
            return False
        b = c.minibatch_size
        big = self.replay.sample(c.gradient_steps * b)
        fields = [f.name for f in dataclasses.fields(Batch)]
        for i in range(c.gradient_steps):
            part = slice(i * b, (i + 1) * b)
            self.learn(Batch(**{name: getattr(big, name)[part] for name in fields}))
        return True

    def learn(self, batch) -> dict:
        """One SAC gradient step: both critics, then the online actor, then the Polyak step of the targets.

        Returns the losses {"critic": sum of the two critics' MSE, "actor": E[alpha log pi - min Q],
        "log_prob": mean log pi of the actor's fresh actions}.
        """
        c = self.config
        dev = self.device  # the replay is in host memory: each field crosses once (devices.to_device)
        obs = to_device(batch.obs, dev).flatten(1).float()
        next_obs = to_device(batch.next_obs, dev).flatten(1).float()
        action = (to_device(batch.action, dev) - self._center) / self._half_range  # env units -> [-1, 1]
        reward = to_device(batch.returns, dev)
        discount = to_device(batch.discount, dev)
        noise = torch.randn((2, len(reward), self.action_dim), generator=self.generator).to(dev)

        with torch.no_grad():  # a' ~ pi_onl(x') and the target twins
            mean, log_std = self.online(next_obs)
            u = torch.addcmul(mean, log_std.exp(), noise[0])
            next_in = torch.cat([next_obs, torch.tanh(u)], 1)
            y = sac_target(reward, discount, self.q1_target(next_in).squeeze(1), self.q2_target(next_in).squeeze(1),
                           tanh_gaussian_log_prob(u, mean, log_std) - self._log_scale, c.alpha)
        x_a = torch.cat([obs, action], 1)
        critic_loss = F.mse_loss(self.q1(x_a).squeeze(1), y) + F.mse_loss(self.q2(x_a).squeeze(1), y)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()

        mean, log_std = self.online(obs)  # reparameterised a ~ pi_onl(x), scored by the updated critics
        u = torch.addcmul(mean, log_std.exp(), noise[1])
        log_prob = tanh_gaussian_log_prob(u, mean, log_std) - self._log_scale
        pi_in = torch.cat([obs, torch.tanh(u)], 1)
        q_pi = torch.minimum(self.q1(pi_in), self.q2(pi_in)).squeeze(1)
        actor_loss = (c.alpha * log_prob - q_pi).mean()
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=self._online_params)  # no gradient for the critics' weights
        self.actor_optimizer.step()

        with torch.no_grad():  # target <- target + tau (online - target) = (1 - tau) target + tau online
            torch._foreach_lerp_(self._target_params, self._critic_params, c.tau)
        self.updates += 1
        self.last_losses = {"critic": critic_loss.item(), "actor": actor_loss.item(),
                            "log_prob": log_prob.detach().mean().item()}
        return self.last_losses

    def losses(self) -> dict[str, float]:
        """The last update's losses under CleanRL's sac_continuous_action names: qf_loss is the mean of the
        two critics' MSE, actor_loss E[alpha log pi - min Q]."""
        last = self.last_losses
        return {"losses/qf_loss": last["critic"] / 2 if last else float("nan"),
                "losses/actor_loss": last["actor"] if last else float("nan")}

    def deploy(self) -> None:
        """theta_dep <- theta_onl for the actor (Alg. 1, line 7): an in-place parameter copy."""
        with torch.no_grad():
            torch._foreach_copy_(self._deployed_params, self._online_params)
        self.acting.deployed_changed()

    # --- checkpoints (docs/checkpoints.md) ----------------------------------------------------------
    _MODULES = ("online", "deployed", "q1", "q2", "q1_target", "q2_target", "actor_optimizer", "critic_optimizer")

    def state_dict(self) -> dict:
        """The actors, critics, targets, both optimizers, the replay and both random generators."""
        return {**{name: getattr(self, name).state_dict() for name in self._MODULES},
                "replay": self.replay.state_dict(), "rng": self.rng.bit_generator.state,
                "generator": self.generator.get_state(), "updates": self.updates, "env_steps": self.env_steps,
                "acting": self.acting.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        for name in self._MODULES:
            getattr(self, name).load_state_dict(state[name])
        self.replay.load_state_dict(state["replay"])
        self.rng.bit_generator.state = state["rng"]
        self.generator.set_state(state["generator"])
        self.updates, self.env_steps = int(state["updates"]), int(state["env_steps"])
        self.acting.load_state_dict(state.get("acting", {}))

    # --- what the criteria read (Alg. 2; interface.CriterionView) -------------------------------------
    def _states(self, states: np.ndarray) -> torch.Tensor:
        return to_device(states, self.device).float()

    def _outputs(self, net: nn.Module, states: torch.Tensor, layer: str) -> torch.Tensor:
        """[mean; log_std] of the actor's pre-tanh Gaussian (layer "policy"), or its last hidden layer.

        The authors' SAC code read the actor's last hidden layer, and for an MLP actor that is also the
        paper's "final hidden layer", so layer="encoder" and layer="hidden" give the same features.
        """
        with torch.inference_mode():
            if layer == POLICY_LAYER:
                return torch.cat(net(states), dim=-1)
            return net.features(states, layer)

    def action_vector(self, action) -> np.ndarray:
        """The action as it enters psi = [phi(x), a] and the [x; a] hash: the env action, float32 (act_dim,)."""
        vector = np.asarray(action, dtype=np.float32).reshape(-1)
        if vector.size != self.action_dim:
            raise ValueError(f"expected an action of {self.action_dim} numbers, got {vector.size}")
        return vector


def _build(config: SACConfig, env, *, total_steps: int, seed: int, device) -> SACAgent:
    return SACAgent(config, env.observation_space.shape, env.action_space.low, env.action_space.high,
                    seed=seed, device=device)


register(AgentSpec("sac", SACConfig, "continuous", _build))
