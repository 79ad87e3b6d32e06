"""Devices (lsrl_lab/devices.py): "auto" picks CUDA only where there is one, the replay stays in host memory,
the device is recorded with the run, and on a GPU the same seed gives the same run twice (skipped on CPU)."""

import json

import numpy as np
import pytest
import torch

import lsrl_lab
from conftest import assert_same_run
from lsrl_lab.devices import resolve_device, to_device
from lsrl_lab.errors import LsrlError

cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")


def test_auto_is_cuda_exactly_when_torch_sees_a_gpu():
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    assert resolve_device("cpu") == torch.device("cpu")


@pytest.mark.parametrize("spec", ["gpu", "cuda:x", "CPU", "", 0])
def test_unknown_device_names_are_refused(spec):
    with pytest.raises(LsrlError, match="unknown device"):
        resolve_device(spec)


def test_on_the_cpu_a_batch_is_not_copied():
    array = np.arange(6, dtype=np.float32)
    tensor = to_device(array, torch.device("cpu"))
    array[0] = 42.0
    assert tensor[0] == 42.0  # the replay's memory, shared


def test_the_device_is_recorded_with_the_run_and_the_agent_lives_there(tmp_path):
    cfg = lsrl_lab.make_config("gymic", "feature", preset="smoke")
    lsrl_lab.train(cfg, tmp_path / "run", progress=False, device="cpu")
    versions = json.loads((tmp_path / "run" / "config.json").read_text())["versions"]
    assert versions["device"] == "cpu"
    env = lsrl_lab.envs.make_env("mujoco:Hopper")
    agent = lsrl_lab.runs.build_agent(lsrl_lab.make_config("mujoco:Hopper", "none", preset="smoke"), env, "cpu")
    assert {p.device.type for p in agent.online.parameters()} == {"cpu"}
    assert agent.replay.state_dict()["frames"].__class__ is np.ndarray  # host memory, whatever the device


@cuda
@pytest.mark.parametrize("env", ["gymic", "mujoco:Hopper"])
def test_on_a_gpu_the_same_seed_gives_the_same_run(env):
    cfg = lsrl_lab.make_config(env, "feature", preset="smoke")
    first = lsrl_lab.train(cfg, progress=False, device="cuda")
    assert first.versions["device"].startswith("cuda:")
    assert_same_run(first, lsrl_lab.train(cfg, progress=False, device="cuda"))


@cuda
def test_a_gpu_checkpoint_resumes_to_the_same_run(tmp_path, monkeypatch):
    cfg = lsrl_lab.make_config("gymic", "policy", preset="smoke", checkpoint_every=500)
    reference = lsrl_lab.train(cfg, progress=False, device="cuda")
    monkeypatch.setenv("LSRL_FAULT", f"{lsrl_lab.runs.run_name(cfg)}@1200")
    with pytest.raises(RuntimeError, match="fault injected"):
        lsrl_lab.train(cfg, tmp_path / "run", progress=False, device="cuda")
    monkeypatch.delenv("LSRL_FAULT")
    assert_same_run(reference, lsrl_lab.train(cfg, tmp_path / "run", progress=False, device="cuda", resume=True))


def test_every_loop_keeps_freed_host_memory_where_glibc_allows(monkeypatch):
    """train raises glibc's mmap and trim thresholds once per run (devices.keep_host_memory, one of the
    process settings of execution.Execution); the environment variable opts out; off glibc nothing is set
    and False says so."""
    import platform

    from lsrl_lab import devices
    calls, keep_host_memory = [], devices.keep_host_memory
    monkeypatch.setattr(devices, "keep_host_memory", lambda: calls.append(1) or True)
    cfg = lsrl_lab.make_config("gymic", "none", preset="smoke", total_steps=300, learning_starts=100, eval_every=300,
                               eval_episodes=1)
    lsrl_lab.train(cfg, progress=False)
    assert calls == [1]
    monkeypatch.setenv("LSRL_KEEP_HOST_MEMORY", "0")
    assert keep_host_memory() is False
    monkeypatch.delenv("LSRL_KEEP_HOST_MEMORY")
    if platform.system() == "Linux" and platform.libc_ver()[0] == "glibc":
        assert keep_host_memory() is True


# Shorter than smoke, one evaluation episode, cut short on Pong and HalfCheetah (whose episodes last 1,000
# steps): a second torch thread shares the cores with the other test worker, which makes a smoke-length
# pair take minutes; a few forced Policy switches are enough here.
SHORT_THREAD_RUNS = {
    "gymic": dict(total_steps=800, eval_every=800, eval_episodes=1),
    "atari:Pong": dict(total_steps=360, eval_every=360, eval_episodes=1, eval_max_steps=50),
    "mujoco:HalfCheetah": dict(total_steps=700, learning_starts=500, eval_every=700, eval_episodes=1,
                               eval_max_steps=200),
}


@pytest.mark.parametrize("env", list(SHORT_THREAD_RUNS))
def test_two_torch_threads_give_the_same_run_as_one(env):
    """threads=2 is a pure speed option here (benchmarks/README.md: Pong's loop 1.6x faster): the
    kernels split rows, not sums, so every switch, statistic and return is bit-identical."""
    cfg = lsrl_lab.make_config(env, "policy", preset="smoke", **SHORT_THREAD_RUNS[env])
    one = lsrl_lab.train(cfg, progress=False, threads=1)
    two = lsrl_lab.train(cfg, progress=False, threads=2)
    assert len(one.switch_steps) > 0
    assert_same_run(one, two)


def test_numpy_blas_keeps_one_thread_whatever_torch_gets(monkeypatch):
    """threads=2 gives torch two threads and numpy's BLAS one: a second BLAS worker only spins on
    the loop's small products and steals a core from torch's threads."""
    from threadpoolctl import threadpool_info

    import lsrl_lab.runs as runs

    seen = []
    real = runs.run_loop

    def spy(*args, **kwargs):
        seen.append((torch.get_num_threads(), {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}))
        return real(*args, **kwargs)

    monkeypatch.setattr(runs, "run_loop", spy)
    cfg = lsrl_lab.make_config("gymic", "none", preset="smoke", total_steps=300, learning_starts=100, eval_every=300,
                               eval_episodes=1)
    lsrl_lab.train(cfg, progress=False, threads=2)
    if not seen[0][1]:
        pytest.skip("threadpoolctl sees no BLAS library in this numpy")
    assert seen == [(2, {1})]
