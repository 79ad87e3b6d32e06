"""The criterion registry: names as in the paper's rows, `make(name, **params)` (docs/protocol.md §2).

The paper's order comes from each class's `order`, never from the order of import.
"""

from __future__ import annotations

import dataclasses

from ..errors import LsrlError, check_types

REGISTRY: dict[str, type] = {}
DESCRIBED = ("name", "label", "order")  # what every criterion class must say about itself


def register(cls):
    """Class decorator: file a criterion under its `name` (a second class with the same name is refused)."""
    missing = [a for a in DESCRIBED if not hasattr(cls, a)]
    if missing:
        raise LsrlError(f"criterion class {cls.__name__} must define {', '.join(missing)}")
    if REGISTRY.get(cls.name, cls) is not cls:
        raise LsrlError(f"a criterion named {cls.name!r} is registered already ({REGISTRY[cls.name].__name__})")
    REGISTRY[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove a criterion (a user's experiment, a test's toy); unknown names are ignored."""
    REGISTRY.pop(name, None)


def available() -> list[str]:
    """The registered criterion names, in the paper's order (then any others, by their `order`)."""
    return sorted(REGISTRY, key=lambda n: (REGISTRY[n].order, n))


def get(name: str) -> type:
    if name not in REGISTRY:
        raise LsrlError(f"unknown criterion {name!r} (choose one of {', '.join(available())})")
    return REGISTRY[name]


def parameters(name: str) -> dict:
    """Parameter names of a criterion with their default values."""
    return {f.name: f.default for f in dataclasses.fields(get(name))}


def label(name: str, params: dict | None = None) -> str:
    """The paper's label of a criterion with these parameters: None, FIX_1000, Policy, Feature, ..."""
    return get(name).display_label(params or {})


def row(name: str, params: dict | None = None) -> str:
    """The table row a run of criterion `name` with these parameters belongs to: its name, or
    "<name>-<variant>" for a named ablation (Criterion.variant; "info-text")."""
    try:
        variant = get(name).variant(params or {})
    except LsrlError:  # a criterion that is not registered in this process
        return name
    return f"{name}-{variant}" if variant else name


def row_order(row_name: str) -> tuple:
    """Rows in the paper's order, a variant right after its criterion; unregistered names last."""
    base, _, variant = row_name.partition("-")
    order = available()
    return (order.index(base) if base in order else len(order), variant)


def row_label(row_name: str, params: dict | None = None) -> str:
    """The label of a row: its criterion's label for these parameters (falls back to the row name)."""
    try:
        return get(row_name.partition("-")[0]).display_label(params or {})
    except LsrlError:
        return row_name


def make(name: str, **params):
    """Build criterion `name` with parameters by their names, e.g. make("feature", sigma_f=0.97)."""
    cls = get(name)
    valid = parameters(name)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        listed = ", ".join(valid) or "none"
        raise LsrlError(f"criterion {name!r} has no parameter {', '.join(map(repr, unknown))} "
                        f"(its parameters are: {listed})")
    check_types(cls, params)
    return cls(**params)
