"""Self-checks for the exercises: each compares a student's function with the library's reference.

One check per exercise of `exercises/` (solutions in `solutions/`, built by `lsrl_lab.course`):

    from lsrl_lab import checks
    checks.check_fix(should_switch)          # prints "✓ FIX_n (should_switch): all 120 cases pass"

Every check runs the student's code on fresh random inputs (a numpy Generator seeded from entropy,
or from `seed=` to reproduce a failure) plus hand-picked edge cases, and either prints one ✓ line or
raises AssertionError naming the failing input, the expected value and the value it got. A stub that
still raises NotImplementedError fails with "... is not implemented yet". The checks call the library
(criteria, metrics, hashing) for the expected values; they never print the reference's code.

| check | exercise | student's code | reference |
|---|---|---|---|
| check_fix | ex01 | `should_switch(k, n) -> bool` | `criteria.fix.Fix` |
| check_feature_similarity | ex01 | `batch_similarity(f_dep, f_onl) -> float` (torch tensors) | `functional.batch_similarity` |
| check_feature_criterion | ex01 | `feature_switch(sim, sigma_f) -> bool` | `criteria.feature.Feature.triggered` |
| check_rsi | ex02 | `rsi(reward, cost, ref_reward, ref_cost, sigma=0.2) -> float` | `metrics.rsi` |
| check_visitation | ex03 | `phi(A, x)`, `is_switch_count(n)`, `VisitationCounter(A).visit(obs, action)` | `hashing.SimHash`, `criteria.visitation.Visitation` |
| check_info | ex04 | `InfoSwitch(dim, lam).observe(h, psi)`, `.on_switch()` | `criteria.info.Info` |
| check_silent_bug | ex05 | `deploy(deployed, online) -> nn.Module` | theta_dep <- theta_onl as a copy |
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import torch
from torch import nn

from .criteria.base import StepInfo
from .criteria.feature import Feature
from .criteria.fix import Fix
from .criteria.functional import batch_similarity as _ref_batch_similarity
from .criteria.functional import is_power_of
from .criteria.info import Info
from .criteria.visitation import Visitation
from .hashing import SimHash
from .metrics import rsi as _ref_rsi

__all__ = ["check_fix", "check_feature_similarity", "check_feature_criterion", "check_rsi",
           "check_visitation", "check_info", "check_silent_bug"]


# --- shared machinery -------------------------------------------------------------------------------


def _short(x, limit: int = 8) -> str:
    """A compact, one-line picture of an input: small arrays in full, large ones by shape."""
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    if isinstance(x, np.ndarray):
        if x.size <= limit:
            flat = x.reshape(-1)
            if np.all(np.abs(flat) == 1):  # sign vectors read best as integers
                flat = flat.astype(int)
            return np.array2string(flat, precision=4, separator=", ", max_line_width=10 ** 6)
        return f"array(shape={x.shape}, dtype={x.dtype})"
    if isinstance(x, float):
        return repr(float(np.float64(x)))
    return repr(x)


class _Run:
    """One check's cases: its generator, its counter, and the messages it fails with."""

    def __init__(self, label: str, seed):
        self.label = label
        # A fresh 32-bit seed from entropy, so a failure can be replayed with seed=...
        self.seed = int(np.random.SeedSequence().generate_state(1)[0]) if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.cases = 0

    def _where(self) -> str:
        return f"\n  (replay this exact case with seed={self.seed})"

    def call(self, fn, what: str, *args, **kwargs):
        """Call the student's fn; a stub or a crash becomes an AssertionError that names the input."""
        try:
            return fn(*args, **kwargs)
        except NotImplementedError as e:
            detail = f" ({e})" if str(e) else ""
            raise AssertionError(f"✗ {self.label}: {_name(fn)} is not implemented yet{detail}") from None
        except Exception as e:  # the student's own bug: report it against the input that caused it
            raise AssertionError(f"✗ {self.label}: {what} raised {type(e).__name__}: {e}"
                                 f"{self._where()}") from e

    def fail(self, what: str, expected, got, why: str = ""):
        """Strings are descriptions and shown as they are; values are shown by repr."""
        def show(v):
            return v if isinstance(v, str) else repr(v)
        note = f"\n  hint: {why}" if why else ""
        raise AssertionError(f"✗ {self.label}: {what}\n  expected {show(expected)}\n  got      {show(got)}"
                             f"{note}{self._where()}")

    def passed(self) -> None:
        print(f"✓ {self.label}: all {self.cases} cases pass")


