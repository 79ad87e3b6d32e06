"""Pinned seeds: a few smoke runs frozen so that a refactor cannot change a run unnoticed.

Two checks of the same runs, because a run is bit-identical only on the same kernels
(lsrl_lab/numerics.py, docs/reproducibility.md):

- **exact** — the whole switch log, evaluation curve, training returns and trace, bit for bit, against
  the pins recorded under this machine's `numerics.kernel_key()` (package versions + the CPU code paths
  torch, MKL, oneDNN, OpenBLAS, numpy, OpenCV and MuJoCo take). Where no pins exist for this key the
  exact test is skipped and says how to record them; it never compares one CPU's round-off with another's.
- **portable** — on every machine, what round-off cannot move: the schedule (the number of updates, the
  evaluation steps, the complete switch log of the float-free criteria None and FIX) and the run before
  the first update (the returns of the training episodes that ended by `learning_starts` and the
  evaluations up to it). Before the first update the deployed network is the seeded initial one and
  the warm-up actions come from seeded generators, so a refactor that reorders an RNG draw, a seed or a
  wrapper changes this prefix. Its floats are compared with a relative tolerance of 1e-6: they are
  returns of the seeded initial policy, where two CPUs differ only by the round-off of one fp32
  forward pass per step carried through the simulator (measured on every run of this suite: within it
  under the machine's own kernels and under others, `test_portable_form_is_the_same_under_other_kernels`).

A deliberate change of results regenerates the pins with `python tests/test_pinned_runs.py` (this
machine's exact pins and the portable ones) and says why in its commit; `--add` records this machine's
exact pins beside the others without touching the portable ones.
"""

import functools
import hashlib
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lsrl_lab
from lsrl_lab import numerics

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("pinned_runs")

PINNED = Path(__file__).with_name("data") / "pinned_runs.json"
FLOAT_FREE = ("none", "fix")  # criteria whose switch log follows from the update schedule alone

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
    """The exact pin: the switch log, the evaluation curve, the training returns, the trace."""
    return {
        "switch_steps": result.switch_steps.tolist(),
        "switch_forced": result.switch_forced.astype(int).tolist(),
        "switch_statistic": _floats(result.switch_statistic),
        "eval_curve": _floats(result.eval_curve),
        "episode_returns": _floats(result.episode_returns),
        "trace_sha256": hashlib.sha256(np.ascontiguousarray(result.trace, dtype=np.float64).tobytes()).hexdigest(),
        "updates": int(result.updates),
    }


def portable(result) -> dict:
    """The portable pin: the schedule, and the run up to the first update."""
    cfg = result.config
    start = cfg.agent.learning_starts
    prefix = lambda rows: [[int(k), float(v)] for k, v in rows if k <= start]  # noqa: E731
    out = {"updates": int(result.updates), "eval_steps": result.eval_curve[:, 0].astype(int).tolist(),
           "prefix_episode_returns": prefix(result.episode_returns), "prefix_eval": prefix(result.eval_curve)}
    if cfg.criterion in FLOAT_FREE:
        out["switch_steps"] = result.switch_steps.tolist()
    return out


@functools.lru_cache(maxsize=None)
def _train(case: str):
    spec = dict(CASES[case])
    return lsrl_lab.train(lsrl_lab.make_config(preset="smoke", seed=0, **spec), progress=False)


@pytest.fixture
def run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # anything MuJoCo writes lands here, not in the checkout
    return _train


def _pins() -> dict:
    return json.loads(PINNED.read_text())


@pytest.mark.parametrize("case", CASES)
def test_pinned_run_is_unchanged(case, run):
    key = numerics.kernel_key()
    exact = _pins()["exact"]
    if key not in exact:
        made = "; ".join(f"{k}: {v['made_on']}" for k, v in exact.items())
        pytest.skip(f"no exact pins for this machine's kernels ({key}: {_made_on()}); they exist for {made}. "
                    f"The portable test still ran. Record these with `python tests/test_pinned_runs.py --add`")
    expected = exact[key]["cases"][case]
    got = fingerprint(run(case))
    for field in expected:
        assert got[field] == expected[field], f"{case}: {field} changed (kernels {key})"


