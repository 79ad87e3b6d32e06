"""The one exception type for bad user input, and the two helpers every check in the package uses.

numpy is imported where a value is checked, not here: the CLI's parser and `lsrl_lab.domains` import this
module, and `lsrl-lab --help` imports neither numpy nor torch."""

from __future__ import annotations


class LsrlError(ValueError):
    """A mistake in what the user asked for; the message says what to do instead.

    The CLI prints these as one line; library callers can catch them as ValueError.
    """


def require(ok: bool, message: str) -> None:
    """Raise the one clear error a bad value deserves."""
    if not ok:
        raise LsrlError(message)


def is_count(value, minimum: int = 1) -> bool:
    """An integer (not a bool, not 2.5) of at least `minimum`: env steps, states, timesteps, units."""
    import numpy as np
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= minimum


def check_types(cls, values: dict) -> None:
    """Each value must have the type its dataclass field of `cls` declares (int, float, str or bool).

    Runs before the dataclass is built, so a misspelt value ("high" for a threshold, 1000.7 env steps)
    is one clear error instead of a TypeError deep inside a check.
    """
    import typing

    import numpy as np

    hints = typing.get_type_hints(cls)
    for name, value in values.items():
        kind = hints.get(name)
        if kind is bool:
            ok, what = isinstance(value, (bool, np.bool_)), "true or false"
        elif kind is int:
            ok, what = is_count(value, minimum=-(2**63)), "an integer"
        elif kind is float:
            number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
            ok, what = number, "a number"
        elif kind is str:
            ok, what = isinstance(value, str), "a name"
        else:
            continue
        require(ok, f"{name} must be {what}, got {value!r} (e.g. --set {name}={_example(cls, name)})")


def _example(cls, name: str):
    import dataclasses
    default = next((f.default for f in dataclasses.fields(cls) if f.name == name), None)
    return str(default).lower() if isinstance(default, bool) else default
