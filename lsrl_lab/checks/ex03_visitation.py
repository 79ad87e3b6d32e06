"""Exercise 3's check (`exercises/ex03_visitation.py`, solved in `solutions/`): SimHash and the visitation
criterion (Sec. 4.4, Alg. 2), its three parts (phi, the trigger, the counter) each with its known mistakes."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ..criteria.base import StepInfo
from ..criteria.functional import is_power_of
from ..criteria.visitation import Visitation
from ..hashing import SimHash
from .engine import (
    _as_bool,
    _as_kind,
    _catalogued,
    _difference,
    _Failed,
    _name,
    _Run,
    _short,
    _WrongCall,
    compare,
    register_mistakes,
)


def _check_phi(phi, run: _Run, cases: int) -> None:
    shapes = [(32, (184,)), (32, (4, 46)), (4, (3,)), (1, (5,)), (32, (4, 8, 8))]
    drawn = [(int(run.rng.integers(1, 33)), (int(run.rng.integers(1, 200)),)) for _ in range(cases)]
    for i, (k, shape) in enumerate(shapes + drawn):
        with run.case():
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
            got_arr = _as_kind(got, np.ndarray)
            if isinstance(got_arr, _Failed) or got_arr.shape != (k,):
                run.fail(what, f"a vector of {k} signs", _short(got if isinstance(got_arr, _Failed) else got_arr),
                         why="phi(x) has one +1/-1 entry per row of A; flatten x first (g is the flatten function)")
            if not np.array_equal(got_arr, expected):
                signs = np.isin(got_arr, (-1, 1)).all()
                why = "a zero projection counts as +1" if i == 0 else \
                    "" if signs else "phi(x) is a vector of signs: every entry is +1 or -1"
                run.fail(what, _short(expected, 64), _short(got_arr, 64) + _difference(expected, got_arr, 0, 0),
                         why=why)


def _check_trigger(is_switch_count, run: _Run) -> None:
    counts = list(range(0, 1100)) + [2 ** j + d for j in range(11, 61) for d in (-1, 0, 1)] + [3 * 2 ** 40]
    compare(is_switch_count, lambda n: is_power_of(n, 2), [{"n": n} for n in counts], name="is_switch_count",
            label=run.label, seed=run.seed, replay_seed=run.replay_seed,
            why=lambda case: "0 has no visits and is not in {1, 2, 4, ...}" if case["n"] == 0 else "")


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
        with run.case():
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


@_catalogued
def check_visitation(phi=None, is_switch_count=None, counter=None, cases: int = 20, seed=None) -> None:
    """The visitation criterion's pieces; pass any of them (each prints its own ✓ line).

    phi(A, x) -> array of k signs: sign(A g(x)) with g the flatten function; a zero projection is +1.
    is_switch_count(n) -> bool: n in {1, 2, 4, 8, ...} (the trigger of Alg. 2 with eta = 2).
    counter: a class built as counter(A) whose .visit(obs, action) -> bool increments the count of
        (phi(obs), action) and says whether that count just reached 1, 2, 4, 8, ... (discrete actions).
    """
    if phi is None and is_switch_count is None and counter is None:
        raise _WrongCall("check_visitation needs phi=..., is_switch_count=... or counter=...")
    seq = np.random.SeedSequence(seed)  # `_catalogued` always passes one: each part's seed comes from it
    parts = [("SimHash phi", phi, lambda r: _check_phi(phi, r, cases)),
             ("visitation trigger (is_switch_count)", is_switch_count, lambda r: _check_trigger(is_switch_count, r)),
             ("visitation counter", counter, lambda r: _check_counter(counter, r, cases))]
    for (label, fn, body), child in zip(parts, seq.spawn(len(parts))):
        if fn is None:
            continue
        run = _Run(label if label != "visitation counter" else f"visitation counter ({_name(fn)})",
                   int(child.generate_state(1)[0]), replay_seed=seed)
        body(run)
        if fn is not is_switch_count:  # compare prints the trigger's own line
            run.passed()


# --- the catalogues of its three parts, tried in this order ----------------------------------------------

register_mistakes(check_visitation, "is_switch_count", {
    "0 visits is not in {1, 2, 4, ...}: n & (n - 1) == 0 holds for n = 0 too, so test n >= 1 as well":
        lambda n: n & (n - 1) == 0,
    "math.log2 rounds: 2**50 + 1 has log2 exactly 50.0 in floating point; test the bits, n & (n - 1) == 0":
        lambda n: n > 0 and math.log2(n).is_integer(),
    "every power of two but 1 is even, yet not every even number is a power of two (and 1 = 2**0 counts)":
        lambda n: n % 2 == 0,
    "the first visit (n = 1 = 2**0) is a doubling too: it triggers": lambda n: n >= 2 and n & (n - 1) == 0,
    "n is the count after this visit is added: test n itself, not n + 1": lambda n: (n + 1) & n == 0,
    "the doublings go on for the whole run (1, 2, 4, ..., 2**60): test the bit pattern, not a list":
        lambda n: n in (1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024),
})


def _signs(A, x):
    return np.where(A @ np.ravel(x).astype(np.float32) >= 0, 1.0, -1.0)


def _counter(key=lambda A, obs, action: (_signs(A, obs).tobytes(), int(action)), before=False, shared=False,
             reset=False):
    """A wrong visitation counter for the catalogue: Alg. 2's counting with one piece changed."""
    class Counter:
        def __init__(self, A):
            self.A, self.counts, self.total = A, {}, 0

        def visit(self, obs, action):
            k = key(self.A, obs, action)
            before_visit = self.total if shared else self.counts.get(k, 0)
            self.total += 1
            self.counts[k] = before_visit + 1 if not shared else 0
            n = before_visit if before else before_visit + 1
            fired = is_power_of(n, 2)
            if fired and reset:
                self.counts.clear()
            return fired
    return Counter


