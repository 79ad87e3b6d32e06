"""Checkpoint and resume inside a run (lsrl_lab/checkpoint.py, loop.snapshot / restore; docs/checkpoints.md).

The contract: a run killed with SIGKILL at an arbitrary step (a subprocess, killed by its PID once it has
written a checkpoint) and resumed ends bit-identical to an uninterrupted run of the same seed: switch
log, evaluation curve, training returns, trace and final network weights; for GYMIC under none, feature,
visitation and info, and for Pong and Hopper under info.
"""

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
import torch

import lsrl_lab
from conftest import assert_same_run
from lsrl_lab import checkpoint
from lsrl_lab.checkpoint import CheckpointError, Checkpoints
from lsrl_lab.errors import LsrlError
from lsrl_lab.runs import checkpoint_folder, run_name

# smoke budgets, shortened where a run is slow; a checkpoint every `every` env steps
DOMAINS = {
    "gymic": dict(env="gymic", every=300, extra={}),
    "atari": dict(env="atari:Pong", every=100, extra=dict(total_steps=400)),
    "mujoco": dict(env="mujoco:Hopper", every=150, extra=dict(total_steps=1_000)),
}


def _config(domain, criterion):
    d = DOMAINS[domain]
    return lsrl_lab.make_config(d["env"], criterion, preset="smoke", checkpoint_every=d["every"], **d["extra"])


def _final_state(run_dir):
    (path,) = checkpoint_folder(run_dir).glob("ckpt-*.npz")
    return checkpoint.load(path)[0]


