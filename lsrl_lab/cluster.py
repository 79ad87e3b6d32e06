"""Runs of a batch as Ray tasks: the `ray` executor of `compare` and `benchmark` (docs/cluster.md).

Each run is one task with declared resources: `num_cpus` = its torch threads, `num_gpus` when it uses
a GPU (a fraction lets several runs share one). A task whose worker dies (a lost node, a preempted or
killed process) is retried up to `max_retries` times, and the retry resumes from the run's newest
checkpoint; a task that raises is recorded as failed, never retried. Each task returns its RunResult
to the driver, which writes the run folder, so results need no shared filesystem; checkpoints are
written by the workers, so `checkpoint_dir` must be shared storage for a retry on another node to
resume (on one machine nothing is needed). Ray is an optional extra: pip install -e ".[cluster]".
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterator, Sequence

from .config import Config
from .errors import LsrlError

__all__ = ["import_ray", "connect", "run_tasks"]


def import_ray():
    """The ray module, or one line that names the extra to install."""
    try:
        import ray
    except ImportError:
        raise LsrlError('the ray executor needs Ray, an optional extra (pip install -e ".[cluster]", or '
                        'pip install "ray[default]"; or leave --executor out to use local processes)') from None
    return ray


@contextlib.contextmanager
def connect(address: str | None, num_cpus: int):
    """Ray as the caller has it: an initialised Ray is used as is; else connect to `address` ("auto": the
    cluster `ray start --head` runs on this machine), or start a local Ray of `num_cpus` for this call only."""
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    try:
        if address:
            ray.init(address=address)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False)
    except (ConnectionError, RuntimeError, ValueError) as e:
        where = f"the Ray cluster at {address!r}" if address else "a local Ray"
        raise LsrlError(f"cannot start or reach {where} ({type(e).__name__}: {e}); start one with "
                        f"`ray start --head` and pass --ray-address auto, or leave --ray-address out") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def _run_task(config: Config, execution, fault: str | None):
    """The body of one Ray task: train (resuming from the newest checkpoint if a previous try left one)."""
    from .runs import train
    from .testing import FAULT

    if fault:  # the driver's test hook (testing.LSRL_FAULT) travels with the task
        os.environ[FAULT] = fault
    else:
        os.environ.pop(FAULT, None)
    return train(config, None, execution=execution)


def run_tasks(configs: Sequence[Config], executions: Sequence, *, address: str | None = None, jobs: int = 2,
              gpus: float | None = None, max_retries: int = 3) -> Iterator[tuple[int, object, BaseException | None]]:
    """Train `configs` as Ray tasks, each with its `Execution` (its threads, device, checkpoint folder);
    yield (index, RunResult, None) or (index, None, error) as each ends.

    `gpus` is each task's num_gpus (default: 1 when the device names CUDA, else 0); a task that holds no GPU
    trains on the CPU even with device="auto". Ctrl-C cancels every task still running.
    """
    from tqdm.auto import tqdm

    if not configs:
        return
    from .execution import Execution
    from .testing import FAULT

    first = executions[0]
    device, threads = first.device, first.threads
    gpus = (1.0 if device.startswith("cuda") else 0.0) if gpus is None else float(gpus)
    task_device = device if gpus > 0 or device != "auto" else "cpu"
    fault = os.environ.get(FAULT)
    with connect(address, num_cpus=jobs * threads) as ray:
        task = ray.remote(_run_task).options(num_cpus=threads, num_gpus=gpus, max_retries=max_retries,
                                             retry_exceptions=False)
        refs = {task.remote(c, Execution.of(ex, progress=False, resume=True, overwrite=False, device=task_device,
                                            checkpoint_dir=None if ex.checkpoint_dir is None
                                            else str(Path(ex.checkpoint_dir).resolve())), fault): i
                for i, (c, ex) in enumerate(zip(configs, executions))}
        pending, failed = list(refs), 0
        with tqdm(total=len(refs), desc="runs (ray)", unit="run", disable=not first.progress) as bar:
            try:
                while pending:
                    done, pending = ray.wait(pending, num_returns=1)
                    i = refs[done[0]]
                    try:
                        result, error = ray.get(done[0]), None
                        last = f"{result.config.criterion}/seed{result.config.seed}: {result.summary()['sps']} SPS"
                    except ray.exceptions.RayTaskError as e:  # the run raised: its own exception
                        result, error, last = None, e.cause if e.cause is not None else e, "a run FAILED"
                    except ray.exceptions.RayError as e:  # its worker died more than max_retries times
                        result, error, last = None, e, "a run FAILED"
                    failed += error is not None
                    bar.set_postfix_str(f"queued or running {len(pending)}, failed {failed}; {last}")
                    bar.update(1)
                    yield i, result, error
            except (KeyboardInterrupt, GeneratorExit):
                for ref in pending:
                    ray.cancel(ref, force=True)
                raise
