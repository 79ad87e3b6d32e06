"""The course notebooks: every py:percent lesson and its .ipynb twin agree, and committed notebooks are clean."""

from pathlib import Path

import jupytext
import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("notebooks", "solutions", "exercises")
SCRIPTS = sorted(p for d in FOLDERS for p in (ROOT / d).glob("*.py"))
NOTEBOOKS = sorted(p for d in FOLDERS for p in (ROOT / d).glob("*.ipynb"))


def _cells(nb):
    return [(c.cell_type, c.source.strip()) for c in nb.cells]


def test_there_are_lessons():
    assert (ROOT / "notebooks").is_dir() and any((ROOT / "notebooks").glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_pair_has_not_drifted(script):
    twin = script.with_suffix(".ipynb")
    assert twin.exists(), f"{script.name} has no .ipynb twin; run `lsrl-lab exercises sync`"
    from_py = jupytext.read(script)
    from_ipynb = nbformat.read(twin, as_version=4)
    assert _cells(from_py) == _cells(from_ipynb), (
        f"{script.name} and {twin.name} have drifted; edit the .py and run `lsrl-lab exercises sync`")


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_committed_notebook_has_no_outputs(notebook):
    nb = nbformat.read(notebook, as_version=4)
    assert notebook.with_suffix(".py").exists(), f"{notebook.name} has no paired .py"
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count)]
    assert not dirty, f"{notebook.name} carries outputs in cells {dirty}; clear them before committing"


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_notebook_names_its_kernel(notebook):
    """JupyterLab opens a notebook without a kernelspec with a kernel picker instead of running it."""
    spec = nbformat.read(notebook, as_version=4).metadata.get("kernelspec", {})
    assert spec.get("name") == "python3" and spec.get("language") == "python", (
        f"{notebook.name} names no python3 kernel; keep the .py's jupytext header and run `lsrl-lab exercises sync`")


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_first_code_cell_is_the_budget_cell(notebook):
    """(after a lesson's setup cell, which installs the package where it is missing: test_setup_cell.py)"""
    nb = nbformat.read(notebook, as_version=4)
    first = next(c for c in nb.cells if c.cell_type == "code" and "setup" not in c.metadata.get("tags", []))
    assert "parameters" in first.metadata.get("tags", []), \
        f"{notebook.name}: first code cell must be tagged 'parameters'"
    if notebook.parent.name == "notebooks":  # lessons: one budget, LSRL_BUDGET, quick unless opted into paper
        assert "BUDGET = course.budget()" in first.source, f"{notebook.name}: the budget cell must call course.budget()"
    else:
        assert "LSRL_SMOKE" in first.source, f"{notebook.name}: the budget cell must read LSRL_SMOKE"


@pytest.mark.parametrize("env, expected", [
    ({}, "quick"), ({"LSRL_SMOKE": "1"}, "smoke"), ({"LSRL_SMOKE": "0"}, "quick"),
    ({"LSRL_BUDGET": "paper"}, "paper"), ({"LSRL_BUDGET": " Smoke "}, "smoke"),
    ({"LSRL_BUDGET": "quick", "LSRL_SMOKE": "1"}, "quick"),   # the explicit budget wins over the alias
])
def test_the_lesson_budget_is_quick_unless_chosen(monkeypatch, env, expected):
    from lsrl_lab import course
    monkeypatch.delenv("LSRL_SMOKE", raising=False)
    monkeypatch.delenv("LSRL_BUDGET", raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    assert course.budget() == expected


def test_a_misspelt_budget_is_refused(monkeypatch):
    from lsrl_lab import course
    from lsrl_lab.errors import LsrlError
    monkeypatch.setenv("LSRL_BUDGET", "full")
    with pytest.raises(LsrlError, match="LSRL_BUDGET='full' is not a budget"):
        course.budget()
