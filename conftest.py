"""Before anything is collected: the suite needs the dev extra; without it, one line says how to get it."""

import importlib.util

import pytest

DEV = {"nbmake": "nbmake", "jupytext": "jupytext", "ipykernel": "ipykernel", "ale_py": "ale-py",
       "cv2": "opencv-python-headless", "mujoco": "mujoco", "ray": "ray"}


def pytest_configure(config):
    missing = [package for module, package in DEV.items() if importlib.util.find_spec(module) is None]
    if missing:
        pytest.exit(f"the tests need the dev extra, and {', '.join(missing)} is missing: "
                    f'pip install -e ".[dev]", then rerun', returncode=4)
