"""Build the course site (HTML) from this repository: every lesson and exercise executed, the shipped
results' reports, the docs pages and a landing page with the syllabus.

    pip install -e ".[site,atari,mujoco]"      # Sphinx + MyST-NB, and what lessons 03-04 run on
    python tools/build_site.py                 # -> build/site/index.html, lessons at the smoke budget

Options: --out FOLDER (default build/site), --budget smoke|quick|paper (default smoke: minutes on a 2-core
CPU; the lessons draw the paper's figures from results/ in every budget), --jobs N (notebooks executed at
once, one kernel each; default: every core). The notebooks are executed first, `jobs` at a time, each in
its own folder as Jupyter runs it, into a jupyter-cache under <out>/.jupyter_cache; Sphinx (MyST-NB's
cache mode) then renders those outputs instead of executing the notebooks again one after another. The
configuration is site/conf.py. The build stops with one line when a lesson cell errs, or an exercise cell
errs other than with its own "not implemented yet" check (students get exercises with the parts to write left out).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUDGETS = ("smoke", "quick", "paper")
# What an untouched exercise raises: its stubs, and its checks saying so (lsrl_lab.checks).
EXERCISE_ERRORS = ("NotImplementedError", "not implemented yet")
NOTEBOOKS = ("notebooks", "exercises")
"""The folders whose notebooks the site executes and shows (site/conf.py's include_patterns)."""


def cell_errors(notebook: Path) -> list[str]:
    """'cell N: ename: evalue' for each error output of an executed notebook."""
    nb = json.loads(notebook.read_text())
    return [f"cell {i}: {out.get('ename')}: {out.get('evalue', '').splitlines()[0] if out.get('evalue') else ''}"
            for i, cell in enumerate(nb["cells"]) for out in cell.get("outputs", [])
            if out.get("output_type") == "error"]


def check_outputs(executed: Path) -> list[str]:
    """Problems in a build's executed notebooks (<out>/../jupyter_execute): one without any output (it was
    not executed); any error in a lesson; in an exercise, any error that is not the exercise's own stub or
    check (EXERCISE_ERRORS)."""
    problems, seen = [], 0
    for folder, allowed in (("notebooks", ()), ("exercises", EXERCISE_ERRORS)):
        for nb in sorted((executed / folder).glob("*.ipynb")):
            seen += 1
            if not any(cell.get("outputs") for cell in json.loads(nb.read_text())["cells"]):
                problems.append(f"{folder}/{nb.name} has no outputs: it was not executed")
            problems += [f"{folder}/{nb.name} {e}" for e in cell_errors(nb) if not any(a in e for a in allowed)]
    if not seen:
        problems.append(f"no executed notebooks in {executed}")
    return problems


def _execute(path: Path, env: dict, timeout: int):
    """Run one notebook in its own folder, cell errors kept in its outputs; (notebook, seconds, error)."""
    import nbformat
    from jupyter_cache.executors.utils import single_nb_execution

    os.environ.clear()
    os.environ.update(env)
    for attempt in (1, 2):
        notebook = nbformat.read(path, as_version=4)
        try:
            result = single_nb_execution(notebook, cwd=str(path.parent), timeout=timeout, allow_errors=True)
            break
        except RuntimeError as e:
            # no cell ran: the kernel did not start (seen once: a zmq port taken between pick and bind)
            if attempt == 2 or "before replying to kernel_info" not in str(e):
                raise
    return notebook, result.time, None if result.err is None else f"{type(result.err).__name__}: {result.err}"


def execute_into_cache(cache_path: Path, env: dict, jobs: int, timeout: int) -> dict[str, float]:
    """Execute every notebook of NOTEBOOKS, `jobs` at a time, into the jupyter-cache at `cache_path` (what
    MyST-NB's cache mode reads); return each notebook's seconds. SystemExit naming a notebook that did not
    run to its end (a timeout, a dead kernel)."""
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn

    paths = sorted(p for folder in NOTEBOOKS for p in (ROOT / folder).glob("*.ipynb"))
    cache = get_cache(str(cache_path))
    cache.clear_cache()
    seconds, failed = {}, []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        runs = pool.map(_execute, paths, [env] * len(paths), [timeout] * len(paths))
        for path, (notebook, took, error) in zip(paths, runs):
            name = path.relative_to(ROOT).as_posix()
            if error:
                failed.append(f"{name}: {error}")
                continue
            seconds[name] = took
            cache.cache_notebook_bundle(CacheBundleIn(notebook, str(path), data={"execution_seconds": took}),
                                        check_validity=False, overwrite=True)
    if failed:
        sys.exit(f"{len(failed)} notebook(s) did not run to the end: " + "; ".join(failed))
    return seconds


def executed_copies(cache_path: Path, executed: Path) -> None:
    """Write each executed notebook to executed/<folder>/<name>.ipynb, the page's download and what
    check_outputs reads. MyST-NB writes that file from the notebook as it read it, which in cache mode has
    no outputs (the page itself has them); a notebook edited after it was executed here is left as MyST-NB
    wrote it, having executed it itself."""
    import nbformat
    from jupyter_cache import get_cache

    cache = get_cache(str(cache_path))
    for folder in NOTEBOOKS:
        for path in sorted((ROOT / folder).glob("*.ipynb")):
            try:
                _, merged = cache.merge_match_into_notebook(nbformat.read(path, as_version=4))
            except KeyError:
                continue
            (executed / folder).mkdir(parents=True, exist_ok=True)
            nbformat.write(merged, executed / folder / path.name)


def build(out: Path, budget: str, jobs: int | None = None) -> tuple[float, dict[str, float]]:
    """Execute the notebooks `jobs` at a time (default: every core), then run Sphinx on the repository into
    `out`; return the wall time and each notebook's seconds. SystemExit with one line on failure."""
    needed = ("sphinx", "myst_nb", "sphinx_book_theme", "jupyter_cache")
    missing = [m for m in needed if importlib.util.find_spec(m) is None]
    if missing:
        sys.exit(f"the site needs the site extra ({', '.join(missing)} missing): pip install -e \".[site]\"")
    env = dict(os.environ, LSRL_BUDGET=budget)
    env.pop("LSRL_SMOKE", None)
    if budget == "smoke":
        env["LSRL_SMOKE"] = "1"        # as CI runs the lessons: the threshold explorer draws its static figure
    env.pop("MPLBACKEND", None)        # the kernel's inline backend, so that figures appear on the pages
    env.pop("PYTEST_CURRENT_TEST", None)
    timeout = int(env.get("LSRL_SITE_TIMEOUT", "900"))   # per notebook, seconds
    start = time.perf_counter()
    cache_path = out / ".jupyter_cache"
    seconds = execute_into_cache(cache_path, env, jobs or os.cpu_count() or 1, timeout)
    env.update(LSRL_SITE_EXECUTE="cache", LSRL_SITE_CACHE=str(cache_path))
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-j", str(jobs or os.cpu_count() or 1),
           "-c", str(ROOT / "site"), "-d", str(out / ".doctrees"), str(ROOT), str(out)]
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-4000:] + proc.stderr[-8000:])
        sys.exit(f"sphinx-build failed (exit {proc.returncode}); its output is above")
    executed_copies(cache_path, out.parent / "jupyter_execute")
    problems = check_outputs(out.parent / "jupyter_execute")
    if problems:
        sys.exit(f"{len(problems)} cell error(s) in the executed notebooks: " + "; ".join(problems))
    # The landing page is site/index; the folder's own index.html leads there.
    (out / "index.html").write_text('<!DOCTYPE html><meta charset="utf-8"><title>lsrl_lab course</title>'
                                    '<meta http-equiv="refresh" content="0; url=site/index.html">'
                                    '<a href="site/index.html">the course</a>\n')
    return time.perf_counter() - start, seconds


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Build the course site (HTML) into a folder.")
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "site", help="output folder (build/site)")
    parser.add_argument("--budget", choices=BUDGETS, default="smoke", help="the lessons' budget (smoke)")
    parser.add_argument("--jobs", type=int, default=None, help="notebooks executed at once (every core)")
    args = parser.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: give 1 or more notebooks at once")
    out = args.out.resolve()
    seconds, per_notebook = build(out, args.budget, args.jobs)
    for name, took in sorted(per_notebook.items(), key=lambda item: -item[1]):
        print(f"{took:7.1f} s  {name}")
    print(f"built the course site at the {args.budget} budget in {seconds:.0f} s: {out / 'index.html'}")


if __name__ == "__main__":
    main()
