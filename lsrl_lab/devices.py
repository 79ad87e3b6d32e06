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

__all__ = ["check_device", "resolve_device", "to_device", "make_deterministic", "describe", "keep_host_memory"]

HEAP_THRESHOLD = 32 << 20
"""Bytes below which freed host memory stays in the heap for reuse (`keep_host_memory`)."""
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # mallopt's parameter numbers (glibc malloc.h)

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


def keep_host_memory(threshold: int = HEAP_THRESHOLD) -> bool:
    """Let freed host memory below `threshold` bytes be reused instead of going back to the OS (glibc only).

    By default glibc serves every allocation above 128 KB with fresh pages from the kernel and unmaps them
    on free. A training step allocates dozens of tensors of that size (a GYMIC head output of 32 x 1275
    floats is 163 KB; a check's 512-state batch is 2.6 MB), so each may page-fault afresh; glibc's own
    adaptive threshold catches up only in part (benchmarks/bench_allocator.py measured the 512-state
    checks 1.1-1.6 times faster with the thresholds raised, the updates unchanged). Raising glibc's mmap and
    trim thresholds keeps those pages in the heap. The arithmetic is untouched, so runs stay
    bit-identical; the cost is up to `threshold` of freed memory the process keeps. LSRL_KEEP_HOST_MEMORY=0
    leaves glibc's defaults. Returns whether the thresholds were set (False off glibc, e.g. on macOS or
    Windows, where nothing changes).
    """
    if os.environ.get("LSRL_KEEP_HOST_MEMORY", "1") == "0":
        return False
    import ctypes
    import ctypes.util
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, int(threshold)) and mallopt(_M_TRIM_THRESHOLD, 8 * int(threshold)))