@pytest.mark.parametrize("case", CASES)
def test_pinned_run_portable_form_is_unchanged(case, run):
    expected = _pins()["portable"][case]
    got = portable(run(case))
    assert got.keys() == expected.keys()
    for field in ("updates", "eval_steps", "switch_steps"):
        if field in expected:
            assert got[field] == expected[field], f"{case}: {field} changed"
    for field in ("prefix_episode_returns", "prefix_eval"):
        g, e = np.asarray(got[field], dtype=float), np.asarray(expected[field], dtype=float)
        assert g.shape == e.shape, f"{case}: {field} has {len(g)} entries, pinned {len(e)}"
        if len(e):
            np.testing.assert_array_equal(g[:, 0], e[:, 0], err_msg=f"{case}: {field} steps changed")
            np.testing.assert_allclose(g[:, 1], e[:, 1], rtol=1e-6, atol=1e-9, err_msg=f"{case}: {field} changed")


def test_every_portable_pin_has_a_prefix_to_compare():
    """The portable form is a test only where the prefix is not empty: each case must pin something."""
    for case, pin in _pins()["portable"].items():
        assert pin["prefix_eval"], f"{case}: no evaluation before the first update"
        assert pin["updates"] > 0


def test_kernel_key_tells_apart_cpu_code_paths():
    """The exact pins must never be compared across kernels: forcing the AVX2 (or scalar) kernels gives
    another key, whatever this CPU supports."""
    code = "from lsrl_lab import numerics; print(numerics.kernel_key())"
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, **_other_kernels()},
                         capture_output=True, text=True, check=True).stdout.strip()
    here = numerics.kernel_key()
    assert len(out) == 16 and out != here


def _other_kernels() -> dict:
    """Kernels this CPU can run other than its own: AVX2 on an AVX-512 machine, torch's scalar ones on an
    AVX2 machine."""
    if numerics.describe()["torch_cpu_capability"] == "AVX2":
        return {"ATEN_CPU_CAPABILITY": "default"}
    return numerics.AVX2_EMULATION


def test_portable_form_is_the_same_under_other_kernels(run, tmp_path):
    """The portable form's claim, measured: under other kernels the prefix stays within its tolerance,
    though the exact pins' key changes."""
    case = "hopper-policy"  # float returns in the prefix: the strictest case for the tolerance
    code = ("import json, sys; sys.path.insert(0, %r); import test_pinned_runs as t; "
            "print(json.dumps(t.portable(t._train(%r))))" % (str(Path(__file__).parent), case))
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True,
                         env={**os.environ, **_other_kernels()})
    other, here = json.loads(out.stdout.strip().splitlines()[-1]), portable(run(case))
    assert other.keys() == here.keys()
    for field in ("prefix_episode_returns", "prefix_eval"):
        np.testing.assert_allclose(np.asarray(other[field]), np.asarray(here[field]), rtol=1e-6, atol=1e-9)


def _made_on() -> str:
    d = numerics.describe()
    return (f"{d['cpu']}, torch {d['torch']} {d['torch_cpu_capability']}, numpy {d['numpy']}, "
            f"mujoco {d['mujoco']}, ale-py {d['ale-py']}")


if __name__ == "__main__":
    pins = _pins() if PINNED.exists() else {"exact": {}, "portable": {}}
    results = {case: _train(case) for case in CASES}
    if "--add" not in sys.argv[1:]:
        pins["exact"] = {}
        pins["portable"] = {case: portable(r) for case, r in results.items()}
    pins["exact"][numerics.kernel_key()] = {"made_on": _made_on(),
                                            "cases": {case: fingerprint(r) for case, r in results.items()}}
    PINNED.write_text(json.dumps(pins, indent=1) + "\n")
    print(f"wrote {PINNED}: exact pins for {numerics.kernel_key()} ({_made_on()})")
