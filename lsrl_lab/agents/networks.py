"""Networks of the agents: encoders that expose their features, and the dueling C51 head (App. B.1).

Encoders: a 2-layer MLP for GYMIC and the Nature CNN for Atari (docs/protocol.md §3). The feature
criterion (Sec. 4.3, Eq. 4) reads f(x) from an encoder: the paper names the "final hidden layer of the
Q-network"; the authors' code used the encoder output (Atari: the flattened 3136-d conv output).
`features(x, layer)` offers both: `layer="encoder"` (default, the code's choice) and `layer="hidden"`
(the dueling streams' hidden layer).
Taught in notebooks/01_low_switching_cost_rl, 02_gymic and 03_atari.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from ..interface import FEATURE_LAYERS, NETWORKS

ENCODERS = ("mlp", "nature_cnn")
PRECISIONS = ("fp32", "bf16")


def autocast(device: torch.device, precision: str):
    """bfloat16 autocast on `device` for precision "bf16"; a no-op context for "fp32"."""
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16")


class MLP(nn.Sequential):
    """Linear and ReLU layers in sequence, run as F.linear / torch.relu calls on the layers' own parameters:
    the same ops (bit for bit) as nn.Sequential's forward, without a module call per layer."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for m in self:
            x = F.linear(x, m.weight, m.bias) if isinstance(m, nn.Linear) else torch.relu(x)
        return x


def mlp(input_dim: int, hidden: int, layers: int, output_dim: int | None = None) -> MLP:
    """`layers` Linear + ReLU layers of `hidden` units, then an optional linear output layer."""
    dims = [input_dim] + [hidden] * layers
    body = [m for a, b in zip(dims, dims[1:]) for m in (nn.Linear(a, b), nn.ReLU())]
    return MLP(*body, *([nn.Linear(hidden, output_dim)] if output_dim is not None else []))


def pick_network(agent, network: str) -> nn.Module:
    """agent.deployed or agent.online by name, for `outputs` (interface.CriterionView)."""
    if network not in NETWORKS:
        raise ValueError(f"unknown network {network!r}; choose one of {NETWORKS}")
    return agent.deployed if network == "deployed" else agent.online


class MLPEncoder(nn.Module):
    """The GYMIC state encoder: flattened stack of 4 states (184-d) -> 2-layer MLP of 128 ReLU units."""

    def __init__(self, input_dim: int, hidden: int = 128, layers: int = 2):
        super().__init__()
        self.net = mlp(input_dim, hidden, layers)
        self.output_dim = hidden

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x.flatten(1).float())


class NatureCNN(nn.Module):
    """The Atari encoder of Mnih et al. (2015), as in App. B.1: 4 stacked 84x84 grey frames ->
    conv 32 8x8 stride 4 -> conv 64 4x4 stride 2 -> conv 64 3x3 stride 1, ReLUs, flattened to 3136.

    Frames arrive as uint8 in [0, 255] (the replay stores them so) and are scaled to [0, 1] here.
    The flattened conv output is what the feature criterion reads by default (protocol §2).
    """

    def __init__(self, in_channels: int = 4, frame_shape=(84, 84), channels_last: bool = False):
        super().__init__()
        self.channels_last = channels_last
        self.net = nn.Sequential(
            nn.Conv2d(in_channels, 32, 8, stride=4), nn.ReLU(),
            nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(),
            nn.Flatten())
        with torch.no_grad():
            self.output_dim = int(self.net(torch.zeros(1, in_channels, *frame_shape)).shape[1])  # 3136
        if channels_last:
            self.net.to(memory_format=torch.channels_last)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.float() * (1.0 / 255.0)
        return self.net(x.contiguous(memory_format=torch.channels_last) if self.channels_last else x)


def make_encoder(kind: str, obs_shape, hidden: int = 128, channels_last: bool = False) -> nn.Module:
    """The encoder a RainbowConfig names: "mlp" (GYMIC: flattened stack) or "nature_cnn" (Atari, optionally
    in channels-last layout)."""
    if kind == "mlp":
        n = 1
        for d in obs_shape:
            n *= int(d)
        return MLPEncoder(n, hidden)
    if kind == "nature_cnn":
        if len(obs_shape) != 3:
            raise ValueError(f"nature_cnn needs (stack, height, width) observations, got shape {tuple(obs_shape)}")
        return NatureCNN(obs_shape[0], obs_shape[1:], channels_last)
    raise ValueError(f"unknown encoder {kind!r}; choose one of {ENCODERS}")


class DuelingC51(nn.Module):
    """Dueling distributional Q-network: p(z | x, a) over `atoms` support points (Wang 2016; Bellemare 2017).

    Q(x, a) = sum_z z p(z | x, a), with logits = V(x) + A(x, a) - mean_a A(x, a) per atom.
    """

    def __init__(self, encoder: nn.Module, num_actions: int, atoms: int = 51, hidden: int = 128):
        super().__init__()
        self.encoder = encoder
        self.num_actions, self.atoms = num_actions, atoms
        self.value_hidden = nn.Linear(encoder.output_dim, hidden)
        self.advantage_hidden = nn.Linear(encoder.output_dim, hidden)
        self.value = nn.Linear(hidden, atoms)
        self.advantage = nn.Linear(hidden, num_actions * atoms)

    def _streams(self, f: torch.Tensor):
        vh, ah = self.value_hidden, self.advantage_hidden  # F.linear: nn.Linear's op without its module call
        return F.relu(F.linear(f, vh.weight, vh.bias)), F.relu(F.linear(f, ah.weight, ah.bias))

    def forward(self, x: torch.Tensor, log: bool = False) -> torch.Tensor:
        """(B, actions, atoms) probabilities (or log-probabilities with log=True)."""
        return self._head(*self._streams(self.encoder(x)), log)

    def with_features(self, x: torch.Tensor, layers) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """`forward(x)` and, from the same pass, `features(x, layer)` for each of `layers` that is a feature
        layer (agents/acting.py keeps them when the deployed network acts)."""
        f = self.encoder(x)
        hv, ha = self._streams(f)
        features = {"encoder": f, "hidden": torch.cat((hv, ha), dim=1)} if "hidden" in layers else {"encoder": f}
        return self._head(hv, ha), {k: v for k, v in features.items() if k in layers}

    def _head(self, hv: torch.Tensor, ha: torch.Tensor, log: bool = False) -> torch.Tensor:
        v = F.linear(hv, self.value.weight, self.value.bias).float().unsqueeze(1)  # .float(): bf16 autocast
        a = F.linear(ha, self.advantage.weight, self.advantage.bias).float()        # outputs; no-op in fp32
        a = a.view(-1, self.num_actions, self.atoms)
        logits = v + a - a.mean(dim=1, keepdim=True)
        return F.log_softmax(logits, dim=2) if log else F.softmax(logits, dim=2)

    def features(self, x: torch.Tensor, layer: str = "encoder") -> torch.Tensor:
        """f(x) for the feature criterion: the encoder output, or both dueling streams' hidden units."""
        f = self.encoder(x)
        if layer == "encoder":
            return f
        if layer == "hidden":
            return torch.cat(self._streams(f), dim=1)
        raise ValueError(f"unknown feature layer {layer!r}; choose one of {FEATURE_LAYERS}")