def _name(fn) -> str:
    return getattr(fn, "__qualname__", None) or getattr(fn, "__name__", None) or type(fn).__name__


def _as_bool(run: _Run, what: str, got) -> bool:
    """Accept Python, numpy and 0-d torch booleans; anything else is a (teachable) type mistake."""
    if isinstance(got, torch.Tensor) and got.numel() == 1 and got.dtype == torch.bool:
        got = bool(got.item())
    if isinstance(got, (bool, np.bool_)):
        return bool(got)
    run.fail(what, "a bool (True or False)", repr(got), why=f"return a bool, not {type(got).__name__}")


def _as_float(run: _Run, what: str, got) -> float:
    try:
        return float(got)
    except (TypeError, ValueError):
        run.fail(what, "a float", repr(got), why=f"return one number, not {type(got).__name__}")


# --- ex01: FIX_n, sim(B) and the feature criterion (Sec. 4.1, 4.3, Eqs. 3-4) -------------------------


def check_fix(should_switch, cases: int = 100, seed=None) -> None:
    """FIX_n: `should_switch(k, n)` is True exactly when env step k is a multiple of n (Alg. 2).

    k is the 1-based env step counter, n the switching interval in env steps (n = 1 is "None").
    """
    run = _Run("FIX_n (should_switch)", seed)
    edge = [(1, 1), (2, 1), (1, 1000), (999, 1000), (1000, 1000), (1001, 1000), (2000, 1000),
            (7, 7), (12, 5), (5, 12), (3_000_000, 1000), (3_000_001, 1000)]
    drawn = []
    for _ in range(cases):
        n = int(run.rng.choice([1, 2, 3, 10, 32, 100, 1000, int(run.rng.integers(1, 5000))]))
        k = n * int(run.rng.integers(1, 2000)) + int(run.rng.choice([0, 0, 1, -1, int(run.rng.integers(0, n))]))
        drawn.append((max(k, 1), n))
    for k, n in edge + drawn:
        what = f"should_switch(k={k}, n={n})"
        expected = Fix(n=n).decide(StepInfo(k, 0, False, None, 0, 1)).switch
        got = _as_bool(run, what, run.call(should_switch, what, k, n))
        if got != expected:
            run.fail(what, expected, got)
        run.cases += 1
    run.passed()


def _feature_cases(rng: np.random.Generator, cases: int):
    """(description, f_dep, f_onl) pairs: edge cases first, then ReLU-like features at drifting distances."""
    def t(a):
        return torch.as_tensor(np.asarray(a, dtype=np.float32))

    base = rng.standard_normal((6, 5)).astype(np.float32)
    zero_dep = base.copy()
    zero_dep[2] = 0.0
    both_zero = np.maximum(base, 0)
    both_zero[[1, 4]] = 0.0
    yield "identical features", t(base), t(base)
    yield "f_onl = -f_dep", t(base), t(-base)
    yield "f_onl = 3 * f_dep (similarity ignores scale)", t(base), t(3 * base)
    yield "orthogonal rows", t([[1, 0], [0, 1]]), t([[0, 1], [1, 0]])
    yield "a batch of one state", t(base[:1]), t(base[1:2])
    yield "one-dimensional features", t(base[:, :1]), t(base[:, 1:2])
    yield "row 2 of f_dep all zeros (sim 0 there)", t(zero_dep), t(base)
    yield "rows 1 and 4 all zeros in both (sim 1 there)", t(both_zero), t(both_zero)
    big = np.maximum(rng.standard_normal((512, 3136)), 0).astype(np.float32)
    yield "Atari-sized batch 512 x 3136", t(big), t(np.maximum(big + 0.3 * rng.standard_normal(big.shape), 0))
    for _ in range(cases):
        b, d = int(rng.integers(1, 65)), int(rng.integers(1, 257))
        f_dep = rng.standard_normal((b, d))
        f_onl = f_dep + float(rng.choice([0.01, 0.1, 0.5, 2.0])) * rng.standard_normal((b, d))
        relu = rng.random() < 0.5  # post-ReLU features, the encoder outputs the criterion sees
        if relu:
            f_dep, f_onl = np.maximum(f_dep, 0), np.maximum(f_onl, 0)
        yield f"random {'ReLU ' if relu else ''}features {b} x {d}", t(f_dep), t(f_onl)