def _same_tensors(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


def _kill_after_a_checkpoint(config, run_dir, seconds_after: float):
    """Train in a subprocess and SIGKILL it `seconds_after` its first checkpoint appears."""
    args = [sys.executable, "-c", "import sys, lsrl_lab, json; "
            "cfg = lsrl_lab.Config.from_dict(json.loads(sys.argv[1])); "
            "lsrl_lab.train(cfg, sys.argv[2], progress=False)",
            __import__("json").dumps(config.to_dict()), str(run_dir)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=run_dir.parent)
    folder, deadline = checkpoint_folder(run_dir), time.time() + 120
    while not list(folder.glob("ckpt-*.npz")) and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(seconds_after)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    return proc.returncode


# Every criterion on GYMIC (a criterion's state lives behind the interface and is the same on every
# domain); on Pong and Hopper the agent's whole state, with Info, whose forms there keep per-bucket
# references of their own (docs/deviations.md).
KILL_CASES = [("gymic", c) for c in ("none", "feature", "visitation", "info")] + [("atari", "info"), ("mujoco", "info")]


@pytest.mark.parametrize("domain, criterion", KILL_CASES)
def test_sigkill_then_resume_is_bit_identical(domain, criterion, tmp_path):
    config = _config(domain, criterion)
    reference = lsrl_lab.train(config, tmp_path / "ref", progress=False, keep_checkpoint=True)
    rng = np.random.default_rng(abs(hash((domain, criterion))) % 2**32)
    rc = _kill_after_a_checkpoint(config, tmp_path / "run", float(rng.uniform(0.0, 0.4)))
    assert rc == -signal.SIGKILL, "the run finished before it could be killed: lengthen it"
    assert not (tmp_path / "run").exists() and list(checkpoint_folder(tmp_path / "run").glob("ckpt-*.npz"))
    resumed = lsrl_lab.train(config, tmp_path / "run", progress=False, resume=True, keep_checkpoint=True)
    assert_same_run(reference, resumed)
    assert resumed.updates == reference.updates
    a, b = _final_state(tmp_path / "ref"), _final_state(tmp_path / "run")
    for net in ("online", "deployed"):
        _same_tensors(a["agent"][net], b["agent"][net])


# --- the file format and its failure modes ---------------------------------------------------------------

def test_round_trip_keeps_types_and_bits(tmp_path):
    state = {"ints": {3: 1.5, 7: float("inf")}, "pair": (1, "a"), "big": 2**127 + 5, "nan": float("nan"),
             "array": np.arange(6, dtype=np.uint8).reshape(2, 3), "tensor": torch.tensor([0.1, -2.0]),
             "bytes": b"\x00\xffALE", "nested": [{"step": torch.tensor(3.0)}, None, True]}
    checkpoint.save(tmp_path / "c.npz", state, {"step": 1})
    back, meta = checkpoint.load(tmp_path / "c.npz")
    assert meta["step"] == 1 and back["ints"] == {3: 1.5, 7: float("inf")} and back["pair"] == (1, "a")
    assert back["big"] == 2**127 + 5 and math.isnan(back["nan"]) and back["bytes"] == b"\x00\xffALE"
    assert back["array"].dtype == np.uint8 and np.array_equal(back["array"], state["array"])
    assert torch.equal(back["tensor"], state["tensor"]) and torch.equal(back["nested"][0]["step"], torch.tensor(3.0))
    assert back["nested"][1:] == [None, True]
    with pytest.raises(TypeError, match="cannot checkpoint a object"):
        checkpoint.save(tmp_path / "d.npz", {"x": object()}, {})


def _two_checkpoints(tmp_path):
    ck = Checkpoints(tmp_path / "ck", every=10, config={"a": 1})
    ck.save(10, {"v": 1})
    first = ck.files()[0]
    saved = first.read_bytes()
    ck.save(20, {"v": 2})
    assert [p.name for p in ck.files()] == ["ckpt-000000000020.npz"]   # the older one goes once the new is complete
    first.write_bytes(saved)                                           # as if a crash had kept it
    return ck


def test_a_corrupt_newest_checkpoint_falls_back_to_the_previous(tmp_path):
    ck = _two_checkpoints(tmp_path)
    newest = ck.files()[0]
    newest.write_bytes(newest.read_bytes()[:100])                      # truncated
    with pytest.warns(RuntimeWarning, match=f"checkpoint {newest} is corrupt or truncated"):
        assert ck.latest() == (10, {"v": 1})


def test_only_a_corrupt_checkpoint_is_one_clear_error(tmp_path):
    ck = Checkpoints(tmp_path / "ck", every=10, config={"a": 1})
    path = ck.save(10, {"v": 1})
    path.write_bytes(b"garbage")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(CheckpointError, match=f"checkpoint {path} is corrupt"):
            ck.latest()


def test_a_checkpoint_of_another_config_is_refused(tmp_path):
    Checkpoints(tmp_path / "ck", every=10, config={"a": 1}).save(10, {"v": 1})
    with pytest.raises(CheckpointError, match="another config"):
        Checkpoints(tmp_path / "ck", every=10, config={"a": 2}).latest()


def test_a_partial_write_is_never_read(tmp_path):
    ck = Checkpoints(tmp_path / "ck", every=10, config={})
    ck.save(10, {"v": 1})
    (ck.folder / "ckpt-000000000020.npz.partial").write_bytes(b"half")
    assert ck.latest() == (10, {"v": 1})
    ck.clear()
    assert not ck.folder.exists()


# --- train(): resume, overwrite, cleanup ----------------------------------------------------------------

def test_checkpoints_are_removed_when_the_run_is_written(tmp_path):
    cfg = lsrl_lab.make_config("gymic", "fix", preset="smoke", total_steps=600, learning_starts=200,
                               checkpoint_every=200)
    lsrl_lab.train(cfg, tmp_path / "run", progress=False)
    assert (tmp_path / "run" / "summary.json").is_file() and not checkpoint_folder(tmp_path / "run").exists()


def test_an_existing_run_is_never_replaced_silently(tmp_path):
    cfg = lsrl_lab.make_config("gymic", "fix", preset="smoke", total_steps=600, learning_starts=200)
    first = lsrl_lab.train(cfg, tmp_path / "run", progress=False)
    with pytest.raises(LsrlError, match="exists already.*--resume.*--overwrite"):
        lsrl_lab.train(cfg, tmp_path / "run", progress=False)
    kept = lsrl_lab.train(cfg, tmp_path / "run", progress=False, resume=True)     # loaded, not retrained
    assert kept.wall_time == pytest.approx(first.wall_time, abs=0.01)
    again = lsrl_lab.train(cfg, tmp_path / "run", progress=False, overwrite=True)
    assert_same_run(first, again)


def _crash_at(cfg, run_dir, step: int) -> None:
    """Train cfg into run_dir and let it die at env step `step` (testing.LSRL_FAULT), leaving its checkpoints."""
    os.environ["LSRL_FAULT"] = f"{run_name(cfg)}@{step}"
    try:
        with pytest.raises(RuntimeError, match="fault injected"):
            lsrl_lab.train(cfg, run_dir, progress=False)
    finally:
        del os.environ["LSRL_FAULT"]


def test_resume_refuses_a_checkpoint_of_other_settings(tmp_path):
    cfg = lsrl_lab.make_config("gymic", "fix", preset="smoke", checkpoint_every=300)
    run_dir = tmp_path / run_name(cfg)
    _crash_at(cfg, run_dir, 700)
    other = lsrl_lab.make_config("gymic", "fix", preset="smoke", checkpoint_every=300, n=50)
    with pytest.raises(LsrlError, match="another config"):
        lsrl_lab.train(other, run_dir, progress=False, resume=True, checkpoint_dir=checkpoint_folder(run_dir))


def test_a_run_resumes_under_another_checkpoint_cadence(tmp_path):
    """The cadence is how a run is saved, not what it is: the same folder name, its checkpoint accepted, the
    resumed run equal to an uninterrupted one (e.g. a benchmark's run continued by `lsrl-lab run --resume`
    with its own --set checkpoint_every)."""
    cfg = lsrl_lab.make_config("gymic", "fix", preset="smoke", checkpoint_every=300)
    later = lsrl_lab.make_config("gymic", "fix", preset="smoke", checkpoint_every=500)
    assert later == cfg and run_name(later) == run_name(cfg) == "gymic-fix-smoke-seed0"
    reference = lsrl_lab.train(cfg, progress=False)
    run_dir = tmp_path / run_name(cfg)
    _crash_at(cfg, run_dir, 700)
    resumed = lsrl_lab.train(later, run_dir, progress=False, resume=True)
    assert_same_run(reference, resumed)
    assert lsrl_lab.runs.finished_run(cfg, run_dir) is not None  # and the finished folder is this config's


def test_a_checkpoint_from_before_a_field_was_added_resumes_at_that_fields_default(tmp_path):
    """A Rainbow field added to the library since the checkpoint was written (here `precision`, at its
    default) does not make it "another config": it is read back as a run folder's config.json is, and
    the resumed run equals an uninterrupted one. A stored value other than the default still refuses."""
    cfg = lsrl_lab.make_config("gymic", "fix", preset="smoke", checkpoint_every=300)
    reference = lsrl_lab.train(cfg, progress=False)
    run_dir = tmp_path / run_name(cfg)
    _crash_at(cfg, run_dir, 700)
    (path,) = Checkpoints(checkpoint_folder(run_dir), 300, cfg.to_dict()).files()
    state, meta = checkpoint.load(path)
    del meta["config"]["agent"]["precision"]                          # as an older library wrote it
    checkpoint.save(path, state, meta)
    resumed = lsrl_lab.train(cfg, run_dir, progress=False, resume=True)
    assert_same_run(reference, resumed)
    meta["config"]["agent"]["precision"] = "bf16"
    path.parent.mkdir(parents=True)                                   # the finished run removed its folder
    checkpoint.save(path, state, meta)
    with pytest.raises(LsrlError, match="another config"):
        lsrl_lab.train(cfg, tmp_path / "again", progress=False, resume=True, checkpoint_dir=checkpoint_folder(run_dir))


def test_compare_resume_continues_an_unfinished_run_from_its_checkpoint(tmp_path):
    from lsrl_lab.batch import RunsFailed
    configs = [lsrl_lab.make_config("gymic", c, preset="smoke", checkpoint_every=300) for c in ("none", "fix")]
    reference = lsrl_lab.train(configs[1], progress=False)
    os.environ["LSRL_FAULT"] = f"{run_name(configs[1])}@1000"
    try:
        with pytest.raises(RunsFailed) as e:
            lsrl_lab.compare(configs, tmp_path, progress=False)
    finally:
        del os.environ["LSRL_FAULT"]
    assert e.value.results[0] is not None and e.value.results[1] is None
    assert list(checkpoint_folder(tmp_path / run_name(configs[1])).glob("ckpt-000000000900.npz"))
    none_run, fix_run = lsrl_lab.compare(configs, tmp_path, resume=True, progress=False)
    assert none_run.wall_time == pytest.approx(e.value.results[0].wall_time, abs=0.01)   # loaded, not retrained
    assert_same_run(reference, fix_run)                              # continued from step 900, bit for bit
    assert not (tmp_path / f"{run_name(configs[1])}.failed.json").exists()


# --- a run made longer from a shorter run's checkpoint (runs.extend_checkpoint) --------------------------

def test_a_run_extended_from_a_shorter_runs_checkpoint_equals_the_longer_run(tmp_path):
    """Rainbow's beta follows the run's length unless beta_steps pins it: a 2,000-step run's final
    checkpoint, re-labelled as a 4,000-step run with beta_steps=2,000 and resumed, trains bit for bit as
    that 4,000-step run from step 0 (final weights included), and differently from one whose beta anneals
    over all 4,000 steps. Configs that would change an earlier step are refused before anything is written."""
    from lsrl_lab.runs import extend_checkpoint
    short = lsrl_lab.make_config("gymic", "fix", preset="smoke", checkpoint_every=500)
    long = lsrl_lab.make_config("gymic", "fix", preset="smoke", checkpoint_every=500, total_steps=4_000,
                                beta_steps=2_000)
    lsrl_lab.train(short, tmp_path / "short", progress=False, keep_checkpoint=True)
    (source,) = checkpoint_folder(tmp_path / "short").glob("ckpt-*.npz")
    for other, message in [(lsrl_lab.make_config("gymic", "fix", preset="smoke", total_steps=4_000), "beta_steps"),
                           (dataclasses.replace(long, criterion_params={"n": 50}), "only in total_steps"),
                           (short, "must be longer")]:
        with pytest.raises(LsrlError, match=message):
            extend_checkpoint(source, other, tmp_path / "refused")
    assert not (tmp_path / "refused").exists()
    extend_checkpoint(source, long, checkpoint_folder(tmp_path / "long"))
    extended = lsrl_lab.train(long, tmp_path / "long", progress=False, resume=True, keep_checkpoint=True)
    reference = lsrl_lab.train(long, tmp_path / "ref", progress=False, keep_checkpoint=True)
    assert_same_run(reference, extended)
    a, b = _final_state(tmp_path / "ref"), _final_state(tmp_path / "long")
    _same_tensors(a["agent"]["online"], b["agent"]["online"])
    unpinned = lsrl_lab.make_config("gymic", "fix", preset="smoke", total_steps=4_000)
    lsrl_lab.train(unpinned, tmp_path / "unpinned", progress=False, keep_checkpoint=True)
    c = _final_state(tmp_path / "unpinned")
    assert not torch.equal(a["agent"]["online"]["value.weight"], c["agent"]["online"]["value.weight"])


def test_the_closing_evaluation_of_a_run_off_the_schedule_is_not_extended(tmp_path):
    """A 1,500-step run evaluates at its last step; a longer run with eval_every=1,000 does not, so that
    checkpoint cannot continue it."""
    from lsrl_lab.runs import extend_checkpoint
    short = lsrl_lab.make_config("gymic", "fix", preset="smoke", total_steps=1_500, beta_steps=1_500)
    lsrl_lab.train(short, tmp_path / "short", progress=False, keep_checkpoint=True)
    (source,) = checkpoint_folder(tmp_path / "short").glob("ckpt-*.npz")
    long = lsrl_lab.make_config("gymic", "fix", preset="smoke", total_steps=3_000, beta_steps=1_500)
    with pytest.raises(LsrlError, match="closing evaluation"):
        extend_checkpoint(source, long, tmp_path / "refused")
