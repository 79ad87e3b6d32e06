"""Before anything is collected: the suite needs the dev extra; without it, one line says how to get it.
Under CI (CI set in the environment, as .ci/run runs) the 30 slowest tests are listed at the end, so that
a suite growing past its time budget shows where. The slowest files are collected first
(LONGEST_FIRST)."""

import importlib.util
import os

import pytest

DEV = {"nbmake": "nbmake", "jupytext": "jupytext", "ipykernel": "ipykernel", "ale_py": "ale-py",
       "cv2": "opencv-python-headless", "mujoco": "mujoco", "ray": "ray"}


def pytest_configure(config):
    missing = [package for module, package in DEV.items() if importlib.util.find_spec(module) is None]
    if missing:
        pytest.exit(f"the tests need the dev extra, and {', '.join(missing)} is missing: "
                    f'pip install -e ".[dev]", then rerun', returncode=4)
    if os.environ.get("CI") and not config.option.durations:
        config.option.durations = 30


LONGEST_FIRST = ("test_site.py", "test_browser.py")
"""The files whose one module fixture takes minutes (the site build, JupyterLab in Chromium): collected first,
so that under `-n auto` a worker starts them at once while the others take the rest, instead of the run
ending on them."""


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest keep their order
