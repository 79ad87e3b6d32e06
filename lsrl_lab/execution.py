"""How a run is executed, as opposed to what it is (a `Config`): one object from `compare` to its executors
(in-process, the process pool, Ray tasks) to `train`, and the process settings a training process takes.

Nothing here changes a run's numbers: a fixed seed gives the same run at any `threads`, with or without a
progress bar, resumed or not (tests/test_devices.py, tests/test_checkpoints.py). See docs/checkpoints.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from dataclasses import dataclass
from typing import Any

from .errors import LsrlError, is_count, require

__all__ = ["Execution"]


@dataclass(frozen=True)
class Execution:
    """How runs are executed; `train(config, run_dir, threads=2)` and `Execution(threads=2)` say the same."""

    progress: Any = True
    """Show a progress bar (or a tqdm-like object the loop advances, with `n`, `update` and `set_postfix`:
    a batch's shared counter)."""
    threads: int = 1
    """torch's intra-op threads per run (1 is fastest for these small networks and leaves a core per
    parallel run; give jobs x threads <= the cores)."""
    device: str = "auto"
    """Where the networks live: "auto" (CUDA when available, else the CPU), "cpu", "cuda", "cuda:1" (devices.py)."""
    deterministic: bool = True
    """On CUDA, deterministic kernels (the CPU's are already)."""
    resume: bool = False
    """Keep a finished run folder and continue an unfinished run from its newest checkpoint."""
    overwrite: bool = False
    """Train again, replacing an existing run folder and its checkpoints."""
    checkpoint_dir: str | os.PathLike | None = None
    """Where the run's checkpoints go (default: <run folder's parent>/.checkpoints/<run name>)."""
    keep_checkpoint: bool = False
    """Keep the final checkpoint once the run folder is written."""
    tensorboard: bool = False
    """Write TensorBoard event files beside the streamed metrics.csv (the tensorboard extra)."""

    def __post_init__(self):
        require(is_count(self.threads), f"threads must be >= 1, got {self.threads!r} (torch threads per run, "
                                        f"e.g. --threads 2)")

    @classmethod
    def of(cls, execution: Execution | None = None, **options) -> Execution:
        """`execution` with `options` (its field names) replaced; a misspelt option is one clear error."""
        unknown = sorted(set(options) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise LsrlError(f"unknown execution option {', '.join(map(repr, unknown))} (options: "
                            f"{', '.join(f.name for f in dataclasses.fields(cls))})")
        return dataclasses.replace(execution or cls(), **options)

    @contextlib.contextmanager
    def process_settings(self, device):
        """The training process's settings, all here: torch's threads, deterministic kernels on CUDA,
        numpy's BLAS held to one thread, freed host memory kept for reuse (devices.keep_host_memory)."""
        import torch
        from threadpoolctl import threadpool_limits

        from . import devices

        torch.set_num_threads(self.threads)
        if self.deterministic:
            devices.make_deterministic(device)
        devices.keep_host_memory()  # every step's tensors reuse heap pages instead of page-faulting
        # numpy's BLAS (hashes, eigenvalues) keeps one thread whatever torch gets: on these small products
        # its worker threads only spin, and steal the cores of torch's threads (a 2-thread Pong run under
        # Visitation ran at 12 agent steps/s, a third of its CPU time in the kernel) or of a parallel run
        with threadpool_limits(limits=1, user_api="blas"):
            yield