def check_feature_similarity(batch_similarity, cases: int = 50, seed=None, tol: float = 1e-5) -> None:
    """sim(B): `batch_similarity(f_dep, f_onl)` is the mean over rows of the cosine similarity (Eqs. 3-4).

    Inputs are float32 torch tensors of shape (batch, feature_dim), one row per state, as
    `agent.features(...)` returns them. A row that is all zeros has no direction: its similarity is
    0 with a non-zero row and 1 with another zero row. Compared within `tol`.
    """
    run = _Run("sim(B) (batch_similarity)", seed)
    for desc, f_dep, f_onl in _feature_cases(run.rng, cases):
        what = f"batch_similarity on {desc} (f_dep {tuple(f_dep.shape)}: {_short(f_dep)})"
        expected = _ref_batch_similarity(f_dep, f_onl)
        dep_in, onl_in = f_dep.clone(), f_onl.clone()
        got = _as_float(run, what, run.call(batch_similarity, what, dep_in, onl_in))
        if not (torch.equal(dep_in, f_dep) and torch.equal(onl_in, f_onl)):
            run.fail(what, "inputs left unchanged", "an input was modified in place",
                     why="the criterion reuses the features; compute on copies")
        if not (math.isfinite(got) and abs(got - expected) <= tol):
            why = "a zero row has no direction: its similarity is 0, or 1 against another zero row" \
                if "zeros" in desc else ""
            run.fail(what, round(expected, 6), got, why=why)
        run.cases += 1
    run.passed()


def check_feature_criterion(feature_switch, cases: int = 100, seed=None) -> None:
    """The feature criterion's test: `feature_switch(sim, sigma_f)` is True when sim <= sigma_f (inclusive)."""
    run = _Run("feature criterion (feature_switch)", seed)
    edge = [(0.97, 0.97), (0.98, 0.98), (0.9, 0.9), (1.0, 1.0), (0.0, 0.0), (-0.3, 0.5), (1.0, 0.97),
            (float(np.nextafter(0.97, 1.0)), 0.97), (float(np.nextafter(0.97, 0.0)), 0.97), (0.5, 0.0)]
    drawn = []
    for _ in range(cases):
        sigma_f = float(run.rng.choice([0.9, 0.97, 0.98, run.rng.random()]))
        sim = float(np.clip(sigma_f + run.rng.normal(0, 0.02), -1, 1)) if run.rng.random() < 0.7 \
            else float(run.rng.uniform(-1, 1))
        drawn.append((sim, sigma_f))
    for sim, sigma_f in edge + drawn:
        what = f"feature_switch(sim={sim!r}, sigma_f={sigma_f!r})"
        expected = Feature(sigma_f=sigma_f).triggered(sim)
        got = _as_bool(run, what, run.call(feature_switch, what, sim, sigma_f))
        if got != expected:
            why = "the paper's test is inclusive: sim(B) <= sigma_f switches" if sim == sigma_f else ""
            run.fail(what, expected, got, why=why)
        run.cases += 1
    run.passed()


# --- ex02: RSI (Sec. 5.2, Eq. 2) -----------------------------------------------------------------------


