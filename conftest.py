"""Before anything is collected: the suite needs the dev extra; without it, one line says how to get it.
Under CI (CI set in the environment, as .ci/run runs) the 30 slowest tests are listed at the end, so that
a suite growing past its time budget shows where."""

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

