"""A non-editable install bundles the shipped results (results/) into the package as lsrl_lab/_results,
so that the lessons, `lsrl-lab report` and `lsrl-lab lab` find them from any install made from a clone
(lsrl_lab/shipped.py). Everything else is in pyproject.toml."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildWithResults(build_py):
    def run(self):
        super().run()
        source = Path(__file__).resolve().parent / "results"
        if source.is_dir() and not getattr(self, "editable_mode", False):
            target = Path(self.build_lib) / "lsrl_lab" / "_results"
            shutil.rmtree(target, ignore_errors=True)
            shutil.copytree(source, target, ignore=shutil.ignore_patterns(".checkpoints", "__pycache__"))


setup(cmdclass={"build_py": BuildWithResults})
