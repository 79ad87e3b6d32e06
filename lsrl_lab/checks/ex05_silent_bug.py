"""Exercise 5's checks (`exercises/ex05_silent_bug.py`, solved in `solutions/`), a silent-bug hunt: the
measurement (did the deployed network change?) and the fix (Alg. 1, line 7: theta_dep <- theta_onl as a copy),
each with its catalogue of known mistakes and its HUNT_HINTS."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from .engine import HUNT_HINTS, _as_bool, _catalogued, _difference, _name, _numpy, _Run, register_mistakes


def _tiny_nets(rng: np.random.Generator, cases: int):
    """Pairs of small, differently initialised networks (torch's global RNG is left untouched)."""
    kinds = ["mlp", "layernorm", "dueling-like", "batchnorm"]
    for i in range(cases):
        kind = kinds[i % len(kinds)]
        d_in, hidden, d_out = int(rng.integers(2, 9)), int(rng.integers(4, 17)), int(rng.integers(1, 6))
        nets = []
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(rng.integers(2 ** 31)))
            for _ in range(2):
                if kind == "mlp":
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.ReLU(), nn.Linear(hidden, d_out))
                elif kind == "layernorm":
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.LayerNorm(hidden), nn.ReLU(),
                                        nn.Linear(hidden, d_out))
                elif kind == "batchnorm":  # buffers (running statistics) as well as parameters
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.BatchNorm1d(hidden), nn.ReLU(),
                                        nn.Linear(hidden, d_out))
                else:
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                                        nn.ReLU(), nn.Linear(hidden, d_out))
                with torch.no_grad():  # give LayerNorm's affine parameters non-trivial values too
                    for p in net.parameters():
                        p.add_(0.1 * torch.randn_like(p))
                nets.append(net)
            with torch.no_grad():  # the online net has trained a little: its running statistics moved
                nets[1](torch.randn(32, d_in) * 2 + 1)
        yield f"{kind} {d_in}-{hidden}-{d_out}", d_in, nets[1], nets[0]


# --- section 1, the measurement: did the deployed network change? (Eq. 1 counts its changes) --------------

@_catalogued
def check_change_detector(snapshot, changed, cases: int = 8, seed=None) -> None:
    """`snapshot(net)` records a network's whole state; `changed(before, net)` says whether net differs from it.

    Tried on tiny networks: after nothing; after rebinding a parameter to an equal copy (no change); after
    in-place updates of the first layer, of the last bias and a tiny one (1e-6); and, for BatchNorm, after a
    training-mode forward pass, which moves only the running statistics (buffers).
    """
    run = _Run(f"change detector ({_name(snapshot)}, {_name(changed)})", seed)
    for desc, d_in, net, _ in _tiny_nets(run.rng, cases):
        params = list(net.parameters())
        steps = [("nothing done", False, lambda: None),
                 ("a parameter rebound to an equal copy (p.data = p.data.clone())", False,
                  lambda: setattr(params[0], "data", params[0].data.clone())),
                 ("the first layer's weights += 1, in place", True, lambda: params[0].add_(1.0)),
                 ("the last layer's bias += 1, in place", True, lambda: params[-1].add_(1.0)),
                 ("the first layer's weights += 1e-6, in place (a small update)", True, lambda: params[0].add_(1e-6))]
        if any(True for _ in net.buffers()):
            steps.append(("a training-mode forward pass (it moves BatchNorm's running statistics only)", True,
                          lambda: net(torch.randn(16, d_in) * 3)))
        for what, expected, act in steps:
            with run.case():
                what = f"{what}, on a {desc} network"
                before = run.call(snapshot, f"snapshot(net) before: {what}", net)
                with torch.no_grad():
                    act()
                got = _as_bool(run, what, run.call(changed, f"changed(before, net) after: {what}", before, net))
                if got != expected:
                    run.fail(f"changed(before, net) after: {what}", expected, got)
    run.passed()


