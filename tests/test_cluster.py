"""The Ray executor on a local Ray cluster (docs/cluster.md): the same run folders as the local process pool,
a killed worker retried from its checkpoint to a bit-identical run, a run that raises recorded as failed
(and not retried) while the others finish, and `benchmark --executor ray` giving the local executor's row."""

import json

import pytest

import lsrl_lab
from conftest import assert_same_run
from lsrl_lab.batch import RunsFailed
from lsrl_lab.cli import main
from lsrl_lab.runs import load_run, run_name

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("cluster")

ray = pytest.importorskip("ray")


def smoke(criterion, **overrides):
    return lsrl_lab.make_config("gymic", criterion, preset="smoke", **overrides)


def test_a_local_ray_is_started_for_the_call_and_stopped_after_it(tmp_path):
    assert not ray.is_initialized()
    (result,) = lsrl_lab.compare([smoke("fix")], tmp_path, jobs=1, progress=False, executor="ray")
    assert not ray.is_initialized()
    assert_same_run(result, load_run(tmp_path / run_name(smoke("fix"))))  # the driver wrote the folder


@pytest.fixture(scope="module")
def local_cluster():
    """A 2-CPU Ray for this module's tests (compare uses an initialised Ray as it is and leaves it running)."""
    ray.init(num_cpus=2, include_dashboard=False)
    yield
    ray.shutdown()


def test_ray_gives_the_same_run_folders_as_local_processes(local_cluster, tmp_path):
    configs = [smoke("feature"), smoke("visitation")]
    on_ray = lsrl_lab.compare(configs, tmp_path / "ray", jobs=2, progress=False, executor="ray")
    local = lsrl_lab.compare(configs, tmp_path / "local", jobs=1, progress=False)
    for c, a, b in zip(configs, on_ray, local):
        assert_same_run(a, b)
        folder_a, folder_b = (load_run(tmp_path / where / run_name(c)) for where in ("ray", "local"))
        assert_same_run(folder_a, folder_b)
        summary = [json.loads((tmp_path / w / run_name(c) / "summary.json").read_text()) for w in ("ray", "local")]
        for s in summary:
            del s["wall_time_s"], s["sps"]
        assert summary[0] == summary[1]


def test_a_killed_worker_is_retried_and_resumes_from_its_checkpoint(local_cluster, tmp_path, monkeypatch):
    cfg = smoke("feature", checkpoint_every=500)
    reference = lsrl_lab.train(cfg, progress=False)
    # the worker SIGKILLs itself after 1,200 of its own env steps: a restart from step 0 would die again,
    # so only a retry that resumes from the step-1,000 checkpoint can finish
    monkeypatch.setenv("LSRL_FAULT", f"{run_name(cfg)}@1200:kill")
    with pytest.raises(RunsFailed, match="1 of 1 runs failed"):  # the kill is real: no retry, no run
        lsrl_lab.compare([cfg], tmp_path / "no-retry", progress=False, executor="ray", max_retries=0)
    (resumed,) = lsrl_lab.compare([cfg], tmp_path / "retried", progress=False, executor="ray", max_retries=2)
    assert_same_run(reference, resumed)
    assert resumed.updates == reference.updates
    assert not list((tmp_path / "retried" / ".checkpoints").rglob("*.npz"))  # cleared once the run finished


def test_a_run_that_raises_is_recorded_failed_and_the_others_finish(local_cluster, tmp_path, monkeypatch):
    configs = [smoke("none", checkpoint_every=1000), smoke("fix", checkpoint_every=1000)]
    # raises after 1,200 env steps of its own; a retry would resume from step 1,000 and finish, so the
    # failure also shows that an exception is not retried
    monkeypatch.setenv("LSRL_FAULT", f"{run_name(configs[1])}@1200")
    with pytest.raises(RunsFailed) as e:
        lsrl_lab.compare(configs, tmp_path, jobs=2, progress=False, executor="ray")
    assert e.value.results[0] is not None and e.value.results[1] is None
    record = json.loads((tmp_path / f"{run_name(configs[1])}.failed.json").read_text())
    assert record["error"].startswith("RuntimeError: fault injected by LSRL_FAULT at env step 1200")
    assert (tmp_path / run_name(configs[0]) / "summary.json").is_file()
    assert not (tmp_path / run_name(configs[1])).exists()


def test_benchmark_on_ray_gives_the_local_executors_rsi_row(local_cluster, tmp_path, capsys):
    # None (RSI's reference) and one criterion: the row is the point, not the six criteria
    argv = ["benchmark", "--domain", "gymic", "--preset", "smoke", "--seeds", "0", "--criteria", "none,feature"]
    assert main(argv + ["--executor", "ray", "--out", str(tmp_path / "ray")]) == 0
    assert main(argv + ["--jobs", "1", "--out", str(tmp_path / "local")]) == 0
    on_ray, local = ((tmp_path / w / "rsi_table.txt").read_text() for w in ("ray", "local"))
    assert on_ray == local and "feature" in on_ray