def check_rsi(rsi, cases: int = 200, seed=None) -> None:
    """RSI (Eq. 2): `rsi(reward, cost, ref_reward, ref_cost, sigma=0.2)`, natural log, strict reward test.

    Costs here are always >= 1 switch; rewards may be negative or zero.
    """
    run = _Run("RSI (rsi)", seed)
    # (reward, cost, ref_reward, ref_cost, sigma or None for the default)
    edge = [(13.0, 1.0, 13.0, 15152.0, None), (13.0, 1.0, 13.0, 64.0, None), (13.0, 1.0, 13.0, 7210.0, None),
            (13.0, 1.0, 13.0, 1000.0, None),                      # the paper's GYMIC row (Table 1)
            (9.0, 1.0, 13.0, 1000.0, None),                       # reward dropped by more than sigma
            (13.0, 2000.0, 13.0, 1000.0, None),                   # costlier than the reference: ratio < 1
            (13.0, 1000.0, 13.0, 1000.0, None),                   # no improvement: ln 1 = 0
            (7.5, 10.0, 10.0, 1000.0, 0.25),                      # exactly at the threshold: strict >
            (7.5000001, 10.0, 10.0, 1000.0, 0.25),
            (-110.0, 5.0, -100.0, 5000.0, None),                  # negative R^: threshold (1 + sigma) R^
            (-130.0, 5.0, -100.0, 5000.0, None),
            (-15.0, 3.0, -10.0, 300.0, 0.5), (-14.0, 3.0, -10.0, 300.0, 0.5),
            (0.0, 10.0, 0.0, 100.0, None), (0.5, 10.0, 0.0, 100.0, None), (-0.5, 10.0, 0.0, 100.0, None),
            (21.0, 50.0, 20.0, 50_000.0, 0.0), (20.0, 50.0, 20.0, 50_000.0, 0.0),
            (100.0, 1.0, 20.0, 2.5, 0.9)]
    drawn = []
    for _ in range(cases):
        ref_reward = float(run.rng.choice([-1, 1, 1])) * float(10 ** run.rng.uniform(-1, 3))
        if run.rng.random() < 0.05:
            ref_reward = 0.0
        reward = ref_reward * (1 + float(run.rng.uniform(-0.6, 0.6))) + float(run.rng.normal(0, 0.1))
        ref_cost = float(np.round(10 ** run.rng.uniform(0, 6)))
        cost = float(max(1.0, np.round(ref_cost * 10 ** run.rng.uniform(-5, 0.5))))
        sigma = None if run.rng.random() < 0.5 else float(run.rng.choice([0.0, 0.1, 0.2, 0.5, run.rng.uniform(0, 0.9)]))
        drawn.append((reward, cost, ref_reward, ref_cost, sigma))
    for reward, cost, ref_reward, ref_cost, sigma in edge + drawn:
        args = (reward, cost, ref_reward, ref_cost)
        kwargs = {} if sigma is None else {"sigma": sigma}
        shown = ", ".join(f"{k}={v!r}" for k, v in zip(("reward", "cost", "ref_reward", "ref_cost"), args))
        what = f"rsi({shown}{'' if sigma is None else f', sigma={sigma!r}'})"
        expected = _ref_rsi(*args, **kwargs)
        got = _as_float(run, what, run.call(rsi, what, *args, **kwargs))
        if not math.isclose(got, expected, rel_tol=1e-9, abs_tol=1e-12):
            run.fail(what, expected, got)
        run.cases += 1
    run.passed()


# --- ex03: SimHash and the visitation criterion (Sec. 4.4, Alg. 2) -------------------------------------


def _check_phi(phi, run: _Run, cases: int) -> None:
    shapes = [(32, (184,)), (32, (4, 46)), (4, (3,)), (1, (5,)), (32, (4, 8, 8))]
    drawn = [(int(run.rng.integers(1, 33)), (int(run.rng.integers(1, 200)),)) for _ in range(cases)]
    for i, (k, shape) in enumerate(shapes + drawn):
        reference = SimHash(int(np.prod(shape)), k, run.rng)  # draws A ~ N(0, 1), k x D, float32
        if i == 0:
            x = np.zeros(shape, dtype=np.float32)               # A g(0) = 0: every sign counts as +1
        elif shape == (4, 8, 8):
            x = run.rng.integers(0, 256, shape).astype(np.uint8)  # Atari-like frames
        else:
            x = run.rng.standard_normal(shape).astype(np.float32)
        what = f"phi(A of shape {reference.A.shape}, x of shape {x.shape}{': ' + _short(x) if x.size <= 8 else ''})"
        expected = reference.signs(x)
        got = run.call(phi, what, reference.A.copy(), x.copy())
        try:
            got_arr = np.asarray(got.detach() if isinstance(got, torch.Tensor) else got, dtype=np.float64)
        except (TypeError, ValueError):
            got_arr = None
        if got_arr is None or got_arr.shape != (k,):
            run.fail(what, f"a vector of {k} signs", repr(got) if got_arr is None else _short(got_arr),
                     why="phi(x) has one +1/-1 entry per row of A; flatten x first (g is the flatten function)")
        if not np.array_equal(got_arr, expected):
            why = "a zero projection counts as +1" if i == 0 else ""
            run.fail(what, _short(expected, 64), _short(got_arr, 64), why=why)
        run.cases += 1


