"""Pinned seeds: a few smoke runs whose switch logs, evaluation curves and returns are frozen, bit for bit.

`tests/data/pinned_runs.json` was written by this file's `__main__` before the architecture refactor;
any change of behaviour (a refactor that reorders RNG draws, a different statistic, a new default)
fails here. A deliberate change of results regenerates it with `python tests/test_pinned_runs.py`
and says why in its commit.
"""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

import lsrl_lab

PINNED = Path(__file__).with_name("data") / "pinned_runs.json"

CASES = {
    **{f"gymic-{c}": dict(env="gymic", criterion=c) for c in
       ("none", "fix", "policy", "feature", "visitation", "info")},
    "gymic-info-det": dict(env="gymic", criterion="info", statistic="det"),
    "pong-feature": dict(env="atari:Pong", criterion="feature", total_steps=400),
    "hopper-policy": dict(env="mujoco:Hopper", criterion="policy", sigma_p=0.05),
    "hopper-visitation": dict(env="mujoco:Hopper", criterion="visitation"),
}


def _floats(values) -> list:
    return [None if math.isnan(v) else float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def fingerprint(result) -> dict:
    """What must not move: the switch log, the evaluation curve, the training returns, the trace."""
    return {
        "switch_steps": result.switch_steps.tolist(),
        "switch_forced": result.switch_forced.astype(int).tolist(),
        "switch_statistic": _floats(result.switch_statistic),
        "eval_curve": _floats(result.eval_curve),
        "episode_returns": _floats(result.episode_returns),
        "trace_sha256": hashlib.sha256(np.ascontiguousarray(result.trace, dtype=np.float64).tobytes()).hexdigest(),
        "updates": int(result.updates),
    }


def _train(case: str):
    spec = dict(CASES[case])
    return lsrl_lab.train(lsrl_lab.make_config(preset="smoke", seed=0, **spec), progress=False)


@pytest.mark.parametrize("case", CASES)
def test_pinned_run_is_unchanged(case, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    expected = json.loads(PINNED.read_text())[case]
    got = fingerprint(_train(case))
    for key in expected:
        assert got[key] == expected[key], f"{case}: {key} changed"


if __name__ == "__main__":
    PINNED.write_text(json.dumps({case: fingerprint(_train(case)) for case in CASES}, indent=1) + "\n")
    print(f"wrote {PINNED}")
