"""One run: `train(config)`, its run folder written atomically, and loading run folders back (protocol §5).

A run folder holds config.json (the config plus library versions and git commit), eval_curve.csv,
episode_returns.csv, switches.csv, trace.npz (the adaptive criterion's statistic at every check),
records.npz where the criterion kept named tables (None's Fig. 2 probe), summary.json and metrics.csv
(the metrics the run streamed while it trained, `live`). It is built in a temporary sibling folder and
renamed into place only when complete, so a crash or Ctrl-C never leaves a half-written run. Tables over
many runs are in `results`, batches of runs in `batch`. Taught in notebooks/02_gymic and 06_rsi_and_results.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
import zipfile
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from . import agents, devices, metrics, testing
from .checkpoint import Checkpoints
from .checkpoint import load as load_checkpoint
from .config import Config, make_config
from .domains import make_env
from .errors import LsrlError, require
from .execution import Execution
from .interface import agent_losses
from .live import MetricsLog, live_folder
from .loop import run as run_loop

__all__ = ["RunResult", "train", "save_run", "load_run", "load_runs", "finished_run", "run_name", "build_agent",
           "extend_checkpoint"]


@dataclass
class RunResult:
    """One run's record; arrays are numpy, steps are env steps."""

    config: Config
    switch_steps: np.ndarray
    """Env step of each switch (the cost curve is their running count)."""
    switch_forced: np.ndarray
    """Whether each switch was forced (feature/policy reset-checking on a long episode)."""
    switch_statistic: np.ndarray
    """The statistic the criterion saw at each switch (nan where it computes none)."""
    eval_curve: np.ndarray
    """(N, 2): env step, mean return of the deployed policy."""
    episode_returns: np.ndarray
    """(M, 2): env step at which a training episode ended, its return."""
    trace: np.ndarray
    """(T, 2): env step, statistic at every check of an adaptive criterion."""
    updates: int = 0
    """Gradient updates of the online network."""
    wall_time: float = 0.0
    """Seconds spent in the training loop."""
    versions: dict = field(default_factory=dict)
    """lsrl_lab, torch, gymnasium, numpy (and ale-py, mujoco where installed) versions, python, git commit."""
    records: dict = field(default_factory=dict)
    """Named tables the criterion kept (`Criterion.records`; None's Fig. 2 probe), saved in records.npz."""

    @property
    def switching_cost(self) -> int:
        """C_switch (Eq. 1)."""
        return int(len(self.switch_steps))

    @property
    def final_reward(self) -> float:
        """R of RSI: mean evaluation return over the last 10% of training (protocol §5)."""
        return metrics.last_fraction_mean(self.eval_curve[:, 0], self.eval_curve[:, 1],
                                          total_steps=self.config.total_steps)

    def cost_curve(self, steps) -> np.ndarray:
        """Switching cost reached by each env step in `steps`."""
        return np.searchsorted(self.switch_steps, np.asarray(steps), side="right")

    def summary(self) -> dict:
        return {"env": self.config.env, "criterion": self.config.criterion, "seed": self.config.seed,
                "total_steps": self.config.total_steps, "switching_cost": self.switching_cost,
                "forced_switches": int(np.sum(self.switch_forced)), "final_reward": self.final_reward,
                "updates": self.updates, "wall_time_s": round(self.wall_time, 2),
                "sps": round(self.config.total_steps / self.wall_time, 1) if self.wall_time else None}


def versions(device=None) -> dict:
    """What a result needs to be traced: library versions, Python, the git commit if any, and the device."""
    import gymnasium
    import torch

    from ._version import __version__
    out = {"lsrl_lab": __version__, "torch": torch.__version__, "gymnasium": gymnasium.__version__,
           "numpy": np.__version__, "python": platform.python_version()}
    # MuJoCo trajectories (HalfCheetah, Ant, Humanoid) drift between mujoco major versions: record it
    for dist in ("ale-py", "mujoco"):
        try:
            out[dist.replace("-", "_")] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    try:
        out["git_commit"] = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent, capture_output=True,
            text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = None
    if device is not None:
        out["device"] = devices.describe(device)
    return out


