"""The agents, each described once by its own module (docs/protocol.md §1): `rainbow` (discrete actions:
GYMIC, Atari) and `sac` (continuous actions: MuJoCo).

An `AgentSpec` names an agent's hyper-parameter dataclass (which has `learning_starts`, the env steps of
its warm-up: Config checks it against the budget and RSI's env-steps convention subtracts it), its
action kind (which criteria may compare it) and how to build it for an env; the agent itself implements
`lsrl_lab.interface.Agent`, whose `state_dict` / `load_state_dict` are what a checkpoint holds of it. A
new agent is one `register(AgentSpec(...))`; a domain names its agent (`lsrl_lab.domains.Domain.agent`).
The built-in agents' modules (and torch) are imported on first use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ..errors import LsrlError
from ..registry import Registry

__all__ = ["AgentSpec", "register", "unregister", "names", "get"]


@dataclass(frozen=True)
class AgentSpec:
    """How the library makes one kind of agent."""

    name: str
    """Its name in configs ("rainbow", "sac")."""
    config: type
    """Its hyper-parameter dataclass; it has a `learning_starts` field (env steps of the warm-up)."""
    action_kind: str
    """"discrete" or "continuous": the criteria check their parameters against it."""
    build: Callable[..., Any]
    """build(agent_config, env, *, total_steps, seed, device) -> an agent (lsrl_lab.interface.Agent)."""


_AGENTS = Registry("agent", AgentSpec, {"rainbow": "lsrl_lab.agents.rainbow", "sac": "lsrl_lab.agents.sac"})
unregister, names, get = _AGENTS.unregister, _AGENTS.names, _AGENTS.get


def register(spec: AgentSpec) -> AgentSpec:
    """File an agent under its name (a second, different one of that name is refused)."""
    if isinstance(spec, AgentSpec):
        if spec.action_kind not in ("discrete", "continuous"):
            raise LsrlError(f"agent {spec.name!r}: action_kind must be 'discrete' or 'continuous', "
                            f"got {spec.action_kind!r}")
        if "learning_starts" not in getattr(spec.config, "__dataclass_fields__", {}):
            raise LsrlError(f"agent {spec.name!r}: its config {spec.config.__name__} needs a learning_starts field")
    return _AGENTS.register(spec)
