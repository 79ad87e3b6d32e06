"""agents/adam.py: FusedAdam is torch.optim.Adam(fused=True) bit for bit, shares its checkpoint layout, and
spares a process the torch._dynamo import."""

import subprocess
import sys

import pytest
import torch

from lsrl_lab.agents.adam import FusedAdam, make_adam


def _net(seed=0):
    torch.manual_seed(seed)
    return torch.nn.Sequential(torch.nn.Linear(7, 16), torch.nn.ReLU(), torch.nn.Linear(16, 3))


def _train(net, opt, steps, frozen_at=None, seed=1):
    g = torch.Generator().manual_seed(seed)
    for t in range(steps):
        opt.zero_grad(set_to_none=True)
        loss = net(torch.randn(32, 7, generator=g)).pow(2).mean()
        loss.backward()
        if t == frozen_at:
            net[2].bias.grad = None   # a parameter without a gradient is skipped, its step count too
        opt.step()


@pytest.mark.parametrize("lr, eps", [(6.25e-5, 1.5e-4), (3e-4, 1e-8)])
def test_every_step_is_bit_identical_to_torch_fused_adam(lr, eps):
    ours, theirs = _net(), _net()
    _train(ours, FusedAdam(ours.parameters(), lr=lr, eps=eps), 25, frozen_at=3)
    _train(theirs, torch.optim.Adam(theirs.parameters(), lr=lr, eps=eps, fused=True), 25, frozen_at=3)
    for a, b in zip(ours.parameters(), theirs.parameters()):
        assert torch.equal(a, b)


@pytest.mark.parametrize("first, second", [(FusedAdam, torch.optim.Adam), (torch.optim.Adam, FusedAdam)])
def test_a_state_dict_resumes_under_the_other_optimizer(first, second):
    def make(cls, net):
        return cls(net.parameters(), lr=1e-3, eps=1e-6, **({"fused": True} if cls is torch.optim.Adam else {}))

    resumed, reference = _net(), _net()
    head = make(first, resumed)
    _train(resumed, head, 6)
    saved = head.state_dict()
    assert [set(s) for s in saved["state"].values()] == [{"step", "exp_avg", "exp_avg_sq"}] * 4
    tail = make(second, resumed)
    tail.load_state_dict(saved)
    _train(resumed, tail, 6, seed=2)
    straight = make(FusedAdam, reference)     # the same 12 steps without the hand-over
    _train(reference, straight, 6)
    _train(reference, straight, 6, seed=2)
    for a, b in zip(resumed.parameters(), reference.parameters()):
        assert torch.equal(a, b)


def test_a_state_dict_of_another_network_is_refused():
    opt = FusedAdam(_net().parameters())
    with pytest.raises(ValueError, match="another network"):
        opt.load_state_dict(FusedAdam(torch.nn.Linear(2, 2).parameters()).state_dict())


def test_the_unfused_path_is_torch_adam():
    assert isinstance(make_adam(_net().parameters(), 1e-3, fused=False), torch.optim.Adam)
    assert isinstance(make_adam(_net().parameters(), 1e-3), FusedAdam)


def test_training_an_agent_does_not_import_torch_dynamo():
    code = ("import sys, lsrl_lab; lsrl_lab.train(lsrl_lab.make_config('gymic', 'policy', preset='smoke', "
            "total_steps=600, learning_starts=300, eval_every=600, eval_episodes=1), progress=False); "
            "print('torch._dynamo' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "False"
