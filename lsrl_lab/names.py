"""Name matching for everything a user types: env, game and task names (one normaliser, one hint style)."""

from __future__ import annotations

import difflib
from typing import Iterable


def name_key(name: str) -> str:
    """The form names are compared in: case, underscores, hyphens and spaces ignored ("Montezuma_Revenge")."""
    return str(name).strip().lower().replace("_", "").replace("-", "").replace(" ", "")


def close_matches(given: str, options: Iterable[str], n: int = 3) -> list[str]:
    """Up to n options that look like `given` (compared by name_key), for "did you mean ...?" hints."""
    by_key = {name_key(o): o for o in options}
    return [by_key[k] for k in difflib.get_close_matches(name_key(given), by_key, n=n, cutoff=0.5)]
