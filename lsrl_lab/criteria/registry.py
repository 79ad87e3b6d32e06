"""The criterion registry: names as in the paper's rows, `make(name, **params)` (SPEC §2)."""

from __future__ import annotations

import dataclasses

from ..errors import LsrlError

REGISTRY: dict[str, type] = {}


def register(cls):
    """Class decorator: file a criterion under its `name`."""
    REGISTRY[cls.name] = cls
    return cls


def available() -> list[str]:
    """The registered criterion names, in the paper's order."""
    return list(REGISTRY)


def get(name: str) -> type:
    if name not in REGISTRY:
        raise LsrlError(f"unknown criterion {name!r}; choose one of {', '.join(REGISTRY)}")
    return REGISTRY[name]


def parameters(name: str) -> dict:
    """Parameter names of a criterion with their default values."""
    return {f.name: f.default for f in dataclasses.fields(get(name))}


def make(name: str, **params):
    """Build criterion `name` with parameters by their SPEC names, e.g. make("feature", sigma_f=0.97)."""
    cls = get(name)
    valid = parameters(name)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        listed = ", ".join(valid) or "none"
        raise LsrlError(f"criterion {name!r} has no parameter {', '.join(map(repr, unknown))}; "
                        f"its parameters are: {listed}")
    return cls(**params)