# Fields added after run folders were first named, with the value that leaves them out of a name's digest
# (the behaviour from before they existed): an uncapped evaluation, the count bonus hashing x itself,
# PER's beta annealed over the whole run.
NAMED_BEFORE = {("run", "eval_max_steps"): 0, ("agent", "bonus_reference"): "none", ("agent", "beta_steps"): 0}


def run_name(config: Config) -> str:
    """The folder name of a run: env, criterion, preset and seed, e.g. "atari-Pong-feature-paper-seed0".

    A config that differs from its preset (an override such as sigma_f=0.9) gets a short digest of its
    settings appended ("...-seed0-3f2a9c1e"), so runs that differ never share a folder.
    """
    name = f"{config.env.replace(':', '-')}-{config.criterion}-{config.preset}-seed{config.seed}"
    preset = make_config(config.env, config.criterion, preset=config.preset, seed=config.seed)
    if config == preset:  # equality ignores the checkpoint cadence
        return name
    # the digest takes the cadence at the preset's value: no cadence changes a name, and the names made
    # before the cadence left the run's identity stay what they were
    cadence = preset.run.checkpoint_every
    named = dataclasses.replace(config, run=dataclasses.replace(config.run, checkpoint_every=cadence))
    settings = named.to_dict()
    for (layer, key), value in NAMED_BEFORE.items():  # folders named before these fields keep their names
        if settings[layer].get(key, value) == value:
            settings[layer].pop(key, None)
    digest = hashlib.sha1(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:8]
    return f"{name}-{digest}"


def build_agent(config: Config, env, device="auto"):
    """The agent the config names (its `lsrl_lab.agents` spec), sized for env's frames and actions, its
    networks on `device`."""
    return agents.get(config.algo).build(config.agent, env, total_steps=config.total_steps, seed=config.seed,
                                         device=devices.resolve_device(device))


def checkpoint_folder(run_dir: str | os.PathLike) -> Path:
    """Where a run's checkpoints live by default: <parent>/.checkpoints/<run folder name>."""
    run_dir = Path(run_dir)
    return run_dir.parent / ".checkpoints" / run_dir.name


def _pinned(config: Config) -> dict:
    """What fixes every step of a run except how many there are: its identity without total_steps, the
    agent's schedules that follow the run's length pinned to it (RainbowConfig.pinned; SAC has none)."""
    pin = getattr(config.agent, "pinned", None)
    d = dataclasses.replace(config, agent=pin(config.total_steps) if pin else config.agent).identity()
    d["run"].pop("total_steps")
    return d


def extend_checkpoint(source: str | os.PathLike, config: Config, folder: str | os.PathLike) -> Path:
    """Make a run longer: a checkpoint of a shorter run, re-labelled as one of `config`, in `folder`.

    Refused (one line, before anything is written) unless every step up to the checkpoint is computed
    the same under both configs: they may differ only in total_steps, with any schedule that follows the
    run's length fixed (Rainbow: beta_steps = the old run's total_steps), and the checkpoint must lie before
    the new end. Resuming `config` from `folder` then trains exactly as a run of `config` from step 0
    would (tests/test_checkpoints.py). It made the 500K Pong None run of Atari's learn preset a 1M run,
    which continues from its 475K checkpoint (results/README.md).
    """
    state, meta = load_checkpoint(Path(source))
    old, step = Config.from_dict(meta["config"]), int(meta["step"])
    require(step < config.total_steps,
            f"the checkpoint is at env step {step:,}: the new run must be longer (total_steps {config.total_steps:,})")
    require(_pinned(old) == _pinned(config),
            "the new config must differ from the checkpoint's only in total_steps, with beta_steps set to the "
            f"old run's length ({old.total_steps:,}) so that no step before the checkpoint changes")
    require(step < old.total_steps or step % config.eval_every == 0,
            f"a checkpoint of the old run's last step ({step:,}) holds its closing evaluation, which the new "
            f"run does not make there (eval_every {config.eval_every:,}): use an earlier checkpoint")
    checkpoints = Checkpoints(folder, 0, config.identity())
    require(not checkpoints.files(), f"{folder} holds checkpoints already: remove them first")
    return checkpoints.save(step, state)


