"""A run's metrics while it trains: a CSV that grows as the run goes, and TensorBoard files on request.

Every `every` env steps and at every evaluation, the loop hands `MetricsLog.row` the env step and what it
knows: wall time, steps per second, switches, updates, the last finished training game's return, the
evaluation return (at evaluations) and the latest update's losses (`Agent.losses`, under CleanRL's scalar
names where they exist: losses/loss for Rainbow's C51 loss, losses/qf_loss and losses/actor_loss for
SAC). The file lives in `live_folder(run_dir)` (`<parent>/.live/<run folder>/metrics.csv`) while the run
goes, flushed at every row, so `lsrl-lab progress` or any CSV reader can watch it; the finished run
folder keeps it as metrics.csv. A run resumed from a checkpoint first drops the rows written after that
checkpoint, so the file never holds a step twice. Beyond the paper; docs/checkpoints.md.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
from pathlib import Path

from .errors import LsrlError

BASE = ["step", "wall_s", "sps", "switches", "updates", "charts/episodic_return", "eval/episodic_return"]
"""The columns every run writes; the agent's losses follow them."""


def live_folder(run_dir: str | os.PathLike) -> Path:
    """Where a run's metrics grow while it trains: <parent>/.live/<run folder name>/."""
    run_dir = Path(run_dir)
    return run_dir.parent / ".live" / run_dir.name


class MetricsLog:
    """Appends one CSV row per call to `path` (flushed at once); `tensorboard=True` also writes TensorBoard
    event files beside it (needs the tensorboard extra)."""

    def __init__(self, path: str | os.PathLike, losses: list[str], tensorboard: bool = False):
        self.path = Path(path)
        self.columns = BASE + list(losses)
        self.writer = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:
                raise LsrlError('TensorBoard files need the tensorboard extra: pip install "lsrl_lab[tensorboard]"') \
                    from None
            self.writer = SummaryWriter(str(self.path.parent / "tensorboard"))
        self._file = None

    def start(self, resumed_at: int) -> None:
        """Open the file: a fresh run starts it; a resumed one keeps the rows up to its checkpoint's step."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        kept = []
        if resumed_at > 0 and self.path.exists():
            rows = list(csv.reader(self.path.read_text().splitlines()))
            if rows and rows[0] == self.columns:
                kept = [r for r in rows[1:] if r and r[0].isdigit() and int(r[0]) <= resumed_at]
        self._file = open(self.path, "w", newline="")
        self._csv = csv.writer(self._file, lineterminator="\n")
        self._csv.writerows([self.columns, *kept])
        self._file.flush()

    def row(self, step: int, values: dict) -> None:
        """One row at env step `step`; a missing value is left empty."""
        self._csv.writerow([step, *("" if values.get(c) is None else _fmt(values[c]) for c in self.columns[1:])])
        self._file.flush()
        if self.writer is not None:
            for name, value in values.items():
                if value is not None and "/" in name:
                    self.writer.add_scalar(name, value, step)
            self.writer.add_scalar("charts/SPS", values["sps"], step)
            self.writer.add_scalar("charts/switches", values["switches"], step)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        if self.writer is not None:
            self.writer.close()

    def files(self) -> dict[str, Path]:
        """What the finished run folder keeps: metrics.csv, and tensorboard/ when written."""
        return {name: path for name, path in (("metrics.csv", self.path),
                                               ("tensorboard", self.path.parent / "tensorboard")) if path.exists()}

    def clear(self) -> None:
        shutil.rmtree(self.path.parent, ignore_errors=True)
        with contextlib.suppress(OSError):  # .live/ itself goes with its last run
            self.path.parent.parent.rmdir()


def _fmt(value) -> str:
    return str(value) if isinstance(value, int) else f"{float(value):.6g}"


def read(path: str | os.PathLike) -> list[dict]:
    """The rows of a metrics.csv as dicts of floats (empty cells: None)."""
    rows = list(csv.DictReader(io.StringIO(Path(path).read_text())))
    return [{k: (float(v) if v not in ("", None) else None) for k, v in r.items()} for r in rows]


def progress_lines(folder: str | os.PathLike) -> list[str]:
    """One line per run under `folder` (a run folder, or a folder of them): running runs from their live
    metrics, finished ones from their summary. For `lsrl-lab progress`."""
    folder = Path(folder)
    if not folder.exists():
        raise LsrlError(f"no folder {folder}: give a run folder or the --out folder of compare/benchmark")
    live = {p.parent.name: p for p in (folder / ".live").glob("*/metrics.csv")}
    if (live_folder(folder) / "metrics.csv").exists():  # the folder of one run still training
        live[folder.name] = live_folder(folder) / "metrics.csv"
    lines = []
    for name, path in sorted(live.items()):
        rows = read(path)
        if not rows:
            lines.append(f"{name}: started, no row yet")
            continue
        last = rows[-1]
        line = (f"{name}: running, env step {int(last['step']):,}, {last['sps']:.0f} steps/s, "
                f"{int(last['switches']):,} switches")
        evals = [r["eval/episodic_return"] for r in rows if r["eval/episodic_return"] is not None]
        lines.append(line + (f", last evaluation {evals[-1]:.2f}" if evals else ""))
    newest = {c.parent.name: c for c in sorted((folder / ".checkpoints").glob("*/ckpt-*.npz"))}
    for name, ckpt in newest.items():  # a run started by an older version streams nothing
        if name not in live and not (folder / name / "summary.json").exists():
            lines.append(f"{name}: checkpointed at env step {int(ckpt.stem.partition('-')[2]):,} (no live metrics)")
    done = [p.parent for p in ([folder / "summary.json"] if (folder / "summary.json").exists()
                               else sorted(folder.glob("*/summary.json")))]
    for d in done:
        s = json.loads((d / "summary.json").read_text())
        lines.append(f"{d.name}: finished, {s['total_steps']:,} env steps, {s['switching_cost']:,} switches, "
                     f"R = {s['final_reward']:.2f}")
    if not lines:
        raise LsrlError(f"{folder} holds no run, running or finished")
    return lines
