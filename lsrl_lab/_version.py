"""The package's version, written once: lsrl_lab.__version__, the run records (runs.py), the criterion lab's
check that the shipped runs were made by this library, `lsrl-lab --version`, and pyproject.toml's dynamic
version all read it from here, the bottom floor, so that no module imports the package root for it."""

__version__ = "0.1.0"