def _check_trigger(is_switch_count, run: _Run) -> None:
    counts = list(range(0, 1100)) + [2 ** j + d for j in range(11, 61) for d in (-1, 0, 1)] + [3 * 2 ** 40]
    for n in counts:
        what = f"is_switch_count({n})"
        expected = is_power_of(n, 2)
        got = _as_bool(run, what, run.call(is_switch_count, what, n))
        if got != expected:
            run.fail(what, expected, got, why="0 has no visits and is not in {1, 2, 4, ...}" if n == 0 else "")
        run.cases += 1


def _visit_streams(rng: np.random.Generator, cases: int):
    """Streams of (obs, action) with repeated states, scaled copies and hash collisions."""
    fixed = [(32, 46, 3, 1, 60), (32, 184, 10, 25, 300), (1, 8, 10, 1, 100), (3, 8, 20, 4, 200),
             (32, 8, 1, 1, 2100)]
    drawn = [(int(rng.choice([2, 4, 8, 32])), int(rng.choice([4, 46, 184])), int(rng.choice([1, 3, 10, 30])),
              int(rng.choice([1, 4, 25])), int(rng.integers(50, 400))) for _ in range(cases)]
    for hash_dim, obs_dim, pool, actions, length in fixed + drawn:
        states = rng.standard_normal((pool, obs_dim)).astype(np.float32)
        stream = []
        for _ in range(length):
            i, scaled = int(rng.integers(pool)), rng.random() < 0.2
            obs = states[i] * float(rng.uniform(0.5, 3)) if scaled else states[i]  # c x > 0: same signs
            stream.append((f"pool state #{i}" + (" rescaled" if scaled else ""), obs.copy(),
                           int(rng.integers(actions))))
        yield f"hash_dim={hash_dim}, obs_dim={obs_dim}, {pool} states, {actions} actions", hash_dim, obs_dim, stream


def _check_counter(counter_class, run: _Run, cases: int) -> None:
    for desc, hash_dim, obs_dim, stream in _visit_streams(run.rng, cases):
        reference = Visitation(hash_dim=hash_dim)
        reference.bind(SimpleNamespace(action_kind="discrete", obs_dim=obs_dim, action_dim=1), run.rng)
        student = run.call(counter_class, f"{_name(counter_class)}(A) for a stream with {desc}",
                           reference.hash.A.copy())
        for k, (where, obs, action) in enumerate(stream, start=1):
            decision = reference.decide(StepInfo(k, 0, False, obs, action, 1))
            what = (f"visit #{k} (obs = {where}, action = {action}) of a stream with {desc}; "
                    f"n(phi(x), a) is now {int(decision.statistic)}")
            got = _as_bool(run, what, run.call(student.visit, what, obs.copy(), action))
            if got != decision.switch:
                run.fail(what, decision.switch, got, why="count hashed pairs (phi(x), a), after incrementing")
        run.cases += 1


def check_visitation(phi=None, is_switch_count=None, counter=None, cases: int = 20, seed=None) -> None:
    """The visitation criterion's pieces; pass any of them (each prints its own ✓ line).

    phi(A, x) -> array of k signs: sign(A g(x)) with g the flatten function; a zero projection is +1.
    is_switch_count(n) -> bool: n in {1, 2, 4, 8, ...} (the trigger of Alg. 2 with eta = 2).
    counter: a class built as counter(A) whose .visit(obs, action) -> bool increments the count of
        (phi(obs), action) and says whether that count just reached 1, 2, 4, 8, ... (discrete actions).
    """
    if phi is None and is_switch_count is None and counter is None:
        raise TypeError("check_visitation needs phi=..., is_switch_count=... or counter=...")
    seq = np.random.SeedSequence() if seed is None else np.random.SeedSequence(seed)
    parts = [("SimHash phi", phi, lambda r: _check_phi(phi, r, cases)),
             ("visitation trigger (is_switch_count)", is_switch_count, lambda r: _check_trigger(is_switch_count, r)),
             ("visitation counter", counter, lambda r: _check_counter(counter, r, cases))]
    for (label, fn, body), child in zip(parts, seq.spawn(len(parts))):
        if fn is None:
            continue
        run = _Run(label if label != "visitation counter" else f"visitation counter ({_name(fn)})",
                   None if seed is None else int(child.generate_state(1)[0]))
        body(run)
        run.passed()