def train(config: Config, run_dir: str | os.PathLike | None = None, criterion=None, *,
          execution: Execution | None = None, **options) -> RunResult:
    """Run Alg. 1 for one env x criterion x seed; write the run folder if run_dir is given.

    `criterion` replaces the config's criterion object (e.g. the Fig. 2 probe of `diagnostics`).
    How the run is executed does not change what it is: `execution` (an `Execution`) or its fields as
    keywords (`progress`, `threads`, `device`, `resume`, `overwrite`, `checkpoint_dir`, `keep_checkpoint`,
    `deterministic`, `tensorboard`; see execution.py). Every `config.run.checkpoint_every` env steps the
    whole run state is saved to the checkpoint folder (default: `checkpoint_folder(run_dir)`); `resume=True`
    continues from the newest checkpoint (or returns the finished run folder of this config). An existing
    run folder or checkpoint is never replaced silently: pass resume=True to keep it or overwrite=True to
    start over. Checkpoints are removed once the run folder is written (keep_checkpoint=True keeps the
    final one). The device is recorded in the run's versions. With a run_dir the run's metrics grow in
    `live.live_folder(run_dir)` while it trains and end up in the run folder as metrics.csv
    (`tensorboard=True`: TensorBoard event files too, in tensorboard/).
    """
    from tqdm.auto import tqdm

    if not isinstance(config, Config):
        raise LsrlError("train() takes a Config; build one with lsrl_lab.make_config(...)")
    ex = Execution.of(execution, **options)
    device = devices.resolve_device(ex.device)
    checkpoints = _checkpoints(config, run_dir, ex)
    if ex.resume and (done := finished_run(config, None if run_dir is None else Path(run_dir))) is not None:
        return done
    env, eval_env = make_env(config.env), make_env(config.env, evaluation=True)
    require(checkpoints is None or not config.run.checkpoint_every or hasattr(env, "get_state"),
            f"{config.env}'s env ({type(env).__name__}) has no get_state/set_state, so it cannot be checkpointed "
            f"(lsrl_lab.domains): set checkpoint_every=0")
    if os.environ.get(testing.FAULT):
        env = testing.with_fault(env, run_name(config))
    with ex.process_settings(device):
        agent = build_agent(config, env, device)
        metrics = None if run_dir is None else MetricsLog(live_folder(run_dir) / "metrics.csv",
                                                          list(agent_losses(agent)), tensorboard=ex.tensorboard)
        bar = ex.progress if not isinstance(ex.progress, bool) else tqdm(
            total=config.total_steps, desc=f"{config.env}/{config.criterion}/seed{config.seed}", unit="step",
            disable=not ex.progress, leave=False)
        try:
            criterion = criterion or config.make_criterion()
            out = run_loop(agent, criterion, env, eval_env,
                           total_steps=config.total_steps, eval_every=config.eval_every,
                           eval_episodes=config.eval_episodes, eval_max_steps=config.run.eval_max_steps,
                           seed=config.seed, progress=bar, checkpoints=checkpoints, metrics=metrics)
        finally:
            if bar is not ex.progress:
                bar.close()
            if metrics is not None:
                metrics.close()
    log = out.switches
    result = RunResult(
        config=config, switch_steps=np.asarray(log.steps, dtype=np.int64),
        switch_forced=np.asarray(log.forced, dtype=bool),
        switch_statistic=np.array([np.nan if s is None else s for s in log.statistic], dtype=np.float64),
        eval_curve=out.eval_curve, episode_returns=out.episode_returns,
        trace=np.column_stack([np.asarray(log.trace_steps, dtype=np.float64),
                               np.asarray(log.trace_values, dtype=np.float64)]).reshape(-1, 2),
        updates=out.updates, wall_time=out.wall_time, versions=versions(device), records=criterion.records())
    if run_dir is not None:
        save_run(result, run_dir, extras=metrics.files())
        metrics.clear()
    if checkpoints is not None:
        checkpoints.clear(keep_last=ex.keep_checkpoint)
    return result