register_mistakes(check_visitation, "phi", {
    "np.sign(0) is 0: a projection of exactly 0 counts as +1 (np.where(p >= 0, 1.0, -1.0))":
        lambda A, x: np.sign(A @ np.ravel(x)),
    "a projection of exactly 0 counts as +1: test p >= 0, not p > 0":
        lambda A, x: np.where(A @ np.ravel(x) > 0, 1.0, -1.0),
    "flatten x first (g is np.ravel): A has one column per entry of the flattened state":
        lambda A, x: np.where(A @ x >= 0, 1.0, -1.0),
    "phi is a vector of signs, +1 or -1, not of bits 0 / 1":
        lambda A, x: (A @ np.ravel(x) >= 0).astype(np.float64),
    "hash the whole (stacked) state, not its first entry or frame":
        lambda A, x: np.where(A @ np.ravel(np.asarray(x)[0]) >= 0, 1.0, -1.0),
    "A is (k, D): project with A @ g(x), giving k signs, not with A.T":
        lambda A, x: np.where(A.T @ np.ravel(x) >= 0, 1.0, -1.0),
})

register_mistakes(check_visitation, "counter", {
    "count the pair (phi(x), a): the same state with another action is another pair":
        _counter(key=lambda A, obs, action: _signs(A, obs).tobytes()),
    "count hashed states: a rescaled copy of a state has the same signs phi(x), hence the same count":
        _counter(key=lambda A, obs, action: (np.asarray(obs).tobytes(), int(action))),
    "increment first, then test: the first visit of a pair (count 1) triggers":
        _counter(before=True),
    "keep one count per hashed pair (a dict keyed on (phi(x), a)), not one count of all visits":
        _counter(shared=True),
    "for discrete actions the key is (phi(x), a): hash the state alone (A has one column per state entry), "
    "then pair its signs with the action index":
        _counter(key=lambda A, obs, action: _signs(A, np.append(np.ravel(obs), action)).tobytes()),
    "the counts are never reset: Alg. 2 counts every visit of the whole run":
        _counter(reset=True),
})