register_mistakes(check_change_detector, ("snapshot", "changed"), {
    "a snapshot must copy the values (clone): a reference sees every later in-place change too":
        (lambda net: dict(net.state_dict()),
         lambda before, net: any(not torch.equal(t, net.state_dict()[k]) for k, t in before.items())),
    "compare values, not identities: an in-place update keeps the same tensor, and an equal copy is no change":
        (lambda net: [t.data_ptr() for t in net.state_dict().values()],
         lambda before, net: before != [t.data_ptr() for t in net.state_dict().values()]),
    "compare every tensor of the network, not only the first layer's":
        (lambda net: next(net.parameters()).detach().clone(),
         lambda before, net: not torch.equal(before, next(net.parameters()))),
    "an update can be tiny (a learning rate of 1e-4 times a small gradient): compare exactly (torch.equal), not "
    "within a tolerance":
        (lambda net: {k: t.clone() for k, t in net.state_dict().items()},
         lambda before, net: any(not torch.allclose(t.float(), net.state_dict()[k].float(), atol=1e-4)
                                 for k, t in before.items())),
    "the network's state includes its buffers (BatchNorm's running statistics): compare state_dict(), not only "
    "parameters()":
        (lambda net: [p.detach().clone() for p in net.parameters()],
         lambda before, net: any(not torch.equal(a, b) for a, b in zip(before, net.parameters()))),
})

HUNT_HINTS["check_change_detector"] = [
    "list what net.state_dict() holds for a network with BatchNorm: is it only the parameters?",
    "take your record, change the network in place, and look at your record again: did it move with the "
    "network? (t.data_ptr() says whether two tensors share memory)",
    "record every tensor of state_dict() with .detach().clone(), and compare with torch.equal, not a tolerance",
]


# --- section 3, the fix: theta_dep <- theta_onl, as a copy (Alg. 1, line 7) -------------------------------

def _snapshot(net: nn.Module) -> dict:
    return {name: t.detach().clone() for name, t in net.state_dict().items()}


def _differences(net: nn.Module, snapshot: dict) -> list[str]:
    now = net.state_dict()
    return [name for name, t in snapshot.items() if name not in now or not torch.equal(now[name], t)]


def _first_entry(got: nn.Module, online: nn.Module, name: str) -> str:
    """The first differing entry of one tensor of two networks, with both values."""
    ours, theirs = got.state_dict().get(name), online.state_dict()[name]
    if ours is None or ours.shape != theirs.shape:
        mine = "missing" if ours is None else f"shape {tuple(ours.shape)}"
        return f" ({name}: {mine}, online's {tuple(theirs.shape)})"
    want, have = _numpy(theirs).astype(np.float64), _numpy(ours).astype(np.float64)
    return _difference(want, have, 0, 0).replace("\n  first difference", f"; in {name}, the first")


def _sgd_step(net: nn.Module, optimizer, x) -> None:
    optimizer.zero_grad()
    net(x).pow(2).mean().backward()
    optimizer.step()


def _shared(a: nn.Module, b: nn.Module) -> list[str]:
    """Names of a's parameters and buffers that live in the same memory as one of b's."""
    theirs = {t.untyped_storage().data_ptr() for t in b.state_dict().values() if t.numel()}
    return [name for name, t in a.state_dict().items() if t.numel() and t.untyped_storage().data_ptr() in theirs]