# --- ex04: information-matrix doubling (Sec. 4.4, Alg. 2) ----------------------------------------------


def _psi_streams(rng: np.random.Generator, cases: int):
    # (phi bits k, actions, max episode length, episodes, lam)
    fixed = [(0, 3, 1, 40, 1.0), (2, 2, 1, 120, 1.0), (4, 4, 3, 60, 1.0), (0, 1, 2, 20, 1.0),
             (8, 4, 6, 150, 2.0), (3, 3, 4, 100, 0.5)]
    drawn = [(int(rng.choice([1, 2, 4, 8])), int(rng.choice([1, 2, 4, 25])), int(rng.choice([1, 3, 8])),
              int(rng.integers(20, 150)), float(rng.choice([1.0, 1.0, 0.5, 2.0]))) for _ in range(cases)]
    for bits, actions, max_len, episodes, lam in fixed + drawn:
        patterns = rng.choice([-1.0, 1.0], size=(int(rng.integers(1, 6)), bits))  # repeated hashed states
        stream = []
        for e in range(episodes):
            for h in range(int(rng.integers(1, max_len + 1))):
                phi = patterns[rng.integers(len(patterns))] if rng.random() < 0.7 else rng.choice([-1.0, 1.0], bits)
                stream.append((e, h, np.concatenate([phi, [float(rng.integers(actions))]])))
        yield (f"dim={bits + 1} (k={bits} signs + action index), lam={lam}, episodes up to {max_len} steps",
               bits + 1, lam, stream)


def check_info(info_class, cases: int = 20, seed=None) -> None:
    """Info: `info_class(dim, lam)` with `.observe(h, psi) -> bool` and `.on_switch()`, step by step.

    Lambda_h = lam I + sum psi psi^T over the visits at episode timestep h; observe switches when
    lambda_min(Lambda_h) >= 2 x lambda_min(Lambda_h) as it stood at the previous switch (lam I for an
    h not visited before it). The check calls on_switch() after every True, as the loop does.
    """
    run = _Run(f"info criterion ({_name(info_class)})", seed)
    for desc, dim, lam, stream in _psi_streams(run.rng, cases):
        reference = Info(lam=lam)
        reference.reset_matrices(dim)
        student = run.call(info_class, f"{_name(info_class)}(dim={dim}, lam={lam})", dim, lam)
        switches = 0
        for k, (episode, h, psi) in enumerate(stream, start=1):
            decision = reference.observe_psi(h, psi)
            what = (f"observe(h={h}, psi={_short(psi, 9)}) at step {k} (episode {episode}, switches so far: "
                    f"{switches}) of a stream with {desc}; lambda_min(Lambda_h) is now "
                    f"{reference.value[h]:.6g}, its reference {reference.reference[h]:.6g}")
            got = _as_bool(run, what, run.call(student.observe, what, h, psi.copy()))
            # lambda_min exactly at 2 x reference: the eigen-solver's round-off may fall either side,
            # so either answer is right there, and the reference follows the student's choice.
            v, ref = reference.value[h], reference.reference[h]
            tie = abs(v - 2 * ref) <= 1e-9 * max(1.0, abs(ref))
            if got != decision.switch and not tie:
                run.fail(what, decision.switch, got)
            if got if tie else decision.switch:
                reference.on_switch(k)
                run.call(student.on_switch, f"on_switch() after step {k} of a stream with {desc}")
                switches += 1
        run.cases += 1
    run.passed()


# --- ex05: the silent bug (Alg. 1, line 7: theta_dep <- theta_onl) -------------------------------------


