"""Networks of the agents: encoders that expose their features, and the dueling C51 head (App. B.1).

The feature criterion (Sec. 4.3, Eq. 4) reads f(x) from an encoder: the paper names the "final hidden
layer of the Q-network"; the authors' code used the encoder output. `features(x, layer)` offers both:
`layer="encoder"` (default, the code's choice) and `layer="hidden"` (the dueling streams' hidden layer).
Taught in notebooks/01_low_switching_cost_rl and 02_gymic.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

FEATURE_LAYERS = ("encoder", "hidden")


class MLPEncoder(nn.Module):
    """The GYMIC state encoder: flattened stack of 4 states (184-d) -> 2-layer MLP of 128 ReLU units."""

    def __init__(self, input_dim: int, hidden: int = 128, layers: int = 2):
        super().__init__()
        dims = [input_dim] + [hidden] * layers
        self.net = nn.Sequential(*[m for a, b in zip(dims, dims[1:]) for m in (nn.Linear(a, b), nn.ReLU())])
        self.output_dim = hidden

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x.flatten(1))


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
        return F.relu(self.value_hidden(f)), F.relu(self.advantage_hidden(f))

    def forward(self, x: torch.Tensor, log: bool = False) -> torch.Tensor:
        """(B, actions, atoms) probabilities (or log-probabilities with log=True)."""
        hv, ha = self._streams(self.encoder(x))
        v = self.value(hv).unsqueeze(1)
        a = self.advantage(ha).view(-1, self.num_actions, self.atoms)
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
