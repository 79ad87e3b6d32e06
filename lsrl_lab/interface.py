"""The boundary between agents and criteria: what the loop calls on an agent, what a criterion may read.

Agents (`agents/`) and criteria (`criteria/`) never import each other; they meet only here. An agent
implements `Agent` (which includes `CriterionView`); the loop hands it to the criterion as a
`CriterionView`, and a criterion reads nothing else. Criteria compute their statistics (action
mismatch, KL, cosine similarity) themselves from the raw outputs the view gives. A new agent is
written from these two protocols alone (tests/test_interface.py has a plain DQN that does).
See docs/protocol.md §1-§3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np
import torch

ActionKind = Literal["discrete", "continuous"]

NETWORKS = ("deployed", "online")
"""The two networks a criterion compares (Alg. 1): the one acting in the world and the one learning."""

FEATURE_LAYERS = ("encoder", "hidden")
"""Feature layers: "encoder" (the encoder output, the authors' choice) or "hidden" (the final hidden layer)."""

POLICY_LAYER = "policy"
"""The policy's raw output: expected Q per action (discrete), or [mean; log_std] of the pre-tanh Gaussian."""

LAYERS = (*FEATURE_LAYERS, POLICY_LAYER)


@dataclass(frozen=True)
class Draw:
    """States drawn from the replay together with the replay slots they came from: what `outputs` needs
    to answer the deployed side from what the deployed network computed when it acted on them."""

    states: torch.Tensor
    slots: np.ndarray


@runtime_checkable
class CriterionView(Protocol):
    """The read-only view of an agent a switching criterion may use (Alg. 2)."""

    action_kind: ActionKind
    """"discrete" (an action index) or "continuous" (a vector in the env's units)."""
    obs_dim: int
    """Length of the flattened (stacked) observation x that the criteria hash."""
    action_dim: int
    """Length of `action_vector(a)`: 1 for a discrete action index, d for a d-dimensional action."""

    def recent_states(self, batch_size: int, recent: int, rng: np.random.Generator) -> torch.Tensor:
        """`batch_size` stacked observations drawn uniformly (with rng) from the last `recent` transitions."""

    def outputs(self, network: str, states: torch.Tensor, layer: str) -> torch.Tensor:
        """(B, ...) raw output of network ("deployed" / "online") on states at `layer` (one of LAYERS), no grad."""

    def action_vector(self, action) -> np.ndarray:
        """The action as a float vector of length action_dim (psi = [phi(x), a]; the [x; a] hash)."""

    # Optional, read with `acting_record`: a view that can keep what its deployed network computed when it
    # acted (agents/acting.py) has remember_acting(layer, window) -> None (called at bind, before the run)
    # and recent_draw(batch_size, recent, rng) -> Draw (the very states recent_states would draw, with
    # their slots); its outputs("deployed", draw, layer) then serves the rows it holds. A view without
    # them is asked with plain tensors: the criterion recomputes the deployed side.


@runtime_checkable
class Agent(CriterionView, Protocol):
    """What the loop (Alg. 1) calls on an agent; only the deployed policy acts in the world."""

    stack: int
    """Env frames stacked into one observation."""
    frame_dtype: type
    """dtype of one env frame in the observation (float32, or uint8 for Atari)."""
    updates: int
    """Gradient updates of the online network so far (Eq. 1 counts a deployment only after one)."""

    def act(self, obs: np.ndarray, deterministic: bool = False):
        """a_k of the deployed policy on the stacked obs; deterministic=True for evaluation."""

    def observe(self, obs: np.ndarray, action, reward: float, next_frame: np.ndarray, h: int,
                terminated: bool, truncated: bool) -> None:
        """Store the transition taken at episode timestep h (next_frame: the env's new frame)."""

    def update(self, step: int) -> bool:
        """Learn on the agent's own schedule after env step `step` (1-based); whether it learned."""

    def deploy(self) -> None:
        """theta_dep <- theta_onl, in place."""

    # Optional, read with `agent_losses`: losses() -> dict[str, float], the latest update's losses by name,
    # the same names from the start (nan before the first update), under CleanRL's scalar names where they
    # exist. The run's metrics file (live.py) records them; an agent without it records none.


def acting_record(view) -> bool:
    """Whether the view can keep its deployed network's outputs from acting (the optional methods above)."""
    return callable(getattr(view, "remember_acting", None)) and callable(getattr(view, "recent_draw", None))


def agent_losses(agent) -> dict[str, float]:
    """The agent's latest losses if it reports any (the optional `losses()` of an Agent), else {}."""
    losses = getattr(agent, "losses", None)
    return losses() if callable(losses) else {}