@_catalogued
def check_silent_bug(deploy, cases: int = 6, seed=None) -> None:
    """`deploy(deployed, online)` sets theta_dep <- theta_onl as a copy and returns the deployed network.

    For tiny networks: after deploy the two compute the same thing; an optimiser step on the online
    network then leaves the deployed one unchanged (no shared tensors); a second deploy makes them
    equal again. Nothing is trained beyond one SGD step per network.
    """
    run = _Run(f"deploy ({_name(deploy)})", seed)
    for desc, d_in, online, deployed in _tiny_nets(run.rng, cases):
        with run.case():
            x = torch.as_tensor(run.rng.standard_normal((16, d_in)), dtype=torch.float32)
            optimizer = torch.optim.SGD(online.parameters(), lr=0.1)
            for round_ in (1, 2):
                what = f"deploy #{round_} for two {desc} networks"
                online_before = _snapshot(online)
                got = run.call(deploy, what, deployed, online)
                if not isinstance(got, nn.Module):
                    run.fail(what, "the deployed network (an nn.Module)", got,
                             why="return the network that acts from now on, normally `deployed` itself")
                if got is online:
                    run.fail(what, "a network distinct from online", "online itself",
                             why="deployed = online means the deployed policy follows every update of online")
                if _differences(online, online_before):
                    run.fail(what, "online left unchanged", f"online changed in {_differences(online, online_before)}",
                             why="deploy copies from online into deployed, not the other way round")
                mismatched = _differences(got, _snapshot(online))
                if mismatched:
                    buffers = {name for name, _ in got.named_buffers()}
                    run.fail(what, "deployed parameters and buffers equal to online's",
                             f"they differ in {mismatched}{_first_entry(got, online, mismatched[0])}",
                             why="only buffers differ: BatchNorm's running statistics are part of theta too"
                             if set(mismatched) <= buffers else
                             "theta_dep <- theta_onl must copy every parameter and buffer")
                with torch.no_grad():  # in eval mode, so that the forward pass moves no running statistics
                    got.eval(), online.eval()
                    ours = run.call(got, f"the deployed network's forward pass after {what}", x)
                    same = isinstance(ours, torch.Tensor) and ours.shape == online(x).shape \
                        and torch.allclose(ours, online(x))
                    got.train(), online.train()
                if not same:
                    run.fail(what, "the deployed network to compute what online computes", "different outputs")
                deployed, deployed_after = got, _snapshot(got)

                # The online net keeps learning: one SGD step, in place, as any optimiser does.
                what = f"an online update after deploy #{round_} for two {desc} networks"
                run.call(_sgd_step, what, online, optimizer, x)
                changed = _differences(deployed, deployed_after)
                if changed:
                    shared = _shared(deployed, online)
                    run.fail(what, "deployed unchanged until the next deploy", f"deployed changed in {changed}",
                             why=("deployed and online share the same tensors " + str(shared)) if shared else
                             "the deployed network must not follow the online updates")
                shared = _shared(deployed, online)
                if shared:
                    run.fail(what, "deployed and online in separate memory", f"shared tensors {shared}",
                             why="copy the values (e.g. tensor.copy_), do not rebind .data or reuse tensors")
    run.passed()


def _rebind_data(deployed, online):
    for d, o in zip(deployed.parameters(), online.parameters()):
        d.data = o.data
    return deployed


def _reversed_copy(deployed, online):
    with torch.no_grad():
        for d, o in zip(deployed.parameters(), online.parameters()):
            o.copy_(d)
    return deployed


def _weights_only(deployed, online):
    with torch.no_grad():
        for (name, d), o in zip(deployed.named_parameters(), online.parameters()):
            if name.endswith("weight") and d.dim() > 1:
                d.copy_(o)
    return deployed


def _copy_with_grad(deployed, online):
    for d, o in zip(deployed.parameters(), online.parameters()):
        d.copy_(o)
    return deployed


def _rebind_loop_variable(deployed, online):
    for d, o in zip(deployed.parameters(), online.parameters()):
        d = o.detach().clone()  # noqa: F841  (the mistake: the name is rebound, the tensor untouched)
    return deployed


def _params_only(deployed, online):
    with torch.no_grad():
        for d, o in zip(deployed.parameters(), online.parameters()):
            d.copy_(o)
    return deployed


register_mistakes(check_silent_bug, "deploy", {
    "partial fix: the parameters are copied, but not the buffers (BatchNorm's running statistics are part "
    "of theta too): copy the whole state_dict": _params_only,
    "returning online makes the deployed network the online one: it then follows every update":
        lambda deployed, online: online,
    "d.data = o.data rebinds the tensor, so the two networks share memory: copy the values, d.copy_(o)":
        _rebind_data,
    "deploy copies online into deployed (theta_dep <- theta_onl), not deployed into online":
        _reversed_copy,
    "copy every parameter: the biases (and LayerNorm's affine terms) too, not only the weight matrices":
        _weights_only,
    "copy_ into a parameter needs torch.no_grad(): the copy is not part of any gradient":
        _copy_with_grad,
    "nothing reached deployed (assigning to a loop variable, d = o.clone(), changes nothing): copy into its "
    "tensors, d.copy_(o)":
        _rebind_loop_variable,
})

HUNT_HINTS["check_silent_bug"] = [
    "after your deploy, take one optimiser step on online and compare deployed with what it was just before",
    "after a deploy, compare p.data_ptr() of each deployed parameter with online's: two networks that share "
    "their tensors are one network",
    "copy the values into the deployed network's own tensors, buffers included (t.copy_ under torch.no_grad(), "
    "or deployed.load_state_dict(online.state_dict()))",
]
