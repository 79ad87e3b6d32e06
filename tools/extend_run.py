"""Make a run longer from a checkpoint of the shorter run (lsrl_lab.runs.extend_checkpoint).

    python tools/extend_run.py CHECKPOINT --preset PRESET --out FOLDER [--set NAME=VALUE ...]

The new run is the checkpoint's env, criterion and seed at PRESET (with the overrides); its checkpoint is
written where `lsrl-lab run`/`benchmark --out FOLDER` look for it, so the same command continues it. The
two configs may differ only in total_steps, with Rainbow's beta_steps at the old run's length
(docs/checkpoints.md, "Making a run longer"); anything else is refused before anything is written.
"""

import argparse
import sys
from pathlib import Path

from lsrl_lab import checkpoint, make_config
from lsrl_lab.cli import _overrides
from lsrl_lab.config import Config
from lsrl_lab.errors import LsrlError
from lsrl_lab.runs import checkpoint_folder, extend_checkpoint, run_name


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--preset", required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE")
    a = p.parse_args(argv)
    if not a.checkpoint.is_file():
        sys.exit(f"extend_run: no checkpoint file {a.checkpoint} (a run's are in <out>/.checkpoints/<run>/ckpt-*.npz)")
    try:
        old = Config.from_dict(checkpoint.read_meta(a.checkpoint)["config"])
        new = make_config(old.env, old.criterion, preset=a.preset, seed=old.seed, **_overrides(a.set))
        path = extend_checkpoint(a.checkpoint, new, checkpoint_folder(a.out / run_name(new)))
    except (LsrlError, ValueError) as e:
        sys.exit(f"extend_run: {e}")
    print(f"{path}: {run_name(new)} ({new.total_steps:,} steps) continues from it; run the same "
          f"`lsrl-lab benchmark`/`run --resume` with --out {a.out}")


if __name__ == "__main__":
    main()