def _checkpoints(config: Config, run_dir, ex: Execution) -> Checkpoints | None:
    """The run's checkpoint folder, after refusing to replace an existing run or checkpoint silently."""
    folder = ex.checkpoint_dir or (None if run_dir is None else checkpoint_folder(run_dir))
    checkpoints = None if folder is None else Checkpoints(folder, config.run.checkpoint_every, config.identity(),
                                                          keep_final=ex.keep_checkpoint,
                                                          normalize=lambda d: Config.from_dict(d).identity())
    resume, overwrite = ex.resume, ex.overwrite
    if resume or overwrite:
        if overwrite and checkpoints is not None:
            checkpoints.clear()
        return checkpoints
    if run_dir is not None and Path(run_dir).exists():
        raise LsrlError(f"run folder {run_dir} exists already (pass --resume to keep it, or --overwrite to "
                        f"train it again)")
    if checkpoints is not None and checkpoints.files():
        raise LsrlError(f"{checkpoints.folder} holds a checkpoint of this run (pass --resume to continue it, or "
                        f"--overwrite to start over)")
    return checkpoints


# --- run folders ----------------------------------------------------------------------------------
def _csv_text(header, rows) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def save_run(result: RunResult, run_dir: str | os.PathLike, extras: dict[str, Path] | None = None) -> Path:
    """Write the run folder atomically: built beside the target, renamed into place when complete.
    `extras` (name -> file or folder, e.g. the live metrics.csv) are copied into it."""
    final = Path(run_dir)
    final.parent.mkdir(parents=True, exist_ok=True)
    for stale in [*final.parent.glob(f".{final.name}.partial-*"), *final.parent.glob(f".{final.name}.old-*")]:
        shutil.rmtree(stale, ignore_errors=True)  # left by a save that crashed
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
    try:
        data = {
            "config.json": json.dumps({"config": result.config.to_dict(), "versions": result.versions},
                                      indent=2),
            "eval_curve.csv": _csv_text(["step", "mean_return"],
                                        [(int(s), r) for s, r in result.eval_curve]),
            "episode_returns.csv": _csv_text(["step", "return"],
                                             [(int(s), r) for s, r in result.episode_returns]),
            "switches.csv": _csv_text(["step", "forced", "statistic"],
                                      zip(result.switch_steps.tolist(), result.switch_forced.astype(int).tolist(),
                                          ["" if np.isnan(s) else s for s in result.switch_statistic])),
        }
        # row counts and checksums, so that a truncated or edited file is caught when it is read back
        files = {name: {"rows": text.count("\n") - 1, "sha256": hashlib.sha256(text.encode()).hexdigest()}
                 for name, text in data.items() if name.endswith(".csv")}
        data["summary.json"] = json.dumps({**result.summary(), "files": files}, indent=2)
        for name, text in data.items():
            (tmp / name).write_text(text)
        np.savez_compressed(tmp / "trace.npz", step=result.trace[:, 0].astype(np.int64),
                            statistic=result.trace[:, 1])
        if result.records:
            np.savez_compressed(tmp / "records.npz", **result.records)
        for name, path in (extras or {}).items():
            (shutil.copytree if Path(path).is_dir() else shutil.copyfile)(path, tmp / name)
        tmp.chmod(0o755)  # mkdtemp makes it owner-only
        old = None
        if final.exists():  # keep the old run until the new one is in place
            old = final.with_name(f".{final.name}.old-{os.getpid()}")
            os.replace(final, old)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final


