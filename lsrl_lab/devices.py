"""Where a run's networks live: `device="auto"` (CUDA when available, else CPU), "cpu", "cuda" or "cuda:N".

The networks, their optimizer state and the update run on the device; the replay stays in host memory
(the 1M-frame Atari replay needs no GPU memory) and each minibatch crosses in one pinned, non-blocking
copy (`to_device`). On CUDA, runs are made repeatable with `torch.use_deterministic_algorithms(True)` and
cuBLAS's fixed workspace (`make_deterministic`). A run on CPU and the same run on a GPU are not
bit-identical (different kernels round differently); two runs on the same device are. See
docs/cluster.md ("GPUs").
"""

from __future__ import annotations

import os
import re

import numpy as np
import torch

from .errors import LsrlError

__all__ = ["check_device", "resolve_device", "to_device", "make_deterministic", "describe"]

_SPEC = re.compile(r"^(auto|cpu|cuda(:\d+)?)$")


def check_device(spec) -> str:
    """The spec as a string, if it is one of auto, cpu, cuda, cuda:N (whether this machine has it or not)."""
    if isinstance(spec, torch.device):
        spec = str(spec)
    if not isinstance(spec, str) or not _SPEC.match(spec):
        raise LsrlError(f"unknown device {spec!r} (use auto, cpu, cuda or cuda:N, e.g. --device cpu)")
    return spec


def resolve_device(spec: str | torch.device = "auto") -> torch.device:
    """The torch.device a spec names; "auto" is CUDA when torch sees a GPU, else the CPU."""
    spec = check_device(spec)
    if spec == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(spec)
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise LsrlError(f"device {spec!r} asked for, but this torch ({torch.__version__}) sees no CUDA GPU "
                            f"(use --device cpu, or auto to take a GPU only where there is one)")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise LsrlError(f"device {spec!r} asked for, but only {torch.cuda.device_count()} GPU(s) are visible "
                            f"(use cuda:0 .. cuda:{torch.cuda.device_count() - 1})")
    return device


def to_device(array: np.ndarray, device: torch.device) -> torch.Tensor:
    """A host array as a tensor on `device`: shared memory on the CPU, one pinned non-blocking copy to a GPU."""
    tensor = torch.from_numpy(array)
    if device.type == "cpu":
        return tensor
    return tensor.pin_memory().to(device, non_blocking=True)


def make_deterministic(device: torch.device) -> None:
    """On CUDA: deterministic kernels and cuBLAS's fixed workspace, so the same seed repeats a run exactly.

    CUBLAS_WORKSPACE_CONFIG must be set before cuBLAS starts; an existing value is kept. On the CPU the
    library's kernels are already deterministic and nothing changes.
    """
    if device.type != "cuda":
        return
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.use_deterministic_algorithms(True)
    torch.backends.cudnn.benchmark = False


def describe(device: torch.device) -> str:
    """What a run's config.json records: "cpu", or "cuda:0 (NVIDIA H100 80GB HBM3)"."""
    if device.type != "cuda":
        return str(device)
    index = device.index if device.index is not None else torch.cuda.current_device()
    return f"cuda:{index} ({torch.cuda.get_device_name(index)})"