def _tiny_nets(rng: np.random.Generator, cases: int):
    """Pairs of small, differently initialised networks (torch's global RNG is left untouched)."""
    kinds = ["mlp", "layernorm", "dueling-like"]
    for i in range(cases):
        kind = kinds[i % len(kinds)]
        d_in, hidden, d_out = int(rng.integers(2, 9)), int(rng.integers(4, 17)), int(rng.integers(1, 6))
        nets = []
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(rng.integers(2 ** 31)))
            for _ in range(2):
                if kind == "mlp":
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.ReLU(), nn.Linear(hidden, d_out))
                elif kind == "layernorm":
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.LayerNorm(hidden), nn.ReLU(),
                                        nn.Linear(hidden, d_out))
                else:
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                                        nn.ReLU(), nn.Linear(hidden, d_out))
                with torch.no_grad():  # give LayerNorm's affine parameters non-trivial values too
                    for p in net.parameters():
                        p.add_(0.1 * torch.randn_like(p))
                nets.append(net)
        yield f"{kind} {d_in}-{hidden}-{d_out}", d_in, nets[1], nets[0]


def _snapshot(net: nn.Module) -> dict:
    return {name: t.detach().clone() for name, t in net.state_dict().items()}


def _differences(net: nn.Module, snapshot: dict) -> list[str]:
    now = net.state_dict()
    return [name for name, t in snapshot.items() if name not in now or not torch.equal(now[name], t)]


def _shared(a: nn.Module, b: nn.Module) -> list[str]:
    """Names of a's parameters and buffers that live in the same memory as one of b's."""
    theirs = {t.untyped_storage().data_ptr() for t in b.state_dict().values() if t.numel()}
    return [name for name, t in a.state_dict().items() if t.numel() and t.untyped_storage().data_ptr() in theirs]


def check_silent_bug(deploy, cases: int = 6, seed=None) -> None:
    """`deploy(deployed, online)` sets theta_dep <- theta_onl as a copy and returns the deployed network.

    For tiny networks: after deploy the two compute the same thing; an optimiser step on the online
    network then leaves the deployed one unchanged (no shared tensors); a second deploy makes them
    equal again. Nothing is trained beyond one SGD step per network.
    """
    run = _Run(f"deploy ({_name(deploy)})", seed)
    for desc, d_in, online, deployed in _tiny_nets(run.rng, cases):
        x = torch.as_tensor(run.rng.standard_normal((16, d_in)), dtype=torch.float32)
        optimizer = torch.optim.SGD(online.parameters(), lr=0.1)
        for round_ in (1, 2):
            what = f"deploy #{round_} for two {desc} networks"
            online_before = _snapshot(online)
            got = run.call(deploy, what, deployed, online)
            if not isinstance(got, nn.Module):
                run.fail(what, "the deployed network (an nn.Module)", got,
                         why="return the network that acts from now on, normally `deployed` itself")
            if got is online:
                run.fail(what, "a network distinct from online", "online itself",
                         why="deployed = online means the deployed policy follows every update of online")
            if _differences(online, online_before):
                run.fail(what, "online left unchanged", f"online changed in {_differences(online, online_before)}",
                         why="deploy copies from online into deployed, not the other way round")
            mismatched = _differences(got, _snapshot(online))
            if mismatched:
                run.fail(what, "deployed parameters equal to online's", f"they differ in {mismatched}",
                         why="theta_dep <- theta_onl must copy every parameter")
            with torch.no_grad():
                if not torch.allclose(got(x), online(x)):
                    run.fail(what, "the deployed network to compute what online computes", "different outputs")
            deployed, deployed_after = got, _snapshot(got)

            # The online net keeps learning: one SGD step, in place, as any optimiser does.
            optimizer.zero_grad()
            online(x).pow(2).mean().backward()
            optimizer.step()
            what = f"an online update after deploy #{round_} for two {desc} networks"
            changed = _differences(deployed, deployed_after)
            if changed:
                shared = _shared(deployed, online)
                run.fail(what, "deployed unchanged until the next deploy", f"deployed changed in {changed}",
                         why=("deployed and online share the same tensors " + str(shared)) if shared else
                         "the deployed network must not follow the online updates")
            shared = _shared(deployed, online)
            if shared:
                run.fail(what, "deployed and online in separate memory", f"shared tensors {shared}",
                         why="copy the values (e.g. tensor.copy_), do not rebind .data or reuse tensors")
        run.cases += 1
    run.passed()