def _read_csv(path: Path, columns: int) -> np.ndarray:
    rows = list(csv.reader(path.read_text().splitlines()))[1:]
    return np.array([[float(v) if v != "" else np.nan for v in r] for r in rows],
                    dtype=np.float64).reshape(-1, columns)


def load_run(run_dir: str | os.PathLike) -> RunResult:
    """Read a run folder back; a missing or corrupt file gives one error saying what to do."""
    d = Path(run_dir)
    if not d.is_dir():
        raise LsrlError(f"no run folder at {d}; run `lsrl-lab run` or `lsrl-lab compare` to create one")
    try:
        meta = json.loads((d / "config.json").read_text())
        config = Config.from_dict(meta["config"])
        switches = _read_csv(d / "switches.csv", 3)
        with np.load(d / "trace.npz") as z:
            trace = np.column_stack([z["step"].astype(np.float64), z["statistic"]]).reshape(-1, 2)
        summary = json.loads((d / "summary.json").read_text())
        records = {}
        if (d / "records.npz").exists():
            with np.load(d / "records.npz", allow_pickle=False) as z:
                records = {name: z[name] for name in z.files}
        result = RunResult(
            config=config, switch_steps=switches[:, 0].astype(np.int64),
            switch_forced=switches[:, 1].astype(bool), switch_statistic=switches[:, 2],
            eval_curve=_read_csv(d / "eval_curve.csv", 2),
            episode_returns=_read_csv(d / "episode_returns.csv", 2), trace=trace,
            updates=int(summary["updates"]), wall_time=float(summary["wall_time_s"]),
            versions=meta.get("versions", {}), records=records)
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as e:
        raise LsrlError(f"run folder {d} is incomplete or corrupt ({type(e).__name__}: {e}); "
                        f"delete it and rerun that run") from None
    for name, expected in summary.get("files", {}).items():
        text = (d / name).read_text()
        if hashlib.sha256(text.encode()).hexdigest() != expected["sha256"]:
            raise LsrlError(f"run folder {d}: {name} has {max(len(text.splitlines()) - 1, 0)} rows where "
                            f"{expected['rows']} were written, or was edited (its checksum differs); delete the "
                            f"folder and rerun that run")
    if result.switching_cost != summary.get("switching_cost"):
        raise LsrlError(f"run folder {d} is inconsistent (switches.csv disagrees with summary.json); "
                        f"delete it and rerun that run")
    return result


def load_runs(root: str | os.PathLike, strict: bool = True) -> list[RunResult]:
    """Every complete run folder under root (those with a summary.json), sorted by path.

    A corrupt folder is an error (strict=True), or is skipped with a warning that names it.
    """
    root = Path(root)
    if not root.is_dir():
        raise LsrlError(f"no results folder at {root}")
    out = []
    for p in sorted(root.rglob("summary.json")):
        if any(part.startswith(".") for part in p.relative_to(root).parts[:-1]):
            continue  # hidden: partial saves, checkpoints
        try:
            out.append(load_run(p.parent))
        except LsrlError as e:
            if strict:
                raise
            warnings.warn(f"skipped: {e}", RuntimeWarning, stacklevel=2)
    return out


def finished_run(config: Config, run_dir: Path | None) -> RunResult | None:
    """The run already in run_dir if it was made from exactly this config (else None: train it)."""
    if run_dir is None or not (run_dir / "summary.json").is_file():
        return None
    try:
        done = load_run(run_dir)
    except LsrlError:
        return None  # unreadable: retrain; the new folder replaces it atomically
    return done if done.config == config else None
