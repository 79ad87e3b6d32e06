"""Batches that stop and isolate cleanly (lsrl_lab.batch.compare, `lsrl-lab compare --jobs 2`).

Ctrl-C stops the queue at once (exit 130, one line naming what finished and --resume); killing the
parent leaves no worker training on; a run that raises is recorded and the others finish (exit 1);
load_runs skips a corrupt folder only when asked.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import lsrl_lab
from lsrl_lab.errors import LsrlError
from lsrl_lab.runs import save_run

LONG = ["--set", "total_steps=40000", "checkpoint_every=500"]   # runs that last far longer than the test


def _compare(out, *extra, env=None):
    argv = [sys.executable, "-m", "lsrl_lab.cli", "compare", "--env", "gymic", "--criteria", "none,fix,feature",
            "--seeds", "0", "1", "--preset", "smoke", "--jobs", "2", "--out", str(out), *extra]
    # a shell without job control starts background commands with SIGINT ignored, and Python then keeps
    # it ignored: give the batch the default handler, as a terminal would
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _children(pid: int) -> set[int]:
    found = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        found |= {int(c) for c in (task / "children").read_text().split()}
    return found


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"   # a zombie trains nothing


def _wait_for_training(out: Path, proc) -> None:
    deadline = time.time() + 90
    while not list(out.glob(".checkpoints/*/ckpt-*.npz")) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert proc.poll() is None, proc.stderr.read()


pytestmark = pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")


def test_ctrl_c_stops_the_whole_batch_at_once(tmp_path):
    proc = _compare(tmp_path, *LONG)
    _wait_for_training(tmp_path, proc)
    workers = _children(proc.pid)
    start = time.time()
    os.kill(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=15) == 130 and time.time() - start < 10
    err = proc.stderr.read()
    assert "interrupted; 0 of 6 runs finished" in err and "--resume" in err
    time.sleep(1)
    assert not [w for w in workers if _running(w)]
    assert list(tmp_path.glob(".checkpoints/*/ckpt-*.npz"))          # the running runs' last checkpoints are kept
    assert not [p for p in tmp_path.iterdir() if not p.name.startswith(".")]   # queued runs never started


def test_killing_the_parent_leaves_no_worker_training(tmp_path):
    proc = _compare(tmp_path, *LONG)
    _wait_for_training(tmp_path, proc)
    workers = _children(proc.pid)
    assert workers
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    time.sleep(10)
    assert not [w for w in workers if _running(w)]


def test_a_failing_run_is_recorded_and_the_others_finish(tmp_path):
    proc = _compare(tmp_path, "--set", "total_steps=1000", "learning_starts=200",
                    env={"LSRL_FAULT": "gymic-fix-smoke-seed1@600"})
    assert proc.wait(timeout=300) == 1
    out, err = proc.stdout.read(), proc.stderr.read()
    assert "FAILED gymic/fix/seed1: RuntimeError: fault injected" in err
    (record,) = tmp_path.glob("*.failed.json")
    failure = json.loads(record.read_text())
    assert (failure["env"], failure["criterion"], failure["seed"]) == ("gymic", "fix", 1)
    assert "Traceback" in failure["traceback"] and "fault injected" in failure["traceback"]
    assert len(lsrl_lab.load_runs(tmp_path)) == 5                    # every other run finished
    assert "feature" in out and "fix" in out and (tmp_path / "comparison.png").is_file()   # table of the rest


def test_load_runs_skips_a_corrupt_run_only_when_asked(tmp_path):
    cfg = lsrl_lab.make_config("gymic", "fix", preset="smoke", total_steps=600, learning_starts=200)
    result = lsrl_lab.train(cfg, progress=False)
    save_run(result, tmp_path / "good")
    bad = save_run(result, tmp_path / "bad")
    (bad / "switches.csv").write_text("garbage")
    with pytest.raises(LsrlError, match="run folder .*bad"):
        lsrl_lab.load_runs(tmp_path)
    with pytest.warns(RuntimeWarning, match="skipped: run folder .*bad"):
        assert len(lsrl_lab.load_runs(tmp_path, strict=False)) == 1


def test_threads_reach_every_run_and_bad_counts_are_refused(tmp_path, monkeypatch):
    """--threads is each run's torch threads (a speed option: test_devices pins that a run is the same at
    1 and 2); compare hands it to every train call, and refuses a bad count before any run starts."""
    import lsrl_lab.batch as batch

    seen = []
    real_train = batch.train
    monkeypatch.setattr(batch, "train", lambda *a, **k: seen.append(k["execution"].threads) or real_train(*a, **k))
    cfgs = [lsrl_lab.make_config("gymic", c, preset="smoke", total_steps=200, learning_starts=100, eval_every=200,
                                 eval_episodes=1) for c in ("none", "fix")]
    batch.compare(cfgs, tmp_path / "two", jobs=1, threads=2, progress=False)
    assert seen == [2, 2]
    with pytest.raises(LsrlError, match="threads must be >= 1"):
        batch.compare(cfgs, tmp_path / "bad", jobs=1, threads=0, progress=False)
    assert seen == [2, 2] and not (tmp_path / "bad").exists()
