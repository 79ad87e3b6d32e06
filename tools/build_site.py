"""Build the course site (HTML) from this repository: every lesson and exercise executed, the shipped
results' reports, the docs pages and a landing page with the syllabus.

    pip install -e ".[site,atari,mujoco]"      # Sphinx + MyST-NB, and what lessons 03-04 run on
    python tools/build_site.py                 # -> build/site/index.html, lessons at the smoke budget

Options: --out FOLDER (default build/site), --budget smoke|quick|paper (default smoke: minutes on a 2-core
CPU; the lessons draw the paper's figures from results/ in every budget). The configuration is
site/conf.py. The build stops with one line when a lesson cell errs, or an exercise cell errs other than
with its own "not implemented yet" check (students get exercises with the parts to write left out).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUDGETS = ("smoke", "quick", "paper")
# What an untouched exercise raises: its stubs, and its checks saying so (lsrl_lab.checks).
EXERCISE_ERRORS = ("NotImplementedError", "not implemented yet")


def cell_errors(notebook: Path) -> list[str]:
    """'cell N: ename: evalue' for each error output of an executed notebook."""
    nb = json.loads(notebook.read_text())
    return [f"cell {i}: {out.get('ename')}: {out.get('evalue', '').splitlines()[0] if out.get('evalue') else ''}"
            for i, cell in enumerate(nb["cells"]) for out in cell.get("outputs", [])
            if out.get("output_type") == "error"]


def check_outputs(executed: Path) -> list[str]:
    """Problems in a build's executed notebooks (MyST-NB writes them to <out>/../jupyter_execute): any error
    in a lesson; in an exercise, any error that is not the exercise's own stub or check (EXERCISE_ERRORS)."""
    problems, seen = [], 0
    for folder, allowed in (("notebooks", ()), ("exercises", EXERCISE_ERRORS)):
        for nb in sorted((executed / folder).glob("*.ipynb")):
            seen += 1
            problems += [f"{folder}/{nb.name} {e}" for e in cell_errors(nb) if not any(a in e for a in allowed)]
    if not seen:
        problems.append(f"no executed notebooks in {executed}")
    return problems


def build(out: Path, budget: str) -> float:
    """Run Sphinx on the repository into `out`; return the wall time. SystemExit with one line on failure."""
    missing = [m for m in ("sphinx", "myst_nb", "sphinx_book_theme") if importlib.util.find_spec(m) is None]
    if missing:
        sys.exit(f"the site needs the site extra ({', '.join(missing)} missing): pip install -e \".[site]\"")
    env = dict(os.environ, LSRL_BUDGET=budget)
    env.pop("LSRL_SMOKE", None)
    if budget == "smoke":
        env["LSRL_SMOKE"] = "1"        # as CI runs the lessons: the threshold explorer draws its static figure
    env.pop("MPLBACKEND", None)        # the kernel's inline backend, so that figures appear on the pages
    env.pop("PYTEST_CURRENT_TEST", None)
    start = time.perf_counter()
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-c", str(ROOT / "site"),
           "-d", str(out / ".doctrees"), str(ROOT), str(out)]
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-4000:] + proc.stderr[-8000:])
        sys.exit(f"sphinx-build failed (exit {proc.returncode}); its output is above")
    problems = check_outputs(out.parent / "jupyter_execute")
    if problems:
        sys.exit(f"{len(problems)} cell error(s) in the executed notebooks: " + "; ".join(problems))
    # The landing page is site/index; the folder's own index.html leads there.
    (out / "index.html").write_text('<!DOCTYPE html><meta charset="utf-8"><title>lsrl_lab course</title>'
                                    '<meta http-equiv="refresh" content="0; url=site/index.html">'
                                    '<a href="site/index.html">the course</a>\n')
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Build the course site (HTML) into a folder.")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "site", help="output folder (build/site)")
    parser.add_argument("--budget", choices=BUDGETS, default="smoke", help="the lessons' budget (smoke)")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    seconds = build(out, args.budget)
    print(f"built the course site at the {args.budget} budget in {seconds:.0f} s: {out / 'index.html'}")


if __name__ == "__main__":
    main()
