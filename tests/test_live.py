"""Metrics that stream while a run trains (lsrl_lab/live.py): the file grows mid-run, a resumed run never
holds a step twice, the finished run folder keeps it, `lsrl-lab progress` reads it, and training is the
same with or without it."""

import sys

import numpy as np
import pytest

import lsrl_lab
from conftest import assert_same_run
from lsrl_lab import live
from lsrl_lab.cli import main
from lsrl_lab.errors import LsrlError
from lsrl_lab.runs import train


class _Peek:
    """A tqdm-like progress object that reads the live metrics file when the loop reaches env step `at`."""

    def __init__(self, run_dir, at):
        self.run_dir, self.at, self.n, self.seen, self.folder_then = run_dir, at, 0, None, None

    def set_postfix(self, **_):
        pass

    def update(self, d):
        self.n += d
        if self.n == self.at:
            self.seen = live.read(live.live_folder(self.run_dir) / "metrics.csv")
            self.folder_then = self.run_dir.exists()


def _config(**extra):
    return lsrl_lab.make_config("gymic", "feature", preset="smoke", **extra)


def test_the_metrics_file_grows_while_the_run_trains_and_the_run_folder_keeps_it(tmp_path, capsys):
    run_dir = tmp_path / "run"
    peek = _Peek(run_dir, at=1_500)
    result = train(_config(), run_dir, progress=peek)
    assert [r["step"] for r in peek.seen] == [0, 1_000]  # mid-run: rows up to the step reached, no further
    assert peek.folder_then is False  # readable while the run folder does not exist yet
    rows = live.read(run_dir / "metrics.csv")
    assert [r["step"] for r in rows] == [0, 1_000, 2_000]
    assert [r["eval/episodic_return"] for r in rows] == list(result.eval_curve[:, 1])  # every evaluation
    assert rows[-1]["switches"] == result.switching_cost and rows[-1]["updates"] == result.updates
    assert np.isnan(rows[0]["losses/loss"]) and rows[-1]["losses/loss"] > 0  # no update yet at step 0
    assert not live.live_folder(run_dir).exists()  # moved into the run folder
    assert_same_run(result, train(_config(), progress=False))  # streaming changes nothing
    assert main(["progress", str(tmp_path)]) == 0
    assert f"run: finished, 2,000 env steps, {result.switching_cost} switches" in capsys.readouterr().out


def test_a_resumed_run_drops_the_rows_after_its_checkpoint(tmp_path, monkeypatch):
    cfg = _config(checkpoint_every=500, total_steps=2_000, eval_every=250)
    train(cfg, tmp_path / "ref", progress=False)
    reference = live.read(tmp_path / "ref" / "metrics.csv")
    monkeypatch.setenv("LSRL_FAULT", "gymic@1300")  # the env raises at this process's 1,300th step
    with pytest.raises(RuntimeError, match="fault injected"):
        train(cfg, tmp_path / "run", progress=False)
    written = live.read(live.live_folder(tmp_path / "run") / "metrics.csv")
    assert written[-1]["step"] == 1_250  # rows past the checkpoint at 1,000 were written before the fault
    monkeypatch.delenv("LSRL_FAULT")
    train(cfg, tmp_path / "run", progress=False, resume=True)
    resumed = live.read(tmp_path / "run" / "metrics.csv")
    assert [r["step"] for r in resumed] == [r["step"] for r in reference]  # no step twice, none missing
    for a, b in zip(resumed, reference):
        for name in ("switches", "updates", "eval/episodic_return", "losses/loss"):
            assert a[name] == pytest.approx(b[name], rel=1e-5, nan_ok=True), (a["step"], name)


def test_progress_reports_a_running_run_from_its_live_file(tmp_path, capsys):
    path = live.live_folder(tmp_path / "gymic-none-quick-seed0") / "metrics.csv"
    log = live.MetricsLog(path, ["losses/loss"])
    log.start(0)
    log.row(3_000, {"wall_s": 3.0, "sps": 1000.0, "switches": 12, "updates": 500, "eval/episodic_return": 14.5})
    log.close()
    assert main(["progress", str(tmp_path)]) == 0
    assert ("gymic-none-quick-seed0: running, env step 3,000, 1000 steps/s, 12 switches, last evaluation 14.50"
            in capsys.readouterr().out)
    (tmp_path / "empty").mkdir()
    with pytest.raises(LsrlError, match="holds no run"):
        live.progress_lines(tmp_path / "empty")


def test_tensorboard_without_its_extra_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)
    with pytest.raises(LsrlError, match=r'pip install "lsrl_lab\[tensorboard\]"'):
        train(_config(), tmp_path / "run", progress=False, tensorboard=True)
    assert not (tmp_path / "run").exists()


def test_tensorboard_files_hold_the_csvs_scalars_under_cleanrls_names(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run_dir = tmp_path / "run"
    train(_config(), run_dir, progress=False, tensorboard=True)
    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    rows = live.read(run_dir / "metrics.csv")
    for name in ("eval/episodic_return", "charts/episodic_return", "losses/loss"):
        want = [(int(r["step"]), r[name]) for r in rows if r[name] is not None]
        got = [(e.step, e.value) for e in events.Scalars(name)]
        assert want and [s for s, _ in got] == [s for s, _ in want], name
        np.testing.assert_allclose([v for _, v in got], [v for _, v in want], rtol=1e-5, err_msg=name)
    assert [e.value for e in events.Scalars("charts/switches")] == [r["switches"] for r in rows]
