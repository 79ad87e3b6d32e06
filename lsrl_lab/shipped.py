"""Where the shipped results are, whatever the install: editable, `pip install .` from a clone, or a wheel.

Looked up in this order:
1. `LSRL_RESULTS` (a folder holding `gymic/`, `atari/`, `mujoco/`): your own copy, or a clone elsewhere;
2. the repository's `results/` beside the package (an editable install, or running from a clone);
3. the copy a non-editable install bundles into the package (`lsrl_lab/_results`, written by setup.py).
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import LsrlError

__all__ = ["results_root", "shipped_results"]

_PACKAGE = Path(__file__).resolve().parent
ENV = "LSRL_RESULTS"


def _candidates() -> list[Path]:
    chosen = os.environ.get(ENV, "").strip()
    if chosen:
        return [Path(chosen).expanduser()]
    return [_PACKAGE.parent / "results", _PACKAGE / "_results"]


def results_root() -> Path:
    """The folder of shipped results; one clear error when there is none."""
    for folder in _candidates():
        if (folder / "README.md").is_file() or any((folder / d).is_dir() for d in ("gymic", "atari", "mujoco")):
            return folder
    where = ", ".join(str(p) for p in _candidates())
    hint = (f"{ENV}={os.environ[ENV]} holds no results" if os.environ.get(ENV, "").strip()
            else "this install carries no results/ folder")
    raise LsrlError(f"no shipped results found ({hint}; looked in {where}): install from a clone of the "
                    f"repository, or set {ENV}=/path/to/clone/results")


def shipped_results(domain: str) -> Path:
    """The shipped run folders of one domain: <results>/<domain>."""
    folder = results_root() / domain
    if not folder.is_dir():
        raise LsrlError(f"no shipped {domain} results in {folder.parent} (set {ENV} to a results/ folder that "
                        f"has {domain}/, or regenerate them with `lsrl-lab benchmark --domain {domain}`)")
    return folder
