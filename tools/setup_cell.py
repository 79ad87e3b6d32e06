"""The first cell of every lesson: where lsrl_lab is not installed (Colab, Binder before its build, any
Jupyter without it) it clones this repository and installs the package with the shipped results; where it
is installed, it does nothing but say which copy the lesson runs on.

    python tools/setup_cell.py           # write CELL as the first cell of every lesson (the .py; then its .ipynb)
    python tools/setup_cell.py --check   # exit 1 and name the lessons whose first cell is not CELL

The repository's address is read from the one place it is written, `[project.urls] Repository` in
pyproject.toml (change it there for a fork, then run this). tests/test_setup_cell.py checks that every
lesson starts with CELL and runs it both ways.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LESSONS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.py"))
REPOSITORY = re.search(r'^Repository = "(.+)"$', (ROOT / "pyproject.toml").read_text(), re.M).group(1)
TAG = "setup"

CELL = f'''\
# Colab, Binder or any Jupyter where lsrl_lab is not installed: clone the course and install it, with the
# shipped results (a few minutes, once). Where it is installed, this cell only says which copy runs.
import importlib.util
import os
import subprocess
import sys

REPOSITORY = os.environ.get("LSRL_REPO", "{REPOSITORY}")
CLONE = ["git", "clone", "--depth", "1", REPOSITORY, "lsrl_lab_course"]
INSTALL = [sys.executable, "-m", "pip", "install", "--quiet", "./lsrl_lab_course[course,atari,mujoco]"]
if importlib.util.find_spec("lsrl_lab") is None:
    for command in ([] if os.path.isdir("lsrl_lab_course") else [CLONE]) + [INSTALL]:
        print("$", " ".join(command), flush=True)
        subprocess.run(command, check=True)
    importlib.invalidate_caches()
if "google.colab" in sys.modules:  # Colab draws ipywidgets 8 through its own widget manager
    from google.colab import output
    output.enable_custom_widget_manager()
import lsrl_lab
print(f"lsrl_lab {{lsrl_lab.__version__}} from {{os.path.dirname(lsrl_lab.__file__)}}")'''


HEADER_END = "# ---\n"
MARK = f'# %% tags=["{TAG}"]\n'


def _split(text: str) -> tuple[str, str, str]:
    """A lesson's py:percent text as (YAML header, its setup cell or "", the rest)."""
    start = text.index(HEADER_END, len(HEADER_END)) + len(HEADER_END)  # the header opens and closes with it
    header, body = text[:start], text[start:].lstrip("\n")
    if body.startswith(MARK):
        end = body.find("\n# %%", len(MARK))
        return header, body[:end + 1] if end >= 0 else body, body[end + 1:].lstrip("\n") if end >= 0 else ""
    return header, "", body


def cell_of(lesson: Path) -> str | None:
    """The source of a lesson's setup cell (its first cell, tagged TAG), or None when it has none."""
    _, cell, _ = _split(lesson.read_text(encoding="utf-8"))
    return cell[len(MARK):].rstrip("\n") if cell else None


def write(lesson: Path) -> bool:
    """Make CELL the first cell of a lesson; True when the .py changed (its .ipynb is then regenerated)."""
    if cell_of(lesson) == CELL:
        return False
    header, _, rest = _split(lesson.read_text(encoding="utf-8"))
    lesson.write_text(f"{header}\n{MARK}{CELL}\n\n{rest}", encoding="utf-8")
    return True


def stale() -> list[str]:
    """The lessons whose first cell is not CELL."""
    return [lesson.name for lesson in LESSONS if cell_of(lesson) != CELL]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a lesson lacks the cell")
    args = parser.parse_args(argv)
    if args.check:
        wrong = stale()
        for name in wrong:
            print(f"{name}: the first cell is not tools/setup_cell.py's CELL (run python tools/setup_cell.py)")
        return 1 if wrong else 0
    from lsrl_lab.course import sync

    for lesson in LESSONS:
        print(f"{lesson.name}: {'written' if write(lesson) else 'up to date'}")
    for twin in sync(ROOT / "notebooks"):
        print(f"{twin.name}: regenerated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
