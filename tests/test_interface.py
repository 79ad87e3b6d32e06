"""The agent-criterion boundary (lsrl_lab/interface.py; protocol §1-§2).

A plain DQN written from the two protocols alone (no import from lsrl_lab.agents) runs under every
criterion through the ordinary loop; the package's own agents satisfy the protocols; agents/ and
criteria/ import neither each other nor each other's helpers.
"""

import ast
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from lsrl_lab import criteria
from lsrl_lab.envs import make_env
from lsrl_lab.interface import FEATURE_LAYERS, POLICY_LAYER, Agent, CriterionView
from lsrl_lab.loop import run

PACKAGE = Path(__file__).resolve().parents[1] / "lsrl_lab"


class PlainDQN:
    """One-step Q-learning on an MLP, no target network, greedy acting: `interface.Agent` and nothing more."""

    action_kind = "discrete"
    action_dim = 1
    stack = 1
    frame_dtype = np.float32

    def __init__(self, obs_dim: int, num_actions: int, seed: int = 0, learning_starts: int = 100):
        torch.manual_seed(seed)
        self.obs_dim, self.learning_starts = obs_dim, learning_starts
        self.online = self._network(num_actions)
        self.deployed = self._network(num_actions)
        self.deployed.load_state_dict(self.online.state_dict())
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=1e-3)
        self.rng = np.random.default_rng(seed)
        self.memory: list = []
        self.updates = 0

    def _network(self, num_actions):
        return nn.ModuleDict({"encoder": nn.Sequential(nn.Flatten(), nn.Linear(self.obs_dim, 32), nn.ReLU()),
                              "head": nn.Linear(32, num_actions)})

    def _q(self, net, x):
        return net["head"](net["encoder"](torch.as_tensor(x, dtype=torch.float32)))

    def act(self, obs, deterministic=False):
        with torch.no_grad():
            return int(self._q(self.deployed, obs[None]).argmax())

    def observe(self, obs, action, reward, next_frame, h, terminated, truncated):
        self.memory.append((obs, action, reward, next_frame[None], terminated))

    def update(self, step):
        if step <= self.learning_starts or step % 4:
            return False
        batch = [self.memory[i] for i in self.rng.integers(0, len(self.memory), 32)]
        obs, action, reward, nxt, done = (torch.as_tensor(np.array(v)) for v in zip(*batch))
        with torch.no_grad():
            target = reward.float() + 0.99 * (1 - done.float()) * self._q(self.online, nxt).max(1).values
        q = self._q(self.online, obs)[torch.arange(32), action]
        loss = nn.functional.mse_loss(q, target)
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        self.updates += 1
        return True

    def deploy(self):
        self.deployed.load_state_dict(self.online.state_dict())

    def recent_states(self, batch_size, recent, rng):
        window = self.memory[-recent:]
        return torch.as_tensor(np.array([window[i][0] for i in rng.integers(0, len(window), batch_size)]))

    def outputs(self, network, states, layer):
        net = {"deployed": self.deployed, "online": self.online}[network]
        with torch.no_grad():
            return self._q(net, states) if layer == POLICY_LAYER else net["encoder"](states.float())

    def action_vector(self, action):
        return np.array([float(action)], dtype=np.float32)


SMALL = {"policy": dict(batch_size=32, recent=200), "feature": dict(batch_size=32, recent=200, sigma_f=0.999),
         "fix": dict(n=50)}


@pytest.mark.parametrize("name", criteria.available())
def test_an_agent_written_from_the_protocol_runs_under_every_criterion(name):
    env, eval_env = make_env("gymic"), make_env("gymic", evaluation=True)
    agent = PlainDQN(env.observation_space.shape[0], env.action_space.n)
    assert isinstance(agent, Agent) and isinstance(agent, CriterionView)
    out = run(agent, criteria.make(name, **SMALL.get(name, {})), env, eval_env, total_steps=600,
              eval_every=600, eval_episodes=2, seed=0)
    steps = np.asarray(out.switches.steps)
    assert out.updates == (600 - 100) // 4
    assert len(steps) > 0 and steps[0] > 100 and np.all(np.diff(steps) > 0)   # nothing before learning
    if name == "none":
        np.testing.assert_array_equal(steps, np.arange(104, 601, 4))            # one switch per update
    assert (len(out.switches.trace_steps) > 0) == (name not in ("none", "fix"))   # adaptive ones leave a trace


def test_the_package_agents_satisfy_the_protocols():
    from lsrl_lab.agents.rainbow import RainbowAgent, RainbowConfig
    from lsrl_lab.agents.sac import SACAgent, SACConfig
    rainbow = RainbowAgent(RainbowConfig(replay_capacity=100), (3,), num_actions=4, total_steps=10)
    sac = SACAgent(SACConfig(replay_capacity=200), (3,), -np.ones(2), np.ones(2))
    # the policy layer: Rainbow's expected Q per action; SAC's [mean; log_std] of its pre-tanh Gaussian
    for agent, kind, dim, policy_width in ((rainbow, "discrete", 1, 4), (sac, "continuous", 2, 4)):
        assert isinstance(agent, Agent) and agent.action_kind == kind and agent.action_dim == dim
        states = torch.zeros(5, agent.stack, 3)
        for layer in FEATURE_LAYERS:
            assert agent.outputs("online", states, layer).shape[0] == 5
        assert agent.outputs("deployed", states, POLICY_LAYER).shape == (5, policy_width)
        with pytest.raises(ValueError, match="network"):
            agent.outputs("target", states, POLICY_LAYER)


def _imports(folder: str) -> set[str]:
    """Every module a package folder imports, resolved to absolute names."""
    found = set()
    for path in (PACKAGE / folder).glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = "lsrl_lab" if node.level == 2 else f"lsrl_lab.{folder}" if node.level == 1 else ""
                found.add(f"{base}.{node.module}".strip(".") if node.module else base)
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
    return found


def test_agents_and_criteria_meet_only_at_the_interface():
    assert not {m for m in _imports("agents") if m.startswith("lsrl_lab.criteria")}
    assert not {m for m in _imports("criteria") if m.startswith("lsrl_lab.agents")}
    assert "lsrl_lab.interface" in _imports("agents") and "lsrl_lab.interface" in _imports("criteria")
