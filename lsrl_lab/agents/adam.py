"""Adam on torch's fused kernel, without `torch.optim.Optimizer` (the agents' `fused_adam=True`).

`torch.optim.Optimizer` wraps its methods so that `torch.compile` leaves them alone, and the first call of any
of them imports `torch._dynamo`: 2-3.5 s of every fresh process that builds an agent (a run in a worker
process, a lesson's kernel, a CLI command; benchmarks/bench_startup.py measured 2.15 s on a 2-core Xeon), and
every step passes through that wrapper. `FusedAdam` makes the call that `torch.optim.Adam(fused=True)` makes,
and nothing else: the step counts go up by one (`torch._foreach_add_`), then one `torch._fused_adam_` over the
parameters that have a gradient, in the same order, with the same arguments. So every update is bit-identical
to torch's (tests/test_adam.py), and `state_dict` has torch's layout: a checkpoint written with either
optimizer resumes under the other.

Adam (Kingma & Ba 2015) without weight decay or AMSGrad, as the paper's Rainbow and SAC use it. The
unfused path (`fused_adam=False`) stays `torch.optim.Adam`.
"""

from __future__ import annotations

import torch


class FusedAdam:
    """Adam over `params` with torch's fused kernel (`torch._fused_adam_`; CPU and CUDA)."""

    def __init__(self, params, lr: float = 1e-3, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.params = list(params)
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        self.state: dict[int, dict[str, torch.Tensor]] = {}
        """By parameter index: the step count (a float32 scalar on the parameter's device, as torch's
        fused Adam keeps it), the first and second moments."""

    def zero_grad(self, set_to_none: bool = True) -> None:
        for p in self.params:
            if set_to_none:
                p.grad = None
            elif p.grad is not None:
                p.grad.detach_().zero_()

    @torch.no_grad()
    def step(self) -> None:
        """One Adam step of every parameter that has a gradient (torch's `Adam.step` with fused=True)."""
        groups: dict[tuple, tuple[list, ...]] = {}  # by (device, dtype), in parameter order, as torch groups
        for i, p in enumerate(self.params):
            if p.grad is None:
                continue
            s = self.state.get(i)
            if s is None:
                s = self.state[i] = {"step": torch.zeros((), dtype=torch.float32, device=p.device),
                                     "exp_avg": torch.zeros_like(p, memory_format=torch.preserve_format),
                                     "exp_avg_sq": torch.zeros_like(p, memory_format=torch.preserve_format)}
            lists = groups.setdefault((p.device, p.dtype), ([], [], [], [], []))
            for out, t in zip(lists, (p, p.grad, s["exp_avg"], s["exp_avg_sq"], s["step"])):
                out.append(t)
        for params, grads, exp_avgs, exp_avg_sqs, steps in groups.values():
            torch._foreach_add_(steps, 1)
            torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False, lr=self.lr,
                               beta1=self.betas[0], beta2=self.betas[1], weight_decay=0.0, eps=self.eps,
                               maximize=False, grad_scale=None, found_inf=None)

    def state_dict(self) -> dict:
        """torch.optim.Adam(fused=True)'s layout: per-index state and one parameter group."""
        group = {"lr": self.lr, "betas": self.betas, "eps": self.eps, "weight_decay": 0, "amsgrad": False,
                 "maximize": False, "foreach": None, "capturable": False, "differentiable": False, "fused": True,
                 "decoupled_weight_decay": False, "params": list(range(len(self.params)))}
        return {"state": {i: dict(s) for i, s in sorted(self.state.items())}, "param_groups": [group]}

    def load_state_dict(self, saved: dict) -> None:
        """Load a `state_dict` of this class or of torch.optim.Adam (one parameter group, the same
        parameters in the same order); the state is copied onto each parameter's device."""
        (group,) = saved["param_groups"]
        if len(group["params"]) != len(self.params):
            raise ValueError(f"the saved optimizer has {len(group['params'])} parameters, this one "
                             f"{len(self.params)}: it belongs to another network")
        if group.get("amsgrad") or group.get("weight_decay") or group.get("maximize"):
            raise ValueError("the saved optimizer uses AMSGrad, weight decay or maximize, which FusedAdam has not")
        self.lr, self.eps = float(group["lr"]), float(group["eps"])
        self.betas = (float(group["betas"][0]), float(group["betas"][1]))
        index = {key: i for i, key in enumerate(group["params"])}
        self.state = {}
        for key, s in saved["state"].items():
            p = self.params[index[key]]
            self.state[index[key]] = {
                "step": torch.as_tensor(s["step"], dtype=torch.float32).to(p.device).clone(),
                "exp_avg": torch.as_tensor(s["exp_avg"]).to(device=p.device, dtype=p.dtype).clone(),
                "exp_avg_sq": torch.as_tensor(s["exp_avg_sq"]).to(device=p.device, dtype=p.dtype).clone()}


def make_adam(params, lr: float, eps: float = 1e-8, fused: bool = True):
    """The agents' optimizer: `FusedAdam` when `fused`, else torch.optim.Adam (the foreach/for-loop path)."""
    return FusedAdam(params, lr=lr, eps=eps) if fused else torch.optim.Adam(params, lr=lr, eps=eps)
