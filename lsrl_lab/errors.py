"""The one exception type for bad user input, and the two helpers every check in the package uses."""

from __future__ import annotations

import numpy as np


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
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= minimum
