"""Colab and Binder readiness: every lesson starts with tools/setup_cell.py's CELL, which does nothing where
lsrl_lab is installed and, where it is not, clones the repository and installs the package with its shipped
results; Binder's files at the root install the same; the README and the site link each lesson to both."""

import importlib.util
import json
import os
import re
import shlex
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("setup_cell", ROOT / "tools" / "setup_cell.py")
setup_cell = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(setup_cell)
LESSONS = [p.stem for p in setup_cell.LESSONS]
_OPTIONAL = (ROOT / "pyproject.toml").read_text().split("[project.optional-dependencies]")[1].split("\n[")[0]
EXTRAS = set(re.findall(r"^(\w+) = \[", _OPTIONAL, re.M))


def cell_namespace(**env) -> dict:
    """CELL's variables (REPOSITORY, CLONE, INSTALL) as the cell computes them, without running its body."""
    head = setup_cell.CELL.split("\nif importlib.util.find_spec")[0]
    assert head != setup_cell.CELL, "the cell no longer decides on importlib.util.find_spec('lsrl_lab')"
    namespace = {}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        exec(head, namespace)
    finally:
        for k, v in old.items():
            os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)
    return namespace


def run_cell(cwd: Path, env: dict, python_flags=()) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *python_flags, "-c", setup_cell.CELL], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_every_lesson_and_its_notebook_start_with_the_setup_cell():
    assert setup_cell.stale() == [], "run python tools/setup_cell.py"
    for name in LESSONS:
        first = json.loads((ROOT / "notebooks" / f"{name}.ipynb").read_text())["cells"][0]
        assert first["cell_type"] == "code" and setup_cell.TAG in first["metadata"].get("tags", []), name
        assert "".join(first["source"]) == setup_cell.CELL, f"{name}.ipynb: run lsrl-lab exercises sync"


def test_the_cell_clones_the_repository_that_pyproject_names_and_installs_extras_that_exist():
    ns = cell_namespace()
    repository = re.search(r'^Repository = "(.+)"$', (ROOT / "pyproject.toml").read_text(), re.M).group(1)
    assert ns["REPOSITORY"] == repository and re.fullmatch(r"https://github\.com/[\w.-]+/[\w.-]+", repository)
    assert cell_namespace(LSRL_REPO="/a/fork")["REPOSITORY"] == "/a/fork"
    clone, install = ns["CLONE"], ns["INSTALL"]
    assert clone[:2] == ["git", "clone"] and clone[-2] == repository
    folder = clone[-1]
    assert install[:4] == [sys.executable, "-m", "pip", "install"]
    target = install[-1]
    assert target.startswith(f"./{folder}[")
    extras = Requirement("lsrl_lab" + target[len(f"./{folder}"):]).extras
    assert extras and extras <= EXTRAS, f"the cell installs extras pyproject.toml lacks: {extras - EXTRAS}"


def test_where_the_package_is_installed_the_cell_only_says_which_copy(tmp_path):
    import lsrl_lab

    env = dict(os.environ, LSRL_REPO=str(tmp_path / "no-such-repository"))
    proc = run_cell(tmp_path, env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"lsrl_lab {lsrl_lab.__version__} from {Path(lsrl_lab.__file__).parent}\n"
    assert list(tmp_path.iterdir()) == [], "the no-op path cloned or wrote something"


@pytest.mark.skipif(subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True).returncode,
                    reason="not a git clone: nothing for the cell to clone")
def test_where_the_package_is_missing_the_cell_clones_and_installs_it_with_the_shipped_results(tmp_path):
    """The install path for real, offline: `python -S` hides the installed (editable) lsrl_lab while its
    dependencies stay importable; the cell clones this repository (LSRL_REPO: its committed state) and pip
    installs the clone into a folder of its own (pip's own environment variables: no dependencies, no
    index); then the cell imports the new copy, which holds the shipped results."""
    site_packages = sysconfig.get_paths()["purelib"]
    target = tmp_path / "installed"
    env = dict(os.environ, LSRL_REPO=str(ROOT), PYTHONPATH=os.pathsep.join([str(target), site_packages]),
               PIP_TARGET=str(target), PIP_NO_DEPS="1", PIP_NO_INDEX="1", PIP_NO_BUILD_ISOLATION="0",
               PIP_DISABLE_PIP_VERSION_CHECK="1")
    proc = run_cell(tmp_path, env, python_flags=("-S",))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    ns = cell_namespace(LSRL_REPO=str(ROOT))
    assert lines[:2] == ["$ " + " ".join(ns["CLONE"]), "$ " + " ".join(ns["INSTALL"])]
    assert lines[-1].startswith("lsrl_lab ") and lines[-1].endswith(f"from {target / 'lsrl_lab'}")
    for domain in ("gymic", "atari", "mujoco"):
        assert (target / "lsrl_lab" / "_results" / domain / "report").is_dir(), f"{domain}'s results not bundled"
    again = run_cell(tmp_path, env, python_flags=("-S",))  # a second run reuses the clone
    assert again.returncode == 0 and "git clone" not in again.stdout, again.stdout + again.stderr


def test_binder_installs_the_cpu_torch_and_the_package_with_the_lessons_extras():
    requirements = [line for line in (ROOT / "requirements.txt").read_text().splitlines()
                    if line.strip() and not line.startswith("#")]
    options = [line for line in requirements if line.startswith("-")]
    assert options == ["--extra-index-url https://download.pytorch.org/whl/cpu"]
    assert [str(Requirement(line)) for line in requirements if not line.startswith("-")] == ["torch==2.13.0"]
    post_build = ROOT / "postBuild"
    assert os.access(post_build, os.X_OK), "postBuild must be executable (git update-index --chmod=+x postBuild)"
    commands = [shlex.split(line) for line in post_build.read_text().splitlines()
                if line.strip() and not line.startswith(("#", "set "))]
    assert len(commands) == 1 and commands[0][:4] == ["python", "-m", "pip", "install"], commands
    spec = commands[0][-1]
    assert spec.startswith(".["), spec
    assert {"course", "atari", "mujoco"} <= Requirement("lsrl_lab" + spec[1:]).extras <= EXTRAS
    runtime = (ROOT / "runtime.txt").read_text().strip()
    assert re.fullmatch(r"python-3\.(\d+)", runtime) and int(runtime.split(".")[1]) >= 10


@pytest.mark.parametrize("page", ["README.md", "site/index.md", "site/run.md"])
def test_the_readme_and_the_site_open_every_lesson_in_colab_and_binder(page):
    text = (ROOT / page).read_text()
    owner_name = cell_namespace()["REPOSITORY"].removeprefix("https://github.com/")
    named = set(re.findall(r"(?:github\.com|/gh)/([\w.-]+/lsrl_lab)\b", text))
    assert named == {owner_name}, \
        f"{page} names the repository as {named - {owner_name}}, pyproject.toml as {owner_name}"
    for lesson in LESSONS if page != "site/run.md" else ():  # run.md explains; the links are in the tables
        colab = f"https://colab.research.google.com/github/{owner_name}/blob/main/notebooks/{lesson}.ipynb"
        binder = f"https://mybinder.org/v2/gh/{owner_name}/HEAD?labpath=notebooks%2F{lesson}.ipynb"
        assert colab in text, f"{page} lacks {colab}"
        assert binder in text, f"{page} lacks {binder}"
