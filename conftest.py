"""Before anything is collected: the suite needs the dev extra; without it, one line says how to get it.
Under CI (CI set in the environment, as .ci/run runs) the 30 slowest tests are listed at the end, so that
a suite growing past its time budget shows where."""

import importlib.util
import os

import pytest

DEV = {"nbmake": "nbmake", "jupytext": "jupytext", "ipykernel": "ipykernel", "ale_py": "ale-py",
       "cv2": "opencv-python-headless", "mujoco": "mujoco", "ray": "ray"}


# pytest-xdist's --dist loadscope (the README's test command) gives each file to one worker, by default the
# files with the most tests first. The files that take longest go first instead (longest-processing-time
# first), so that none of them starts late and leaves one worker running alone at the end; the others
# keep their collection order. Measured on a clean-clone CI run (seconds of one worker): the site build,
# then the browser, the domains' smoke runs, kill-and-resume, Ray.
LONGEST_FIRST = ("tests/test_site.py", "tests/test_browser.py", "tests/test_domains.py",
                 "tests/test_checkpoints.py", "tests/test_cluster.py")


def pytest_configure(config):
    missing = [package for module, package in DEV.items() if importlib.util.find_spec(module) is None]
    if missing:
        pytest.exit(f"the tests need the dev extra, and {', '.join(missing)} is missing: "
                    f'pip install -e ".[dev]", then rerun', returncode=4)
    if os.environ.get("CI") and config.option.durations is None:   # --durations=0 (all) is kept
        config.option.durations = 30
    if hasattr(config.option, "loadscopereorder"):   # pytest-xdist: LONGEST_FIRST's order, not "most tests first"
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.partition("::")[0], len(rank)))
