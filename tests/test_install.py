"""The install as a user meets it: shipped results found from any install, the package's metadata, and a
test suite that says in one line what is missing (docs/reproducibility.md, README "Quick start")."""

import importlib.util
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import tomllib

from lsrl_lab import shipped
from lsrl_lab.errors import LsrlError

ROOT = Path(__file__).resolve().parents[1]


def _results_tree(root: Path) -> Path:
    (root / "gymic" / "gymic-none-paper-seed0").mkdir(parents=True)
    (root / "README.md").write_text("results\n")
    return root


def test_results_are_found_beside_the_package_of_a_clone(monkeypatch):
    monkeypatch.delenv(shipped.ENV, raising=False)
    assert shipped.shipped_results("gymic") == ROOT / "results" / "gymic"


def test_a_non_editable_install_finds_its_bundled_copy(tmp_path, monkeypatch):
    """site-packages/lsrl_lab/_results, the copy setup.py bundles, when no clone lies beside the package."""
    package = tmp_path / "site-packages" / "lsrl_lab"
    _results_tree(package / "_results")
    monkeypatch.delenv(shipped.ENV, raising=False)
    monkeypatch.setattr(shipped, "_PACKAGE", package)
    assert shipped.shipped_results("gymic") == package / "_results" / "gymic"


def test_lsrl_results_points_at_another_copy(tmp_path, monkeypatch):
    monkeypatch.setenv(shipped.ENV, str(_results_tree(tmp_path / "mine")))
    assert shipped.shipped_results("gymic") == tmp_path / "mine" / "gymic"
    with pytest.raises(LsrlError, match=r"no shipped atari results .* \(set LSRL_RESULTS"):
        shipped.shipped_results("atari")


def test_missing_results_are_one_line_saying_how_to_point_at_them(tmp_path, monkeypatch):
    monkeypatch.setenv(shipped.ENV, str(tmp_path / "nowhere"))
    with pytest.raises(LsrlError) as e:
        shipped.shipped_results("gymic")
    message = str(e.value)
    assert "\n" not in message and "LSRL_RESULTS=/path/to/clone/results" in message and "nowhere" in message


def test_the_lessons_report_and_lab_use_that_lookup():
    from lsrl_lab import criterion_lab, reporting
    assert criterion_lab.shipped_results is shipped.shipped_results is reporting.shipped_results


def test_metadata_license_is_an_spdx_expression_with_its_file():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_extras_bring_the_course_and_bound_what_moved_results():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    course = " ".join(extras["course"])
    for package in ("jupyterlab", "ipykernel", "ipywidgets", "jupytext"):
        assert package in course
    for extra in ("mujoco", "dev", "bench"):
        assert any(d.startswith("mujoco") and "<4.1" in d for d in extras[extra]), extra


def test_constraints_match_the_versions_the_shipped_runs_record():
    import json
    pins = dict(line.split("==") for line in (ROOT / "results" / "constraints.txt").read_text().splitlines()
                if line and not line.startswith("#"))
    recorded = {json.dumps({k: v for k, v in json.loads(p.read_text())["versions"].items()
                            if k in ("torch", "numpy", "gymnasium", "ale_py", "mujoco")}, sort_keys=True)
                for p in (ROOT / "results").glob("*/*/config.json")}
    assert len(recorded) == 1, f"the shipped runs were made with several version sets: {recorded}"
    made_with = json.loads(recorded.pop())
    assert {k.replace("-", "_"): v for k, v in pins.items()} == {**made_with, "torch": made_with["torch"].split("+")[0]}


def test_pytest_without_the_dev_extra_stops_in_one_line(monkeypatch):
    spec = importlib.util.spec_from_file_location("root_conftest", ROOT / "conftest.py")
    root_conftest = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(root_conftest)
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "nbmake" else real(name, *a))
    with pytest.raises(pytest.exit.Exception) as e:
        root_conftest.pytest_configure(None)
    assert "nbmake" in str(e.value) and 'pip install -e ".[dev]"' in str(e.value) and "\n" not in str(e.value)


def test_a_wheel_carries_the_results_and_the_license(tmp_path):
    import shutil
    source = tmp_path / "source"  # a copy: an in-tree build would leave build/ in the checkout
    source.mkdir()
    for name in ("pyproject.toml", "setup.py", "MANIFEST.in", "LICENSE", "README.md"):
        shutil.copy2(ROOT / name, source / name)
    for folder in ("lsrl_lab", "results"):
        shutil.copytree(ROOT / folder, source / folder, ignore=shutil.ignore_patterns("__pycache__", "_results"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path), str(source)], check=True, capture_output=True, cwd=tmp_path)
    (wheel,) = tmp_path.glob("lsrl_lab-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert any(n.startswith("lsrl_lab/_results/gymic/gymic-none-paper-seed0/") for n in names)
    assert "lsrl_lab/_results/README.md" in names
    metadata = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert "License-Expression: MIT" in metadata
    assert any(n.endswith("licenses/LICENSE") for n in names)


def test_the_version_is_written_once_and_no_module_climbs_to_the_root_for_it():
    import importlib.metadata
    import re

    import lsrl_lab
    from lsrl_lab._version import __version__

    assert lsrl_lab.__version__ == __version__ == importlib.metadata.version("lsrl_lab")
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text()
    climbing = [p.name for p in (ROOT / "lsrl_lab").rglob("*.py")
                if re.search(r"from \.+ import .*__version__", p.read_text())]
    assert climbing == [], f"import __version__ from lsrl_lab._version instead: {climbing}"
