"""Self-checks for the exercises: each compares a student's function with the library's reference.

One check per exercise step of `exercises/` (solutions in `solutions/`, built by `lsrl_lab.course`):

    from lsrl_lab import checks
    checks.check_fix(should_switch)          # prints "✓ FIX_n (should_switch): all 113 cases pass"

Every check runs the student's code on fresh random inputs (a numpy Generator seeded from entropy,
or from `seed=` to reproduce a failure) plus hand-picked edge cases, and either prints one ✓ line or
raises AssertionError naming the failing input, the expected value and the value it got (for arrays,
the first differing entry and its two values), with an invariant the answer breaks where one applies
(a probability mass that is not 1, a negative KL, ...). No answer makes a check crash: whatever the
student's code raises or returns, the failure is the check's own message. A stub that still raises
NotImplementedError fails with "... is not implemented yet". A failure is a `CheckFailure` (an
AssertionError) whose notebook traceback is its message alone, plus the student's own frames when their code
raised. The hunts' checks (ex05, ex09, ex10) reveal one more of their HUNT_HINTS with each failed try. The checks call the library (criteria,
metrics, hashing, agents) for the expected values; they never print the reference's code.

Each check carries a catalogue of known mistakes, `MISTAKES[check name]` (see "known mistakes" below):
a failing answer that behaves exactly like one of them, on every case of three seeds, is told
"known mistake: <hint>"; any other failure names no mistake. `compare` is the public helper to write a
new exercise's check with (docs/instructors.md).

| check | exercise | student's code | reference |
|---|---|---|---|
| check_fix | ex01 | `should_switch(k, n) -> bool` | `criteria.fix.Fix` |
| check_feature_similarity | ex01 | `batch_similarity(f_dep, f_onl) -> float` (torch tensors) | `functional.batch_similarity` |
| check_feature_criterion | ex01 | `feature_switch(sim, sigma_f) -> bool` | `criteria.feature.Feature.triggered` |
| check_rsi | ex02 | `rsi(reward, cost, ref_reward, ref_cost, sigma=0.2) -> float` | `metrics.rsi` |
| check_visitation | ex03 | `phi(A, x)`, `is_switch_count(n)`, `VisitationCounter(A).visit(obs, action)` | `hashing.SimHash`, `criteria.visitation.Visitation` |
| check_info | ex04 | `InfoSwitch(dim, lam).observe(h, psi)`, `.on_switch()` | `criteria.info.Info` |
| check_change_detector | ex05 | `snapshot(net)`, `changed(before, net) -> bool` | `torch.equal` on every tensor of `state_dict()` |
| check_silent_bug | ex05 | `deploy(deployed, online) -> nn.Module` | theta_dep <- theta_onl as a copy |
| check_c51_projection | ex06 | `project(next_probs, returns, discounts, support) -> (B, N)` | `agents.rainbow.project_distribution` |
| check_tanh_log_prob | ex07 | `log_prob(u, mean, log_std) -> (B,)` | `agents.sac.tanh_gaussian_log_prob` |
| check_gaussian_kl | ex08 | `kl(mean_p, log_std_p, mean_q, log_std_q)`, per dimension | `criteria.functional.gaussian_kl` |
| check_exact_values | ex09 | `exact_values(P, rewards, terminal, gamma) -> V` | a linear solve, V = 0 at terminal states |
| check_td_targets | ex09 | `td_targets(rewards, next_states, final_states, terminated, truncated, values, gamma)` | r + gamma V(final) (1 - terminated) |
| check_leak_detector | ex10 | `leaky_rows(stacked_ids) -> (T,) bool` | entries of another episode than the newest |
| check_frame_stacks | ex10 | `stack_frames(frames, episode_starts, k) -> (T, k, ...)` | `replay.FrameStack` |
| compare | yours | any pure function | yours (docs/instructors.md) |
| plugged_in | ex06, ex07 | swaps the student's function into the library for a real run | — |
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import io
import itertools
import math
import re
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

__all__ = ["compare", "plugged_in", "check_fix", "check_feature_similarity", "check_feature_criterion", "check_rsi",
           "check_visitation", "check_info", "check_silent_bug", "check_c51_projection", "check_tanh_log_prob",
           "check_gaussian_kl", "check_exact_values", "check_td_targets", "check_change_detector",
           "check_frame_stacks", "check_leak_detector", "MISTAKES", "HUNT_HINTS", "CheckFailure"]


# --- shared machinery -------------------------------------------------------------------------------


def _numpy(x) -> np.ndarray:
    return x.detach().cpu().float().numpy() if isinstance(x, torch.Tensor) and x.dtype == torch.bfloat16 \
        else x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def _short(x, limit: int = 8) -> str:
    """A compact, one-line picture of an input: small arrays in full (whole numbers as integers), large
    ones by shape."""
    try:
        if isinstance(x, (torch.Tensor, np.ndarray)):
            x = _numpy(x)
            flat = x.reshape(-1)
            if flat.dtype.kind == "f" and flat.size and np.all(np.isfinite(flat)) and np.all(flat == np.round(flat)) \
                    and np.all(np.abs(flat) < 1e6):
                flat = flat.astype(np.int64)  # sign vectors, ids and counts read best as integers
            text = np.array2string(flat, separator=", ", max_line_width=10 ** 6, threshold=limit, edgeitems=3,
                                   formatter={"float_kind": lambda v: f"{v:.4g}"})
            return text if x.size <= limit else f"array(shape={x.shape}) {text}"
        if isinstance(x, float):
            return repr(float(np.float64(x)))
        text = repr(x)
        return text if len(text) <= 200 else text[:200] + "..."
    except Exception:  # noqa: BLE001  (a picture of an odd object must not break the message)
        return f"<{type(x).__name__}>"


def _difference(want: np.ndarray, got: np.ndarray, rel_tol: float, abs_tol: float) -> str:
    """Where two arrays of the same shape first differ, with both values there."""
    bad = ~np.isclose(got, want, rtol=rel_tol, atol=abs_tol, equal_nan=True)
    if not bad.any():
        return ""
    index = tuple(int(i) for i in np.argwhere(bad)[0])
    return (f"\n  first difference at index {index}: expected {float(want[index]):.6g}, got {float(got[index]):.6g} "
            f"({int(bad.sum())} of {bad.size} entries differ)")


class CheckFailure(AssertionError):
    """A check's failure: an AssertionError whose message says it all. In a notebook, IPython shows what
    `_render_traceback_` returns instead of a traceback: the message, and when the student's own code raised,
    its frames only (no frame of the checker)."""

    def _render_traceback_(self) -> list[str]:
        lines = str(self).splitlines()
        cause = self.__cause__
        if cause is not None and not isinstance(cause, AssertionError) and cause.__traceback__ is not None:
            import traceback
            frames = [f for f in traceback.extract_tb(cause.__traceback__) if f.filename != __file__][-4:]
            if frames:
                lines += ["", "where your code raised it:"]
                lines += [line for entry in traceback.format_list(frames) for line in entry.rstrip().splitlines()]
                lines += [f"{type(cause).__name__}: {cause}"]
        return lines


class _Run:
    """One check's cases: its generator, its counter, and the messages it fails with."""

    def __init__(self, label: str, seed, replay_seed=None):
        self.label = label
        self.seed = _fresh_seed() if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.replay_seed = self.seed if replay_seed is None else int(replay_seed)
        """The seed= that replays this case through the public check (check_visitation spawns its parts' seeds)."""
        self.cases = 0

    def _where(self) -> str:
        return f"\n  (replay this exact case with seed={self.replay_seed})"

    def call(self, fn, what, *args, **kwargs):
        """Call the student's fn; a stub or a crash becomes an AssertionError that names the input (`what`, a
        string or a function that writes it)."""
        try:
            return fn(*args, **kwargs)
        except NotImplementedError as e:
            detail = f" ({e})" if str(e) else ""
            raise CheckFailure(f"✗ {self.label}: {_name(fn)} is not implemented yet{detail}") from None
        except Exception as e:  # the student's own bug: report it against the input that caused it
            what = what() if callable(what) else what
            raise CheckFailure(f"✗ {self.label}: {what} raised {type(e).__name__}: {e}"
                                 f"{self._where()}") from e

    def fail(self, what, expected, got, why: str = ""):
        """Strings are descriptions and shown as they are; values are shown by _short."""
        what = what() if callable(what) else what
        def show(v):
            return v if isinstance(v, str) else _short(v)
        note = f"\n  hint: {why}" if why else ""
        raise CheckFailure(f"✗ {self.label}: {what}\n  expected {show(expected)}\n  got      {show(got)}"
                             f"{note}{self._where()}")

    @contextlib.contextmanager
    def case(self):
        """One case of a stateful check (a stream, a pair of networks): counted when it passes. While the
        check is replayed against the catalogue (see "known mistakes"), its outcome is recorded instead
        and the check goes on with the next case."""
        if _replaying is None:
            yield
            self.cases += 1
            return
        try:
            yield
        except AssertionError as e:
            _replaying.first = _replaying.first or (e if _replaying.live else None)
            core = str(e).split("\n  (replay")[0].split("\n  hint:")[0]
            for name in _replaying.names:  # a live run's messages name the student's functions; replays say <fn>
                core = re.sub(rf"(?<![\w.<]){re.escape(name)}(?![\w>])", "<fn>", core)
            _replaying.add(("case", core))
        else:
            _replaying.add(("case", None))
            self.cases += 1

    def passed(self) -> None:
        if _judging():
            print(f"✓ {self.label}: all {self.cases} cases pass")


def _fresh_seed() -> int:
    """A fresh 32-bit seed from entropy, so that a failure can be replayed with seed=..."""
    return int(np.random.SeedSequence().generate_state(1)[0])


def _name(fn) -> str:
    if _replaying is not None and not _replaying.live:  # replays compare answers whatever their names
        return "<fn>"
    return getattr(fn, "__qualname__", None) or getattr(fn, "__name__", None) or type(fn).__name__


def _as_bool(run: _Run, what: str, got) -> bool:
    """Accept Python, numpy and 0-d torch booleans; anything else is a (teachable) type mistake."""
    if isinstance(got, torch.Tensor) and got.numel() == 1 and got.dtype == torch.bool:
        got = bool(got.item())
    if isinstance(got, (bool, np.bool_)):
        return bool(got)
    run.fail(what, "a bool (True or False)", _short(got), why=f"return a bool, not {type(got).__name__}")


def _as_float(run: _Run, what: str, got) -> float:
    try:
        return float(got)
    except Exception:  # noqa: BLE001  (a list, a tensor of many entries, None, ...)
        run.fail(what, "one number", _short(got), why=f"return one number, not {type(got).__name__}")


@contextlib.contextmanager
def plugged_in(module, name: str, function):
    """Within the block, `module.name` is the student's `function` (e.g. a real training run that calls it);
    the library's own is put back afterwards, whatever happens."""
    original = getattr(module, name)
    setattr(module, name, function)
    try:
        yield
    finally:
        setattr(module, name, original)


# --- known mistakes ------------------------------------------------------------------------------------
# Every check carries a catalogue of plausible wrong answers, MISTAKES[check name] = {hint: {parameter of the
# check: the wrong function or class}}. A check records the outcome of every case of the student's run: for a
# pure function its output, for a stateful check (a class, a network) whether the case passed and, if not, its
# message. When the run fails, each catalogued mistake (put in place of the parameters it names) is replayed
# on the same seed, then on MISTAKE_SEEDS - 1 more seeds (the student's answer too, with a quarter of the random
# cases): a mistake is named only when its record equals the answer's on every case of every seed; otherwise
# the failure names none. CI runs every catalogued mistake through its check (tests/test_mistakes.py: each is
# told its own hint) and wrong answers of its own that are in no catalogue (tests/test_checker_uncatalogued.py:
# none is told a mistake, none crashes the check).

MISTAKES: dict[str, dict[str, dict]] = {}
"""check name -> {hint: {parameter of the check: the wrong function or class}}."""
MISTAKE_SEEDS = 3


def _answers(parameter: str, catalogue: dict) -> dict:
    """{hint: wrong function} of a one-parameter check as MISTAKES holds it: {hint: {parameter: wrong}}."""
    return {hint: {parameter: wrong} for hint, wrong in catalogue.items()}


class _Failed:
    """An output that is an exception: recorded, so that two answers that crash alike count as alike."""

    def __init__(self, error: BaseException, returned=None, raised: bool = False):
        self.text = f"{type(error).__name__}: {error}"
        self.returned, self.raised = returned, raised
        """What the function returned when it returned the wrong type; raised: it raised instead."""


def _same(a, b, rel_tol: float, abs_tol: float) -> bool:
    """Two outputs (bool, float, np.ndarray or _Failed) alike within the tolerances; never raises."""
    if isinstance(a, _Failed) or isinstance(b, _Failed):
        return isinstance(a, _Failed) and isinstance(b, _Failed) and a.text == b.text
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape
                and bool(np.allclose(a, b, rtol=rel_tol, atol=abs_tol, equal_nan=True)))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    return math.isclose(a, b, rel_tol=rel_tol, abs_tol=abs_tol) or (math.isnan(a) and math.isnan(b))


class _Diverged(Exception):
    """A replayed answer's record left the record it is compared with: it is not that mistake."""


class _Record:
    """The outcome of every case of one run of a check; with `against`, it stops at the first difference."""

    def __init__(self, against: list | None = None, live: bool = False):
        self.items: list | None = []
        self.against, self.live = against, live
        self.names: list[str] = []
        self.first: AssertionError | None = None
        """live: the student's own run (it prints, and judges); its first failure, raised when the run is over."""

    def add(self, item) -> None:
        i = len(self.items)
        self.items.append(item)
        if self.against is not None and (i >= len(self.against) or not _alike(item, self.against[i])):
            raise _Diverged


def _alike(a, b) -> bool:
    if a[0] != b[0]:
        return False
    if a[0] == "value":  # ("value", output, (rel_tol, abs_tol)) from compare
        return _same(a[1], b[1], *a[2])
    return a[1] == b[1]  # ("case", None or the failure's message) from a stateful check


_replaying: _Record | None = None
"""The record being written while a check is replayed (None in a normal run)."""


def _live(check, arguments: dict) -> _Record:
    """The student's run of check(**arguments), recorded whole: its first failure is kept, not raised."""
    global _replaying
    previous, record = _replaying, _Record(live=True)
    record.names = sorted({_name(value) for value in arguments.values() if callable(value)}, key=len, reverse=True)
    _replaying = record
    try:
        check(**arguments)
    except AssertionError as failure:  # outside any case: nothing to compare the catalogue with
        record.first = record.first or failure
        record.items = None
    finally:
        _replaying = previous
    return record


def _judging() -> bool:
    """Whether this run says what fails (a plain or a live run, before its first failure), not only records."""
    return _replaying is None or (_replaying.live and _replaying.first is None)


def _record(check, arguments: dict, against: list | None = None) -> list | None:
    """Replay check(**arguments) silently and return its record; None where it leaves `against` (or breaks)."""
    global _replaying
    previous, _replaying = _replaying, _Record(against)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            check(**arguments)
        items = _replaying.items
        return items if against is None or len(items) == len(against) else None
    except Exception:  # noqa: BLE001  (_Diverged, or an answer that breaks the check outside its cases)
        return None
    finally:
        _replaying = previous


def _known_mistake(check, arguments: dict, candidates: list, mine: list) -> str | None:
    """The hint of the candidate whose record equals the answer's (`mine`, on arguments' seed) on every case, there
    and on MISTAKE_SEEDS - 1 more seeds. An answer that crashes on every case is only told its crash."""
    if all(item[0] == "value" and isinstance(item[1], _Failed) and item[1].raised for item in mine):
        return None
    seed, fewer = int(arguments["seed"]), {}
    if "cases" in arguments:  # the seeds after the first: a quarter of the random cases, at least 5
        fewer = {"cases": min(arguments["cases"], max(5, arguments["cases"] // 4))}
    for extra in range(MISTAKE_SEEDS):
        if extra:
            arguments = dict(arguments, seed=(seed + extra) % 2 ** 32, **fewer)
            mine = _record(check, arguments)
            if mine is None:
                return None
        candidates = [(hint, wrong) for hint, wrong in candidates
                      if _record(check, dict(arguments, **wrong), against=mine) is not None]
        if not candidates:
            return None
    return candidates[0][0]


def _judged(check, arguments: dict, catalogue: dict):
    """check(**arguments); a failure that behaves like a catalogued mistake is told its hint."""
    candidates = [(hint, answer) for hint, answer in catalogue.items()
                  if all(arguments.get(parameter) is not None for parameter in answer)]
    if _replaying is not None or not candidates:
        return check(**arguments)
    record = _live(check, arguments)
    if record.first is None:
        return None
    message = str(record.first)
    hint = None if "is not implemented yet" in message or record.items is None else \
        _known_mistake(check, arguments, candidates, record.items)
    if hint is None:
        raise record.first
    head, sep, tail = message.partition("\n  (replay")
    raise CheckFailure(f"{head}\n  known mistake: {hint}{sep}{tail}") from record.first.__cause__


# --- the hunts' hints (ex05, ex09, ex10) ------------------------------------------------------------------
# A silent-bug hunt must not name its bug before the student has looked: the fix stubs' own hints say only what
# a right answer does, and each failed try of a hunt's check (not a stub's "not implemented yet") reveals one
# more hint of HUNT_HINTS[check name], from a question that points where to look to the fix itself.

HUNT_HINTS: dict[str, list[str]] = {
    "check_change_detector": [
        "list what net.state_dict() holds for a network with BatchNorm: is it only the parameters?",
        "take your record, change the network in place, and look at your record again: did it move with the "
        "network? (t.data_ptr() says whether two tensors share memory)",
        "record every tensor of state_dict() with .detach().clone(), and compare with torch.equal, not a tolerance",
    ],
    "check_silent_bug": [
        "after your deploy, take one optimiser step on online and compare deployed with what it was just before",
        "after a deploy, compare p.data_ptr() of each deployed parameter with online's: two networks that share "
        "their tensors are one network",
        "copy the values into the deployed network's own tensors, buffers included (t.copy_ under torch.no_grad(), "
        "or deployed.load_state_dict(online.state_dict()))",
    ],
    "check_td_targets": [
        "of the two flags, which one says that the task has no future after this transition? The step cap is a "
        "time limit of the collector, not part of the task",
        "at the last step of an episode the env has reset itself, so next_states holds the next episode's first "
        "state: which field says where the transition really went?",
        "bootstrap from values[final_states], everywhere except where terminated is set",
    ],
    "check_frame_stacks": [
        "print your stacks of an episode's first 4 steps next to what FrameStack gives: which entries differ?",
        "which step does episode_starts[t] mark: the first step of a new episode, or the last of the old one?",
        "move the episode's start to t when episode_starts[t] is set, before row t is filled",
    ],
}
"""check name -> the hints its failures reveal, one more per failed try."""
_hints_shown: dict[str, int] = {}


def _next_hints(name: str, message: str) -> str:
    """The hints a failed try of a hunt's check reveals: one more than the last failure did."""
    ladder = HUNT_HINTS.get(name)
    if not ladder or _replaying is not None or "is not implemented yet" in message or "internal error" in message:
        return ""
    shown = _hints_shown[name] = min(_hints_shown.get(name, 0) + 1, len(ladder))
    more = " (the next failed try shows one more)" if shown < len(ladder) else ""
    return f"\n  hunt hints{more}:" + "".join(f"\n    {i + 1}. {hint}" for i, hint in enumerate(ladder[:shown]))


class _WrongCall(TypeError):
    """A check called without what it needs (the caller's mistake, raised as it is)."""


def _catalogued(check):
    """Every shipped check: its failures are judged against MISTAKES[its name], and whatever goes wrong inside
    it ends as one AssertionError, never as a traceback of the checker."""
    signature = inspect.signature(check)

    @functools.wraps(check)
    def wrapper(*args, **kwargs):
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        arguments = dict(bound.arguments)
        if arguments.get("seed") is None:
            arguments["seed"] = _fresh_seed()
        try:
            return _judged(check, arguments, MISTAKES.get(check.__name__, {}))
        except AssertionError as failure:
            hints = _next_hints(check.__name__, str(failure))
            if not hints:
                raise
            raise CheckFailure(f"{failure}{hints}") from failure.__cause__
        except _WrongCall:
            raise
        except Exception as error:  # a bug of the checker, not of the answer: say so, in one message
            raise CheckFailure(f"✗ {check.__name__}: internal error of the check, not of your answer "
                                 f"({type(error).__name__}: {error}); please report it with seed="
                                 f"{arguments['seed']}") from error
    return wrapper


def _kind(value):
    """What a reference returns: bool, float (one number) or np.ndarray (an array or a tensor, bools included)."""
    if isinstance(value, (bool, np.bool_)):
        return bool
    if isinstance(value, (torch.Tensor, np.ndarray)) and _numpy(value).ndim > 0:
        return np.ndarray
    return float


def _as_kind(got, kind):
    """got as the reference's kind, or _Failed naming what came back."""
    try:
        if kind is bool:
            if isinstance(got, torch.Tensor) and got.numel() == 1 and got.dtype == torch.bool:
                got = got.item()
            return bool(got) if isinstance(got, (bool, np.bool_)) else _Failed(TypeError(f"returned {got!r}"), got)
        if kind is np.ndarray:
            return np.asarray(_numpy(got), dtype=np.float64)
        if isinstance(got, (bool, np.bool_)):
            return _Failed(TypeError(f"returned {got!r}"), got)
        return float(got)
    except Exception as e:  # noqa: BLE001  (None, a string, a list of tensors, a tensor of many entries, ...)
        return _Failed(e, got)


def _copied(value):
    return value.clone() if isinstance(value, torch.Tensor) else value.copy() if hasattr(value, "copy") else value


def _copies(case: dict) -> dict:
    return {k: _copied(v) for k, v in case.items()}


def _output(fn, case: dict, kind):
    """fn(**case) as the reference's kind, or _Failed; never raises."""
    try:
        got = fn(**_copies(case))
    except Exception as e:  # noqa: BLE001  (a wrong answer may crash: that is its output)
        return _Failed(e, raised=True)
    return _as_kind(got, kind)


_WANTED = {bool: "a bool (True or False)", float: "one number", np.ndarray: "an array or a tensor"}


def compare(student, reference, cases, *, edge_cases=(), mistakes=None, draws: int = 100, name: str | None = None,
            label: str | None = None, seed=None, rel_tol: float = 1e-9, abs_tol: float = 1e-12, why=None,
            replay_seed=None, invariants=()) -> None:
    """Check a student's pure function against the reference on edge cases and random cases; name known mistakes.

    Args:
        student, reference: called with keyword arguments (on copies); both return a bool, or a number, or
            an array / tensor (compared entry by entry within rel_tol and abs_tol).
        cases: `draw(rng) -> dict` of keyword arguments (called `draws` times with a seeded Generator),
            or a list of such dicts.
        edge_cases: dicts of keyword arguments tried first (the hand-picked cases).
        mistakes: {hint: wrong_fn}; when the student's outputs equal a wrong answer's on every case, with this
            seed and two more, the failure names that hint ("known mistake: ..."); otherwise it names none.
        name: the function's name in messages (default: the reference's).
        why: optional `why(case) -> str`, a hint for the failing case itself.
        invariants: functions `(case, got) -> str`: a property every right answer has (a mass of 1, a KL
            >= 0), told when the student's output breaks it ("" when it holds).
        seed: replays a failure exactly (printed with it; `replay_seed` prints another, for a check that
            spawned this seed from its own).

    Prints one ✓ line, or raises AssertionError naming the first failing input, expected and got.
    Instructors: this is the helper to write a new exercise's check with (docs/instructors.md).
    """
    seed = _fresh_seed() if seed is None else int(seed)

    def run(student, seed):
        _compare(student, reference, cases, edge_cases=edge_cases, draws=draws, name=name, label=label, seed=seed,
                 rel_tol=rel_tol, abs_tol=abs_tol, why=why, replay_seed=replay_seed, invariants=invariants)
    _judged(run, {"student": student, "seed": seed}, _answers("student", mistakes or {}))


def _compare(student, reference, cases, *, edge_cases, draws, name, label, seed, rel_tol, abs_tol, why,
             replay_seed, invariants) -> None:
    name = name or _name(reference)
    run = _Run(label or f"{name} ({_name(student)})", seed, replay_seed)
    drawn = (cases(run.rng) for _ in range(draws)) if callable(cases) else iter(cases)
    kind = tolerance = None
    for case in itertools.chain(edge_cases, drawn):  # drawn one by one: a replay stops at its first difference
        if kind is None or _judging():  # a replay only records the student's outputs, whose kind the first gives
            expected = reference(**_copies(case))
            kind = kind or _kind(expected)
            tolerance = (rel_tol, abs_tol) if kind is np.ndarray else (max(rel_tol, 1e-7), max(abs_tol, 1e-9))
        got = _output(student, case, kind)
        if _replaying is not None:
            _replaying.add(("value", got, tolerance))
        if _judging() and not _same(got, want := _as_kind(expected, kind), rel_tol, abs_tol):
            try:
                _report(run, student, name, case, want, got, kind, (rel_tol, abs_tol), why, invariants)
            except AssertionError as failure:
                if _replaying is None:
                    raise
                _replaying.first = failure  # a live run: raised once every case is recorded
        run.cases += 1
    run.passed()


def _report(run: _Run, student, name: str, case: dict, want, got, kind, tolerance, why, invariants) -> None:
    """Fail with the first case the student's output differs on: the input, both values, what differs."""
    what = f"{name}(" + ", ".join(f"{k}={_short(v)}" for k, v in case.items()) + ")"
    notes = [why(case)] if why and why(case) else []
    if isinstance(got, _Failed) and got.raised:
        run.call(student, what, **_copies(case))  # a stub or a crash: reported against its input, with its traceback
        run.fail(what, want, f"an error on the first call ({got.text})")  # (it did not raise the second time)
    if isinstance(got, _Failed):
        run.fail(what, _WANTED[kind], _short(got.returned),
                 why="; ".join(notes + [f"return {_WANTED[kind]}, not {type(got.returned).__name__}"]))
    for invariant in invariants:
        try:
            note = invariant(case, got)
        except Exception:  # noqa: BLE001  (an odd output: the invariant has nothing to say)
            note = ""
        notes += [note] if note else []
    if kind is np.ndarray:
        detail = _difference(want, got, *tolerance) if got.shape == want.shape else \
            f"\n  the shapes differ: expected {want.shape}, got {got.shape}"
        want, got = _short(want, 12), _short(got, 12) + detail
    run.fail(what, want, got, why="; ".join(notes))


# --- ex01: FIX_n, sim(B) and the feature criterion (Sec. 4.1, 4.3, Eqs. 3-4) -------------------------


@_catalogued
def check_fix(should_switch, cases: int = 100, seed=None) -> None:
    """FIX_n: `should_switch(k, n)` is True exactly when env step k is a multiple of n (Alg. 2).

    k is the 1-based env step counter, n the switching interval in env steps (n = 1 is "None").
    """
    edge = [(1, 1), (2, 4), (2, 1), (1, 1000), (999, 1000), (1000, 1000), (1001, 1000), (2000, 1000),
            (7, 7), (12, 5), (5, 12), (3_000_000, 1000), (3_000_001, 1000)]

    def draw(rng):
        n = int(rng.choice([1, 2, 3, 10, 32, 100, 1000, int(rng.integers(1, 5000))]))
        k = n * int(rng.integers(1, 2000)) + int(rng.choice([0, 0, 1, -1, int(rng.integers(0, n))]))
        return {"k": max(k, 1), "n": n}

    def reference(k, n):
        return Fix(n=n).decide(StepInfo(k, 0, False, None, 0, 1)).switch

    compare(should_switch, reference, draw, edge_cases=[{"k": k, "n": n} for k, n in edge], draws=cases,
            name="should_switch", label="FIX_n (should_switch)", seed=seed)


MISTAKES["check_fix"] = _answers("should_switch", {
    "k is 1-based (the first env step is k = 1): FIX_n switches at k = n, 2n, 3n, ..., not at k = 1":
        lambda k, n: (k - 1) % n == 0,
    "the arguments are (k, n), the step and the interval: test k % n, not n % k":
        lambda k, n: n % k == 0,
    "FIX_n switches only at the multiples of n, not at every step once k reaches n":
        lambda k, n: k >= n,
    "FIX_n switches every n steps, at every multiple of n, not only at k = n":
        lambda k, n: k == n,
    "k % n is the remainder, not the test: return k % n == 0, a bool":
        lambda k, n: k % n,
    "the switch comes at the step that completes n steps (k % n == 0), not at the one after it":
        lambda k, n: k % n == 1,
})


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


@_catalogued
def check_feature_similarity(batch_similarity, cases: int = 50, seed=None, tol: float = 1e-5) -> None:
    """sim(B): `batch_similarity(f_dep, f_onl)` is the mean over rows of the cosine similarity (Eqs. 3-4).

    Inputs are float32 torch tensors of shape (batch, feature_dim), one row per state, as
    `agent.features(...)` returns them. A row that is all zeros has no direction: its similarity is
    0 with a non-zero row and 1 with another zero row. Compared within `tol`.
    """
    run = _Run("sim(B) (batch_similarity)", seed)
    for desc, f_dep, f_onl in _feature_cases(run.rng, cases):
        with run.case():
            what = f"batch_similarity on {desc} (f_dep {tuple(f_dep.shape)}: {_short(f_dep)})"
            expected = _ref_batch_similarity(f_dep, f_onl)
            dep_in, onl_in = f_dep.clone(), f_onl.clone()
            got = _as_float(run, what, run.call(batch_similarity, what, dep_in, onl_in))
            if not (torch.equal(dep_in, f_dep) and torch.equal(onl_in, f_onl)):
                run.fail(what, "inputs left unchanged", "an input was modified in place",
                         why="the criterion reuses the features; compute on copies")
            if not (math.isfinite(got) and abs(got - expected) <= tol):
                why = "a zero row has no direction: its similarity is 0, or 1 against another zero row" \
                    if "zeros" in desc else "a mean of cosines lies in [-1, 1]" if abs(got) > 1 + tol else ""
                run.fail(what, round(expected, 6), got, why=why)
    run.passed()


@_catalogued
def check_feature_criterion(feature_switch, cases: int = 100, seed=None) -> None:
    """The feature criterion's test: `feature_switch(sim, sigma_f)` is True when sim <= sigma_f (inclusive)."""
    edge = [(0.97, 0.97), (0.5, 0.97), (0.98, 0.98), (0.9, 0.9), (1.0, 1.0), (0.0, 0.0), (-0.3, 0.5), (1.0, 0.97),
            (float(np.nextafter(0.97, 1.0)), 0.97), (float(np.nextafter(0.97, 0.0)), 0.97), (0.5, 0.0),
            (-0.99, 0.97)]

    def draw(rng):
        sigma_f = float(rng.choice([0.9, 0.97, 0.98, rng.random()]))
        sim = float(np.clip(sigma_f + rng.normal(0, 0.02), -1, 1)) if rng.random() < 0.7 \
            else float(rng.uniform(-1, 1))
        return {"sim": sim, "sigma_f": sigma_f}

    def reference(sim, sigma_f):
        return Feature(sigma_f=sigma_f).triggered(sim)

    def why(case):
        return "the paper's test is inclusive: sim(B) <= sigma_f switches" if case["sim"] == case["sigma_f"] else ""

    compare(feature_switch, reference, draw, edge_cases=[{"sim": a, "sigma_f": b} for a, b in edge], draws=cases,
            name="feature_switch", label="feature criterion (feature_switch)",
            seed=seed, why=why)


MISTAKES["check_feature_criterion"] = _answers("feature_switch", {
    "the test is inclusive: sim(B) <= sigma_f switches, so a strict < misses the exact ties":
        lambda sim, sigma_f: sim < sigma_f,
    "switch when the networks have drifted apart, at low similarity (sim <= sigma_f), not at high similarity":
        lambda sim, sigma_f: sim >= sigma_f,
    "the test is sim(B) <= sigma_f: both the direction (low similarity switches) and the tie are reversed here":
        lambda sim, sigma_f: sim > sigma_f,
    "sigma_f is the threshold: a similarity just below 1 is not enough to switch":
        lambda sim, sigma_f: sim < 1.0,
    "sigma_f is a threshold on the similarity itself, not on the distance 1 - sim":
        lambda sim, sigma_f: 1.0 - sim <= sigma_f,
    "a negative similarity (features pointing apart) is below every sigma_f: do not take abs(sim)":
        lambda sim, sigma_f: abs(sim) <= sigma_f,
})


# --- ex02: RSI (Sec. 5.2, Eq. 2) -----------------------------------------------------------------------


@_catalogued
def check_rsi(rsi, cases: int = 200, seed=None) -> None:
    """RSI (Eq. 2): `rsi(reward, cost, ref_reward, ref_cost, sigma=0.2)`, natural log, strict reward test.

    Costs here are always >= 1 switch; rewards may be negative or zero.
    """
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
            (100.0, 1.0, 20.0, 2.5, 0.9), (8.5, 10.0, 10.0, 1000.0, None)]
    names = ("reward", "cost", "ref_reward", "ref_cost", "sigma")

    def case(values):
        return {k: v for k, v in zip(names, values) if v is not None}

    def draw(rng):
        ref_reward = float(rng.choice([-1, 1, 1])) * float(10 ** rng.uniform(-1, 3))
        if rng.random() < 0.05:
            ref_reward = 0.0
        reward = ref_reward * (1 + float(rng.uniform(-0.6, 0.6))) + float(rng.normal(0, 0.1))
        ref_cost = float(np.round(10 ** rng.uniform(0, 6)))
        cost = float(max(1.0, np.round(ref_cost * 10 ** rng.uniform(-5, 0.5))))
        sigma = None if rng.random() < 0.5 else float(rng.choice([0.0, 0.1, 0.2, 0.5, rng.uniform(0, 0.9)]))
        return case((reward, cost, ref_reward, ref_cost, sigma))

    compare(rsi, _ref_rsi, draw, edge_cases=[case(e) for e in edge], draws=cases, invariants=[_rsi_values],
            name="rsi", label="RSI (rsi)", seed=seed)


def _rsi_values(case, got) -> str:
    """Invariant of Eq. 2: an indicator times ln(max(C^/C, 1)), so RSI is 0 or that log, never negative."""
    top = math.log(max(case["ref_cost"] / case["cost"], 1.0))
    if got < 0:
        return "RSI is never negative: ln(max(C^/C, 1)) >= 0"
    if math.isclose(got, 0.0, abs_tol=1e-9) or math.isclose(got, top, rel_tol=1e-7, abs_tol=1e-9):
        return ""
    return (f"Eq. 2 is an indicator times ln(max(C^/C, 1)), so RSI is 0 or {top:.6g} here (costs are counts of "
            f"switches, C >= 1); yours is neither")


def _rsi_with(*, log=math.log, strict=True, signed=True, floor=True, inverted=False, indicator=True,
              threshold=None, default_sigma=0.2):
    """A wrong RSI for the catalogue: Eq. 2 with one of its pieces changed."""
    def wrong(reward, cost, ref_reward, ref_cost, sigma=default_sigma):
        bar = threshold(ref_reward, sigma) if threshold else \
            (1 - (float(np.sign(ref_reward)) if signed else 1.0) * sigma) * ref_reward
        passed = reward > bar if strict else reward >= bar
        ratio = cost / ref_cost if inverted else ref_cost / cost
        value = log(max(ratio, 1.0) if floor else ratio)
        return value if (passed or not indicator) else 0.0
    return wrong


MISTAKES["check_rsi"] = _answers("rsi", {
    "Eq. 2 uses the natural log: math.log, not math.log10 (ln 15152 = 9.63)": _rsi_with(log=math.log10),
    "the reward test is strict: R > (1 - sign(R^) sigma) R^, and a reward exactly at the threshold fails":
        _rsi_with(strict=False),
    "with a negative R^ the threshold is (1 + sigma) R^: multiply sigma by sign(R^)": _rsi_with(signed=False),
    "RSI is never negative: ln(max(C^/C, 1)), so a criterion costlier than the reference scores 0":
        _rsi_with(floor=False),
    "the ratio is C^/C, the reference cost over the criterion's: fewer switches give a higher RSI":
        _rsi_with(inverted=True),
    "RSI is 0 when the reward drops by more than sigma: multiply by the indicator 1[R > (1 - sign(R^) sigma) R^]":
        _rsi_with(indicator=False),
    "the threshold is (1 - sign(R^) sigma) R^ (the reward may lose a fraction sigma), not sigma R^":
        _rsi_with(threshold=lambda r, s: s * r),
    "the paper's sigma_RSI is 0.2: keep it as the default": _rsi_with(default_sigma=0.1),
})


# --- ex03: SimHash and the visitation criterion (Sec. 4.4, Alg. 2) -------------------------------------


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


MISTAKES["check_visitation"] = _answers("is_switch_count", {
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


# --- ex04: information-matrix doubling (Sec. 4.4, Alg. 2) ----------------------------------------------


def _psi_streams(rng: np.random.Generator, cases: int):
    # (phi bits k, actions, max episode length, episodes, lam)
    fixed = [(0, 3, 1, 40, 1.0), (2, 2, 1, 120, 1.0), (4, 4, 3, 60, 1.0), (0, 1, 2, 20, 1.0),
             (8, 4, 6, 150, 2.0), (3, 3, 4, 100, 0.5)]
    drawn = [(int(rng.choice([1, 2, 4, 8])), int(rng.choice([1, 2, 4, 25])), int(rng.choice([1, 3, 8])),
              int(rng.integers(20, 150)), float(rng.choice([1.0, 1.0, 0.5, 2.0]))) for _ in range(cases)]
    yield ("dim=1, lam=1.0, psi = [0] at every step (Lambda_h never grows: no switch)", 1, 1.0,
           [(e, 0, np.array([0.0])) for e in range(5)])
    for i, (bits, actions, max_len, episodes, lam) in enumerate(fixed + drawn):
        if i == len(fixed):
            yield ("dim=1, lam=1.0, psi = [1] at every step (lambda_min = 1 + visits: exact ties at 2, 4 and 8)",
                   1, 1.0, [(e, 0, np.array([1.0])) for e in range(8)])
        patterns = rng.choice([-1.0, 1.0], size=(int(rng.integers(1, 6)), bits))  # repeated hashed states
        stream = []
        for e in range(episodes):
            for h in range(int(rng.integers(1, max_len + 1))):
                phi = patterns[rng.integers(len(patterns))] if rng.random() < 0.7 else rng.choice([-1.0, 1.0], bits)
                stream.append((e, h, np.concatenate([phi, [float(rng.integers(actions))]])))
        yield (f"dim={bits + 1} (k={bits} signs + action index), lam={lam}, episodes up to {max_len} steps",
               bits + 1, lam, stream)


@_catalogued
def check_info(info_class, cases: int = 20, seed=None) -> None:
    """Info: `info_class(dim, lam)` with `.observe(h, psi) -> bool` and `.on_switch()`, step by step.

    Lambda_h = lam I + sum psi psi^T over the visits at episode timestep h; observe switches when
    lambda_min(Lambda_h) >= 2 x lambda_min(Lambda_h) as it stood at the previous switch (lam I for an
    h not visited before it). The check calls on_switch() after every True, as the loop does.
    """
    run = _Run(f"info criterion ({_name(info_class)})", seed)
    for desc, dim, lam, stream in _psi_streams(run.rng, cases):
        with run.case():
            reference = Info(lam=lam)
            reference.reset_matrices(dim)
            student = run.call(info_class, f"{_name(info_class)}(dim={dim}, lam={lam})", dim, lam)
            switches = 0
            for k, (episode, h, psi) in enumerate(stream, start=1):
                decision = reference.observe_psi(h, psi)
                what = lambda: (  # noqa: E731  (written out only for a failure, in this step: most steps pass)
                    f"observe(h={h}, psi={_short(psi, 9)}) at step {k} (episode {episode}, switches so far: "
                    f"{switches}) of a stream with {desc}; lambda_min(Lambda_h) is now "
                    f"{reference.value[h]:.6g}, its reference {reference.reference[h]:.6g}")
                got = _as_bool(run, what, run.call(student.observe, what, h, psi.copy()))
                # lambda_min exactly at 2 x reference: for dim > 1 the eigen-solver's round-off may fall either
                # side, so either answer is right there and the reference follows the student's choice; for
                # dim = 1, lambda_min = lam + sum psi^2 is exact and a tie must switch (the test is >=).
                v, ref = reference.value[h], reference.reference[h]
                tie = dim > 1 and abs(v - 2 * ref) <= 1e-9 * max(1.0, abs(ref))
                if got != decision.switch and not tie:
                    run.fail(what, decision.switch, got)
                if got if tie else decision.switch:
                    reference.on_switch(k)
                    run.call(student.on_switch, f"on_switch() after step {k} of a stream with {desc}")
                    switches += 1
    run.passed()


# --- ex05: the silent bug (Alg. 1, line 7: theta_dep <- theta_onl) -------------------------------------


def _tiny_nets(rng: np.random.Generator, cases: int):
    """Pairs of small, differently initialised networks (torch's global RNG is left untouched)."""
    kinds = ["mlp", "layernorm", "dueling-like", "batchnorm"]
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
                elif kind == "batchnorm":  # buffers (running statistics) as well as parameters
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.BatchNorm1d(hidden), nn.ReLU(),
                                        nn.Linear(hidden, d_out))
                else:
                    net = nn.Sequential(nn.Linear(d_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                                        nn.ReLU(), nn.Linear(hidden, d_out))
                with torch.no_grad():  # give LayerNorm's affine parameters non-trivial values too
                    for p in net.parameters():
                        p.add_(0.1 * torch.randn_like(p))
                nets.append(net)
            with torch.no_grad():  # the online net has trained a little: its running statistics moved
                nets[1](torch.randn(32, d_in) * 2 + 1)
        yield f"{kind} {d_in}-{hidden}-{d_out}", d_in, nets[1], nets[0]


def _snapshot(net: nn.Module) -> dict:
    return {name: t.detach().clone() for name, t in net.state_dict().items()}


def _differences(net: nn.Module, snapshot: dict) -> list[str]:
    now = net.state_dict()
    return [name for name, t in snapshot.items() if name not in now or not torch.equal(now[name], t)]


def _first_entry(got: nn.Module, online: nn.Module, name: str) -> str:
    """The first differing entry of one tensor of two networks, with both values."""
    ours, theirs = got.state_dict().get(name), online.state_dict()[name]
    if ours is None or ours.shape != theirs.shape:
        mine = "missing" if ours is None else f"shape {tuple(ours.shape)}"
        return f" ({name}: {mine}, online's {tuple(theirs.shape)})"
    want, have = _numpy(theirs).astype(np.float64), _numpy(ours).astype(np.float64)
    return _difference(want, have, 0, 0).replace("\n  first difference", f"; in {name}, the first")


def _sgd_step(net: nn.Module, optimizer, x) -> None:
    optimizer.zero_grad()
    net(x).pow(2).mean().backward()
    optimizer.step()


def _shared(a: nn.Module, b: nn.Module) -> list[str]:
    """Names of a's parameters and buffers that live in the same memory as one of b's."""
    theirs = {t.untyped_storage().data_ptr() for t in b.state_dict().values() if t.numel()}
    return [name for name, t in a.state_dict().items() if t.numel() and t.untyped_storage().data_ptr() in theirs]


@_catalogued
def check_silent_bug(deploy, cases: int = 6, seed=None) -> None:
    """`deploy(deployed, online)` sets theta_dep <- theta_onl as a copy and returns the deployed network.

    For tiny networks: after deploy the two compute the same thing; an optimiser step on the online
    network then leaves the deployed one unchanged (no shared tensors); a second deploy makes them
    equal again. Nothing is trained beyond one SGD step per network.
    """
    run = _Run(f"deploy ({_name(deploy)})", seed)
    for desc, d_in, online, deployed in _tiny_nets(run.rng, cases):
        with run.case():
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
                    buffers = {name for name, _ in got.named_buffers()}
                    run.fail(what, "deployed parameters and buffers equal to online's",
                             f"they differ in {mismatched}{_first_entry(got, online, mismatched[0])}",
                             why="only buffers differ: BatchNorm's running statistics are part of theta too"
                             if set(mismatched) <= buffers else
                             "theta_dep <- theta_onl must copy every parameter and buffer")
                with torch.no_grad():  # in eval mode, so that the forward pass moves no running statistics
                    got.eval(), online.eval()
                    ours = run.call(got, f"the deployed network's forward pass after {what}", x)
                    same = isinstance(ours, torch.Tensor) and ours.shape == online(x).shape \
                        and torch.allclose(ours, online(x))
                    got.train(), online.train()
                if not same:
                    run.fail(what, "the deployed network to compute what online computes", "different outputs")
                deployed, deployed_after = got, _snapshot(got)

                # The online net keeps learning: one SGD step, in place, as any optimiser does.
                what = f"an online update after deploy #{round_} for two {desc} networks"
                run.call(_sgd_step, what, online, optimizer, x)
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
    run.passed()


# --- the catalogues of the stateful checks (see "known mistakes" above) ----------------------------------

def _cos_rows(a, b):
    return (a * b).sum(-1) / (a.norm(dim=-1) * b.norm(dim=-1))


def _inplace_similarity(f_dep, f_onl):
    f_dep /= f_dep.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    f_onl /= f_onl.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    both_zero = (f_dep == 0).all(-1) & (f_onl == 0).all(-1)
    return float(torch.where(both_zero, torch.ones(len(f_dep)), (f_dep * f_onl).sum(-1)).mean())


MISTAKES["check_feature_similarity"] = {
    "sim(B) is the mean of one cosine per state (Eq. 4): take it row by row (dim=-1), not on the flattened batch":
        {"batch_similarity": lambda a, b: float(torch.nn.functional.cosine_similarity(a.flatten(), b.flatten(), dim=0))},
    "Eq. 4 averages the per-state similarities over the batch: mean, not sum":
        {"batch_similarity": lambda a, b: float(_cos_rows(a, b).sum())},
    "the cosine divides the dot product by both norms (Eq. 3): a plain dot product depends on the scale":
        {"batch_similarity": lambda a, b: float((a * b).sum(-1).mean())},
    "each row is one state: take the cosine along the feature dimension (dim=-1), then the mean over states":
        {"batch_similarity": lambda a, b: float(torch.nn.functional.cosine_similarity(a, b, dim=0).mean())},
    "guard the division: an all-zero feature row (every ReLU off) has norm 0, and 0 / 0 is nan":
        {"batch_similarity": lambda a, b: float(_cos_rows(a, b).mean())},
    "torch's cosine_similarity scores two all-zero rows 0; two zero vectors are identical, similarity 1":
        {"batch_similarity": lambda a, b: float(torch.nn.functional.cosine_similarity(a, b, dim=-1).mean())},
    "normalise copies (a / a.norm(...)), not the inputs in place (/=): the criterion reuses the features":
        {"batch_similarity": _inplace_similarity},
}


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


MISTAKES["check_visitation"].update({
    "np.sign(0) is 0: a projection of exactly 0 counts as +1 (np.where(p >= 0, 1.0, -1.0))":
        {"phi": lambda A, x: np.sign(A @ np.ravel(x))},
    "a projection of exactly 0 counts as +1: test p >= 0, not p > 0":
        {"phi": lambda A, x: np.where(A @ np.ravel(x) > 0, 1.0, -1.0)},
    "flatten x first (g is np.ravel): A has one column per entry of the flattened state":
        {"phi": lambda A, x: np.where(A @ x >= 0, 1.0, -1.0)},
    "phi is a vector of signs, +1 or -1, not of bits 0 / 1":
        {"phi": lambda A, x: (A @ np.ravel(x) >= 0).astype(np.float64)},
    "hash the whole (stacked) state, not its first entry or frame":
        {"phi": lambda A, x: np.where(A @ np.ravel(np.asarray(x)[0]) >= 0, 1.0, -1.0)},
    "A is (k, D): project with A @ g(x), giving k signs, not with A.T":
        {"phi": lambda A, x: np.where(A.T @ np.ravel(x) >= 0, 1.0, -1.0)},
    "count the pair (phi(x), a): the same state with another action is another pair":
        {"counter": _counter(key=lambda A, obs, action: _signs(A, obs).tobytes())},
    "count hashed states: a rescaled copy of a state has the same signs phi(x), hence the same count":
        {"counter": _counter(key=lambda A, obs, action: (np.asarray(obs).tobytes(), int(action)))},
    "increment first, then test: the first visit of a pair (count 1) triggers":
        {"counter": _counter(before=True)},
    "keep one count per hashed pair (a dict keyed on (phi(x), a)), not one count of all visits":
        {"counter": _counter(shared=True)},
    "for discrete actions the key is (phi(x), a): hash the state alone (A has one column per state entry), "
    "then pair its signs with the action index":
        {"counter": _counter(key=lambda A, obs, action: _signs(A, np.append(np.ravel(obs), action)).tobytes())},
    "the counts are never reset: Alg. 2 counts every visit of the whole run":
        {"counter": _counter(reset=True)},
})


def _info(strict=False, own_bucket_only=False, never=False, shared=False, zeros=False, largest=False,
          first_visit=False):
    """A wrong InfoSwitch for the catalogue: the doubling rule with one piece changed."""
    class InfoSwitch:
        def __init__(self, dim, lam=1.0):
            self.dim, self.lam = dim, lam
            self.matrices, self.value, self.reference, self.seen_at, self.switches = {}, {}, {}, {}, 0

        def _stat(self, m):
            values = np.linalg.eigvalsh(m)
            return float(values[-1] if largest else values[0])

        def observe(self, h, psi):
            h = 0 if shared else h
            new = h not in self.matrices
            if new:
                self.matrices[h] = (0.0 if zeros else self.lam) * np.eye(self.dim)
                self.value[h] = self.reference[h] = self._stat(self.matrices[h])
            elif self.seen_at[h] < self.switches and not (never or own_bucket_only):
                self.reference[h] = self.value[h]
            self.seen_at[h] = self.switches
            self.matrices[h] += np.outer(psi, psi)
            self.value[h] = self._stat(self.matrices[h])
            if new and first_visit:
                self.reference[h] = self.value[h]
            fired = self.value[h] > 2 * self.reference[h] if strict else self.value[h] >= 2 * self.reference[h]
            if fired and own_bucket_only:
                self.reference[h] = self.value[h]
            return fired

        def on_switch(self):
            self.switches += 1
    return InfoSwitch


MISTAKES["check_info"] = {
    "the doubling test is inclusive: lambda_min >= 2 x reference (with one-entry psi the tie is exact)":
        {"info_class": _info(strict=True)},
    "a switch resets the reference of every h (Lambda_h as it stood then), not only of the h that fired":
        {"info_class": _info(own_bucket_only=True)},
    "after a switch the reference is lambda_min(Lambda_h) at that switch, not the starting lam":
        {"info_class": _info(never=True)},
    "keep one matrix Lambda_h per episode timestep h, not one for all steps":
        {"info_class": _info(shared=True)},
    "Lambda_h starts at lam x I, so lambda_min starts at lam, not 0":
        {"info_class": _info(zeros=True)},
    "the criterion tracks the smallest eigenvalue (the least explored direction), not the largest":
        {"info_class": _info(largest=True)},
    "an h first visited since the previous switch had Lambda_h = lam I at that switch: its reference is lam, "
    "not lambda_min after this first visit": {"info_class": _info(first_visit=True)},
}


def _rebind_data(deployed, online):
    for d, o in zip(deployed.parameters(), online.parameters()):
        d.data = o.data
    return deployed


def _reversed_copy(deployed, online):
    with torch.no_grad():
        for d, o in zip(deployed.parameters(), online.parameters()):
            o.copy_(d)
    return deployed


def _weights_only(deployed, online):
    with torch.no_grad():
        for (name, d), o in zip(deployed.named_parameters(), online.parameters()):
            if name.endswith("weight") and d.dim() > 1:
                d.copy_(o)
    return deployed


def _copy_with_grad(deployed, online):
    for d, o in zip(deployed.parameters(), online.parameters()):
        d.copy_(o)
    return deployed


def _rebind_loop_variable(deployed, online):
    for d, o in zip(deployed.parameters(), online.parameters()):
        d = o.detach().clone()  # noqa: F841  (the mistake: the name is rebound, the tensor untouched)
    return deployed


def _params_only(deployed, online):
    with torch.no_grad():
        for d, o in zip(deployed.parameters(), online.parameters()):
            d.copy_(o)
    return deployed



MISTAKES["check_silent_bug"] = {
    "partial fix: the parameters are copied, but not the buffers (BatchNorm's running statistics are part "
    "of theta too): copy the whole state_dict": {"deploy": _params_only},
    "returning online makes the deployed network the online one: it then follows every update":
        {"deploy": lambda deployed, online: online},
    "d.data = o.data rebinds the tensor, so the two networks share memory: copy the values, d.copy_(o)":
        {"deploy": _rebind_data},
    "deploy copies online into deployed (theta_dep <- theta_onl), not deployed into online":
        {"deploy": _reversed_copy},
    "copy every parameter: the biases (and LayerNorm's affine terms) too, not only the weight matrices":
        {"deploy": _weights_only},
    "copy_ into a parameter needs torch.no_grad(): the copy is not part of any gradient":
        {"deploy": _copy_with_grad},
    "nothing reached deployed (assigning to a loop variable, d = o.clone(), changes nothing): copy into its "
    "tensors, d.copy_(o)":
        {"deploy": _rebind_loop_variable},
}


# --- ex06: the C51 projection (Bellemare et al. 2017; App. B.1's distributional Rainbow) ----------------

def _projection_cases(rng: np.random.Generator):
    atoms = int(rng.choice([5, 11, 51]))
    v_min, v_max = [(-10.0, 10.0), (-1.0, 3.0), (0.0, 5.0)][int(rng.integers(3))]
    batch = int(rng.integers(1, 33))
    logits = rng.normal(0, 2, (batch, atoms))
    probs = np.exp(logits - logits.max(-1, keepdims=True))
    width = v_max - v_min
    returns = torch.as_tensor(rng.uniform(v_min - 0.5 * width, v_max + 0.5 * width, batch), dtype=torch.float32)
    discounts = torch.as_tensor(rng.choice([0.0, 0.99 ** 3, 0.99, float(rng.random())], batch), dtype=torch.float32)
    return {"next_probs": torch.as_tensor(probs / probs.sum(-1, keepdims=True), dtype=torch.float32),
            "returns": returns, "discounts": discounts,
            "support": torch.linspace(v_min, v_max, atoms)}


def _projection_edges():
    support = torch.linspace(-10.0, 10.0, 51)
    uniform = torch.full((1, 51), 1 / 51)
    peaked = torch.zeros(2, 51)
    peaked[:, 25] = 1.0
    return [
        {"next_probs": uniform, "returns": torch.tensor([2.0]), "discounts": torch.tensor([0.0]),
         "support": support},                                      # terminal, G exactly on an atom: l == u
        {"next_probs": peaked, "returns": torch.tensor([0.3, -0.3]), "discounts": torch.tensor([0.99, 0.99]),
         "support": support},                                      # between two atoms
        {"next_probs": uniform, "returns": torch.tensor([25.0]), "discounts": torch.tensor([0.99]),
         "support": support},                                      # beyond v_max: clamped
        {"next_probs": uniform, "returns": torch.tensor([-25.0]), "discounts": torch.tensor([0.5]),
         "support": support},                                      # beyond v_min
    ]


@_catalogued
def check_c51_projection(project, cases: int = 50, seed=None) -> None:
    """`project(next_probs, returns, discounts, support)` -> (B, atoms): the target distribution of C51.

    The atoms T z_j = G + discount z_j, clamped to [v_min, v_max], split their probability between the two
    neighbouring support points in proportion to closeness; an atom that lands exactly on a support point
    gives it all of its mass. Compared within 1e-5 with `agents.rainbow.project_distribution`.
    """
    from .agents.rainbow import project_distribution
    compare(project, project_distribution, _projection_cases, edge_cases=_projection_edges(), draws=cases,
            invariants=[_a_distribution_per_row], name="project", label="C51 projection (project)", seed=seed,
            rel_tol=1e-5, abs_tol=1e-6)


def _a_distribution_per_row(case, got) -> str:
    """Invariant of the projection: each row of the target is a distribution (mass 1, nothing negative)."""
    sums, notes = got.sum(-1), []
    row = int(np.argmax(np.abs(sums - 1)))
    if abs(sums[row] - 1) > 1e-4:
        notes.append(f"row {row} of your target sums to {sums[row]:.6g}: a projection moves probability, it never "
                     f"loses or adds any (every row sums to 1)")
    if got.min() < -1e-6:
        notes.append(f"your target holds a negative probability ({got.min():.4g})")
    return "; ".join(notes)


def _c51_with(*, clamp=True, exact=True, swapped=False, discounted=True, scaled=True, accumulate=True,
              nearest=False, next_atom=None):
    """A wrong C51 projection for the catalogue: Alg. 1 of Bellemare et al. with one piece changed."""
    def wrong(next_probs, returns, discounts, support):
        atoms = support.numel()
        v_min, v_max = float(support[0]), float(support[-1])
        dz = (v_max - v_min) / (atoms - 1)
        tz = returns[:, None] + (discounts[:, None] if discounted else 1.0) * support[None, :]
        if clamp:
            tz = tz.clamp(v_min, v_max)
        b = (tz - v_min) / (dz if scaled else 1.0)
        b = b.clamp(0, atoms - 1) if clamp else b
        lower, upper = (b.round(), b.round()) if nearest else (b.floor(), b.ceil())
        whole = exact
        if next_atom:  # u = l + 1 (then l == u never happens inside the support, and no l == u term is written)
            upper, whole = (lower + 1).clamp(max=atoms - 1) if next_atom == "clamped" else lower + 1, False
        w_lower = (upper - b) + ((lower == upper).to(b.dtype) if whole else 0)
        w_upper = b - lower
        if swapped:
            w_lower, w_upper = w_upper + ((lower == upper).to(b.dtype) if exact else 0), upper - b
        offset = (torch.arange(len(b)) * atoms)[:, None]
        target = torch.zeros(len(b) * atoms)
        for index, weight in ((lower, w_lower), (upper, w_upper)):
            flat_index, flat_mass = (index.long() + offset).flatten(), (next_probs * weight).flatten()
            if accumulate:
                target.index_add_(0, flat_index, flat_mass)
            else:
                target[flat_index] = flat_mass
        return target.view(len(b), atoms)
    return wrong


MISTAKES["check_c51_projection"] = _answers("project", {
    "clamp T z = G + discount z to [v_min, v_max] first: atoms beyond the support belong on its end points":
        _c51_with(clamp=False),
    "when T z lands exactly on a support point, l == u and both weights (u - b, b - l) are 0: give that point "
    "the whole mass": _c51_with(exact=False),
    "the nearer support point gets more of the mass: l gets (u - b) and u gets (b - l), not the other way round":
        _c51_with(swapped=True),
    "T z = G + discount z: scale the support by the discount (gamma^n, or 0 at a terminal state)":
        _c51_with(discounted=False),
    "b = (T z - v_min) / delta_z is a position counted in atoms: divide by the spacing delta_z":
        _c51_with(scaled=False),
    "several atoms can land between the same two support points: accumulate their mass (index_add_), do not "
    "overwrite it": _c51_with(accumulate=False),
    "split each atom's mass between its two neighbours in proportion to closeness, not all to the nearest one":
        _c51_with(nearest=True),
    "u = l + 1, clamped to N - 1, loses the mass at v_max: there b = N - 1, so l = u = N - 1 and both weights "
    "(u - b, b - l) are 0; take u = ceil(b) and give l the whole mass when l == u":
        _c51_with(next_atom="clamped"),
    "u = l + 1 runs off the support at v_max (b = N - 1 gives u = N): take u = ceil(b) and give l the whole "
    "mass when l == u": _c51_with(next_atom="unclamped"),
})


# --- ex07: the tanh-Gaussian log-probability of SAC (App. B's SAC; Haarnoja et al. 2018, App. C) --------

def _log_prob_cases(rng: np.random.Generator):
    batch, dim = int(rng.integers(1, 17)), int(rng.integers(1, 7))
    mean = rng.normal(0, 1.5, (batch, dim))
    log_std = rng.uniform(-5, 2, (batch, dim))
    u = mean + np.exp(log_std) * rng.standard_normal((batch, dim))
    if rng.random() < 0.3:  # saturated tanh: |u| far beyond where tanh(u) rounds to +-1 in float32
        u[0, 0] = float(rng.choice([-1, 1])) * float(rng.uniform(10, 20))
    return {k: torch.as_tensor(v, dtype=torch.float32) for k, v in (("u", u), ("mean", mean), ("log_std", log_std))}


@_catalogued
def check_tanh_log_prob(log_prob, cases: int = 50, seed=None) -> None:
    """`log_prob(u, mean, log_std)` -> (B,): log pi(tanh(u)) for u ~ N(mean, exp(log_std)^2), summed over dims.

    Inputs are float32 tensors (B, d). Compared within 1e-4 with `agents.sac.tanh_gaussian_log_prob`,
    finite for every u (the cases include |u| up to 20, where tanh(u) is +-1 in float32).
    """
    from .agents.sac import tanh_gaussian_log_prob
    edge = [{"u": torch.zeros(1, 1), "mean": torch.zeros(1, 1), "log_std": torch.zeros(1, 1)},
            {"u": torch.tensor([[0.5, -1.0]]), "mean": torch.tensor([[0.0, 0.3]]), "log_std": torch.tensor([[-1.0, 0.5]])},
            {"u": torch.tensor([[12.0]]), "mean": torch.tensor([[11.0]]), "log_std": torch.tensor([[0.0]])}]
    compare(lambda u, mean, log_std: log_prob(u, mean, log_std),
            lambda u, mean, log_std: tanh_gaussian_log_prob(u, mean, log_std), _log_prob_cases, edge_cases=edge,
            draws=cases, invariants=[_finite], name="log_prob", label=f"tanh-Gaussian log pi ({_name(log_prob)})",
            seed=seed, rel_tol=1e-4, abs_tol=1e-4)


def _finite(case, got) -> str:
    """Invariant of a log-density of a sampled action: a finite number."""
    if np.isfinite(got).all():
        return ""
    index = tuple(int(i) for i in np.argwhere(~np.isfinite(got))[0])
    return f"your value at index {index} is {got[index]}: the log-density of an action that was sampled is finite"


def _log_prob_with(*, correction=-1.0, stable=True, eps=0.0, summed=True, std_for_log_std=False, constant=True,
                   at_tanh=False):
    """A wrong tanh-Gaussian log-probability for the catalogue."""
    def wrong(u, mean, log_std):
        x = torch.tanh(u) if at_tanh else u
        std = log_std if std_for_log_std else torch.exp(log_std)
        gaussian = -0.5 * ((x - mean) / std) ** 2 - (torch.log(std) if std_for_log_std else log_std)
        gaussian = gaussian - (0.5 * math.log(2 * math.pi) if constant else 0.0)
        if stable and not eps:
            log_det = 2.0 * (math.log(2.0) - u - torch.nn.functional.softplus(-2.0 * u))
        else:
            log_det = torch.log(1 - torch.tanh(u) ** 2 + eps)
        out = gaussian + correction * log_det
        return out.sum(-1) if summed else out
    return wrong


MISTAKES["check_tanh_log_prob"] = _answers("log_prob", {
    "a = tanh(u) changes the density: subtract log(1 - tanh(u)^2) per dimension (the change of variables)":
        _log_prob_with(correction=0.0),
    "the change of variables subtracts log |da/du| = log(1 - tanh(u)^2); adding it has the wrong sign":
        _log_prob_with(correction=+1.0),
    "log(1 - tanh(u)^2) is -inf once tanh(u) rounds to +-1 (|u| above about 9 in float32): use the exact "
    "2 (log 2 - u - softplus(-2u))": _log_prob_with(stable=False),
    "log(1 - tanh(u)^2 + eps) is biased by eps and caps the correction for large |u|: use the exact softplus form":
        _log_prob_with(stable=False, eps=1e-6),
    "log pi of a d-dimensional action is the sum over its dimensions: return one number per sample (sum(-1))":
        _log_prob_with(summed=False),
    "log_std is log sigma: sigma = exp(log_std), and the density's -log sigma term is -log_std":
        _log_prob_with(std_for_log_std=True),
    "the Gaussian log-density has the constant -0.5 log(2 pi) in each dimension": _log_prob_with(constant=False),
    "the Gaussian is over u, before the tanh: evaluate N(u; mean, sigma^2), then correct for the tanh":
        _log_prob_with(at_tanh=True),
})


# --- ex08: KL of two diagonal Gaussians, the policy criterion's delta for SAC (Sec. 4.2; protocol §2) -----

def _kl_cases(rng: np.random.Generator):
    shape = (int(rng.integers(1, 33)), int(rng.integers(1, 7)))
    mean_p = rng.normal(0, 1, shape)
    mean_q = mean_p + rng.normal(0, float(rng.choice([0.01, 0.3, 2.0])), shape)
    log_std_p = rng.uniform(-3, 1, shape)
    log_std_q = log_std_p + rng.normal(0, float(rng.choice([0.01, 0.5])), shape)
    return {k: torch.as_tensor(v, dtype=torch.float32) for k, v in
            (("mean_p", mean_p), ("log_std_p", log_std_p), ("mean_q", mean_q), ("log_std_q", log_std_q))}


@_catalogued
def check_gaussian_kl(kl, cases: int = 50, seed=None) -> None:
    """`kl(mean_p, log_std_p, mean_q, log_std_q)` -> KL(N_p || N_q) per dimension, the shape of its inputs.

    Compared within 1e-5 with `criteria.functional.gaussian_kl` (the policy criterion averages it).
    """
    z = torch.zeros(1, 1)
    edge = [{"mean_p": z, "log_std_p": z, "mean_q": z, "log_std_q": z},                       # equal: 0
            {"mean_p": torch.tensor([[1.0]]), "log_std_p": z, "mean_q": z, "log_std_q": z},     # mean shift: 1/2
            {"mean_p": z, "log_std_p": torch.tensor([[0.5]]), "mean_q": z, "log_std_q": z},     # p wider than q
            {"mean_p": z, "log_std_p": z, "mean_q": z, "log_std_q": torch.tensor([[0.5]])}]     # q wider than p
    from .criteria.functional import gaussian_kl
    compare(kl, gaussian_kl, _kl_cases, edge_cases=edge, draws=cases, invariants=[_kl_not_negative], name="kl",
            label=f"KL of diagonal Gaussians ({_name(kl)})", seed=seed, rel_tol=1e-5, abs_tol=1e-5)


def _kl_not_negative(case, got) -> str:
    """Invariant of a KL divergence: it is >= 0 (0 where the two Gaussians are equal)."""
    if not np.nanmin(got) < -1e-6:
        return ""
    index = tuple(int(i) for i in np.unravel_index(np.nanargmin(got), got.shape))
    return f"your KL is negative at index {index} ({got[index]:.4g}): a KL divergence is never negative"


def _kl_with(*, reverse=False, std_ratio=False, half=True, log_sign=1.0, mean_scaled=True, summed=False):
    def wrong(mean_p, log_std_p, mean_q, log_std_q):
        if reverse:
            mean_p, log_std_p, mean_q, log_std_q = mean_q, log_std_q, mean_p, log_std_p
        power = 1 if std_ratio else 2
        var_p, var_q = torch.exp(power * log_std_p), torch.exp(power * log_std_q)
        shift = (mean_p - mean_q) ** 2 / ((2 * var_q) if mean_scaled else 2.0)
        out = log_sign * (log_std_q - log_std_p) + var_p / (2 * var_q) + shift - (0.5 if half else 0.0)
        return out.sum(-1) if summed else out
    return wrong


MISTAKES["check_gaussian_kl"] = _answers("kl", {
    "the KL is not symmetric: KL(p || q) has p's variance over q's (var_p / var_q), not the reverse":
        _kl_with(reverse=True),
    "the ratio uses variances, sigma^2 = exp(2 log_std), not standard deviations": _kl_with(std_ratio=True),
    "the KL of two equal Gaussians is 0: each dimension ends with - 1/2": _kl_with(half=False),
    "the log term is log(sigma_q / sigma_p) = log_std_q - log_std_p, not its negative": _kl_with(log_sign=-1.0),
    "the mean difference counts in q's variance: (mean_p - mean_q)^2 / (2 sigma_q^2)": _kl_with(mean_scaled=False),
    "return the KL per dimension, the shape of the inputs: the policy criterion averages it itself":
        _kl_with(summed=True),
})


# --- ex09: the truncation hunt (a time limit is not a terminal state; Sec. 5.1's episode caps) -------------

def _chain_cases(rng: np.random.Generator):
    n = int(rng.integers(2, 9))
    P = rng.random((n, n)) * (rng.random((n, n)) < 0.6)
    P[np.arange(n), rng.integers(0, n, n)] += 0.1                # every row has somewhere to go
    P /= P.sum(1, keepdims=True)
    terminal = rng.random(n) < 0.3
    return {"P": P, "rewards": rng.normal(0, 1, n), "terminal": terminal, "gamma": float(rng.choice([0.5, 0.9, 0.99]))}


def _exact_values(P, rewards, terminal, gamma):
    P, rewards, terminal = np.asarray(P, float), np.asarray(rewards, float), np.asarray(terminal, bool)
    live = np.where(terminal[:, None], 0.0, P)
    return np.linalg.solve(np.eye(len(rewards)) - gamma * live, np.where(terminal, 0.0, rewards))


@_catalogued
def check_exact_values(exact_values, cases: int = 50, seed=None) -> None:
    """`exact_values(P, rewards, terminal, gamma)` -> V with V(s) = r(s) + gamma sum_s' P(s, s') V(s') and V = 0 at
    terminal states (the episode is over there): the measuring device of the truncation hunt."""
    P = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]])
    edge = [{"P": P, "rewards": np.array([1.0, 1.0, 1.0]), "terminal": np.array([False, False, True]), "gamma": 0.9},
            {"P": np.array([[1.0]]), "rewards": np.array([1.0]), "terminal": np.array([False]), "gamma": 0.5}]
    compare(exact_values, _exact_values, _chain_cases, edge_cases=edge, draws=cases, name="exact_values",
            label=f"exact values ({_name(exact_values)})", seed=seed, rel_tol=1e-6, abs_tol=1e-8)


def _sweeps(P, rewards, terminal, gamma, sweeps=10):
    live, r = np.where(np.asarray(terminal)[:, None], 0.0, P), np.where(terminal, 0.0, rewards)
    v = np.zeros(len(rewards))
    for _ in range(sweeps):
        v = r + gamma * live @ v
    return v


MISTAKES["check_exact_values"] = _answers("exact_values", {
    "a terminal state has value 0, the episode is over there: zero its row of P and its reward":
        lambda P, rewards, terminal, gamma: np.linalg.solve(np.eye(len(rewards)) - gamma * np.asarray(P), rewards),
    "P[s, s'] is the probability of going from s to s': V = r + gamma P V uses P itself, not P.T":
        lambda P, rewards, terminal, gamma: _exact_values(np.asarray(P).T, rewards, terminal, gamma),
    "V = r + gamma P V means (I - gamma P) V = r: the sign is minus":
        lambda P, rewards, terminal, gamma: _exact_values(P, rewards, terminal, -gamma),
    "10 Bellman sweeps give the 10-step value: solve the linear system, or iterate until it converges":
        _sweeps,
    "only the future is discounted: r + gamma P V, not gamma (r + P V)":
        lambda P, rewards, terminal, gamma: _exact_values(P, gamma * np.asarray(rewards, float), terminal, gamma),
    "V(s) starts with the reward of the step taken from s: r + gamma P V, not gamma P V alone":
        lambda P, rewards, terminal, gamma: _exact_values(P, rewards, terminal, gamma)
        - np.where(terminal, 0.0, rewards),
})


def _td_cases(rng: np.random.Generator):
    n, batch = int(rng.integers(3, 10)), int(rng.integers(1, 65))
    next_states = rng.integers(0, n, batch)
    ended = rng.random(batch) < 0.4
    terminated = ended & (rng.random(batch) < 0.5)
    truncated = ended & ~terminated
    final_states = np.where(ended, rng.integers(0, n, batch), next_states)  # the real last state of an episode
    next_states = np.where(ended, 0, next_states)                          # after an auto-reset: the start state
    return {"rewards": rng.normal(0, 1, batch), "next_states": next_states, "final_states": final_states,
            "terminated": terminated, "truncated": truncated, "values": rng.normal(5, 2, n),
            "gamma": float(rng.choice([0.9, 0.99]))}


def _td_reference(rewards, next_states, final_states, terminated, truncated, values, gamma):
    return np.asarray(rewards, float) + gamma * np.asarray(values)[final_states] * (1.0 - np.asarray(terminated, float))


@_catalogued
def check_td_targets(td_targets, cases: int = 50, seed=None) -> None:
    """`td_targets(rewards, next_states, final_states, terminated, truncated, values, gamma)` -> the one-step TD
    targets: bootstrap from the real last state of the transition (final_states, which differs from
    next_states after an auto-reset), everywhere except where the episode terminated."""
    compare(td_targets, _td_reference, _td_cases, draws=cases, name="td_targets",
            label=f"TD targets ({_name(td_targets)})", seed=seed, rel_tol=1e-9, abs_tol=1e-9)


def _targets_with(*, stop=("terminated", "truncated"), source="final_states", mask_reward=False, discount_reward=False):
    def wrong(rewards, next_states, final_states, terminated, truncated, values, gamma):
        flags = {"terminated": np.asarray(terminated, bool), "truncated": np.asarray(truncated, bool)}
        ended = np.zeros(len(rewards), bool)
        for name in stop:
            ended |= flags[name]
        states = final_states if source == "final_states" else next_states
        keep = 1.0 - ended
        future = gamma * np.asarray(values)[states] * keep
        reward = np.asarray(rewards, float) * (keep if mask_reward else 1.0)
        return gamma * reward + future if discount_reward else reward + future
    return wrong


MISTAKES["check_td_targets"] = _answers("td_targets", {
    "not fixed: a time limit is not a terminal state, so a truncated step still has a future; stop bootstrapping "
    "only where terminated": _targets_with(source="next_states"),
    "partial fix: you bootstrap at truncation, but from next_states, which after the auto-reset is the next "
    "episode's first state; bootstrap from final_states": _targets_with(stop=("terminated",), source="next_states"),
    "over-fixed: a terminated step has no future, keep the (1 - terminated) mask": _targets_with(stop=()),
    "the flags are swapped: termination ends the return, truncation does not; mask with terminated":
        _targets_with(stop=("truncated",)),
    "the reward of the last step still counts: mask only the bootstrap term, not r":
        _targets_with(stop=("terminated",), mask_reward=True),
    "the reward of this step is not discounted: r + gamma V(s'), not gamma (r + V(s'))":
        _targets_with(stop=("terminated",), discount_reward=True),
})


# --- ex05's measurement: did the deployed network change? (Eq. 1 counts the steps at which pi_dep changed) --

@_catalogued
def check_change_detector(snapshot, changed, cases: int = 8, seed=None) -> None:
    """`snapshot(net)` records a network's whole state; `changed(before, net)` says whether net differs from it.

    Tried on tiny networks: after nothing; after rebinding a parameter to an equal copy (no change); after
    in-place updates of the first layer, of the last bias and a tiny one (1e-6); and, for BatchNorm, after a
    training-mode forward pass, which moves only the running statistics (buffers).
    """
    run = _Run(f"change detector ({_name(snapshot)}, {_name(changed)})", seed)
    for desc, d_in, net, _ in _tiny_nets(run.rng, cases):
        params = list(net.parameters())
        steps = [("nothing done", False, lambda: None),
                 ("a parameter rebound to an equal copy (p.data = p.data.clone())", False,
                  lambda: setattr(params[0], "data", params[0].data.clone())),
                 ("the first layer's weights += 1, in place", True, lambda: params[0].add_(1.0)),
                 ("the last layer's bias += 1, in place", True, lambda: params[-1].add_(1.0)),
                 ("the first layer's weights += 1e-6, in place (a small update)", True, lambda: params[0].add_(1e-6))]
        if any(True for _ in net.buffers()):
            steps.append(("a training-mode forward pass (it moves BatchNorm's running statistics only)", True,
                          lambda: net(torch.randn(16, d_in) * 3)))
        for what, expected, act in steps:
            with run.case():
                what = f"{what}, on a {desc} network"
                before = run.call(snapshot, f"snapshot(net) before: {what}", net)
                with torch.no_grad():
                    act()
                got = _as_bool(run, what, run.call(changed, f"changed(before, net) after: {what}", before, net))
                if got != expected:
                    run.fail(f"changed(before, net) after: {what}", expected, got)
    run.passed()


MISTAKES["check_change_detector"] = {
    "a snapshot must copy the values (clone): a reference sees every later in-place change too":
        {"snapshot": lambda net: dict(net.state_dict()),
         "changed": lambda before, net: any(not torch.equal(t, net.state_dict()[k]) for k, t in before.items())},
    "compare values, not identities: an in-place update keeps the same tensor, and an equal copy is no change":
        {"snapshot": lambda net: [t.data_ptr() for t in net.state_dict().values()],
         "changed": lambda before, net: before != [t.data_ptr() for t in net.state_dict().values()]},
    "compare every tensor of the network, not only the first layer's":
        {"snapshot": lambda net: next(net.parameters()).detach().clone(),
         "changed": lambda before, net: not torch.equal(before, next(net.parameters()))},
    "an update can be tiny (a learning rate of 1e-4 times a small gradient): compare exactly (torch.equal), not "
    "within a tolerance": {"snapshot": lambda net: {k: t.clone() for k, t in net.state_dict().items()},
                           "changed": lambda before, net: any(not torch.allclose(t.float(), net.state_dict()[k].float(),
                                                                                 atol=1e-4)
                                                              for k, t in before.items())},
    "the network's state includes its buffers (BatchNorm's running statistics): compare state_dict(), not only "
    "parameters()": {"snapshot": lambda net: [p.detach().clone() for p in net.parameters()],
                     "changed": lambda before, net: any(not torch.equal(a, b) for a, b in zip(before, net.parameters()))},
}



# --- ex10: the frame-stack hunt (App. B: 4 stacked frames or states per observation) ------------------------

def _stack_cases(rng: np.random.Generator):
    steps, dim, k = int(rng.integers(1, 40)), int(rng.integers(1, 4)), int(rng.choice([2, 3, 4]))
    starts = rng.random(steps) < 0.2
    starts[0] = True
    return {"frames": rng.integers(1, 9, (steps, dim)).astype(np.float32), "episode_starts": starts, "k": k}


def _reference_stacks(frames, episode_starts, k):
    from .replay import FrameStack
    stacker = FrameStack(k, np.asarray(frames).shape[1:], np.float32)
    return np.stack([stacker.reset(f) if start else stacker.push(f) for f, start in zip(frames, episode_starts)])


@_catalogued
def check_frame_stacks(stack_frames, cases: int = 50, seed=None) -> None:
    """`stack_frames(frames, episode_starts, k)` -> (T, k, ...): the k newest frames up to each step, newest last,
    zeros before the episode's first frame, as the agent's `replay.FrameStack` builds them while it plays."""
    f = np.arange(1, 8, dtype=np.float32)[:, None]
    edge = [{"frames": f, "episode_starts": np.array([1, 0, 0, 1, 0, 0, 0], bool), "k": 4},
            {"frames": f[:3], "episode_starts": np.array([1, 1, 1], bool), "k": 2}]
    compare(stack_frames, _reference_stacks, _stack_cases, edge_cases=edge, draws=cases, name="stack_frames",
            label=f"frame stacks ({_name(stack_frames)})", seed=seed, rel_tol=0, abs_tol=0)


def _stacks_with(*, cut="start", pad="zeros", newest_last=True):
    def wrong(frames, episode_starts, k):
        frames, starts = np.asarray(frames), np.asarray(episode_starts, bool).copy()
        flagged = starts.copy()
        if cut in ("late", "patched"):
            starts = np.concatenate([[True], starts[:-1]])
        elif cut == "early":
            starts = np.concatenate([starts[1:], [False]])
            starts[0] = True
        elif cut == "first only":
            starts = np.zeros_like(starts)
            starts[0] = True
        elif cut == "never":
            starts = np.zeros_like(starts)
        out, begin = [], 0
        for t in range(len(frames)):
            begin = t if starts[t] else begin
            rows = []
            for j in range(t - k + 1, t + 1):
                if cut == "never":  # plain indexing: a negative index wraps round to the end of the buffer
                    rows.append(frames[j % len(frames)])
                elif j >= begin and j >= 0:
                    rows.append(frames[j])
                else:
                    rows.append(frames[begin] if pad == "first" else np.zeros_like(frames[0]))
            if cut == "patched" and flagged[t]:  # the cut left late, only the flagged step's own stack zeroed
                rows = [np.zeros_like(frames[0])] * (k - 1) + [frames[t]]
            out.append(np.stack(rows if newest_last else rows[::-1]))
        return np.stack(out)
    return wrong


MISTAKES["check_frame_stacks"] = _answers("stack_frames", {
    "not fixed: a stack must not reach back past its episode's first frame (nor, at the start of the buffer, "
    "wrap round to its end)": _stacks_with(cut="never"),
    "partial fix: every episode start cuts the stack, not only the first one at t = 0": _stacks_with(cut="first only"),
    "partial fix: the stack at a start flag is right, but the cut itself is still one step late, so the "
    "episode's second step loses its first frame; move the cut (begin = t) to the flagged step":
        _stacks_with(cut="patched"),
    "cut one step late: at an episode's first step the stack still holds the previous episode's last frame; the "
    "start flag marks the new episode's first frame": _stacks_with(cut="late"),
    "cut one step early: the frame just before a start flag is still the previous episode's, and its stack is "
    "whole": _stacks_with(cut="early"),
    "before an episode's first frame there is nothing: pad with zeros (as FrameStack does), not with copies of "
    "the first frame": _stacks_with(pad="first"),
    "the newest frame goes last: stack[t][-1] is frames[t]": _stacks_with(newest_last=False),
})


def _reference_leaks(stacked_ids):
    ids = np.asarray(stacked_ids)
    return ((ids != 0) & (ids != ids[:, -1:])).any(axis=1)


@_catalogued
def check_leak_detector(leaky_rows, cases: int = 50, seed=None) -> None:
    """`leaky_rows(stacked_ids)` -> (T,) bool: rows of a (T, k) array of episode ids (0 = padding) that hold a frame
    of another episode than their newest one."""
    def draw(rng):
        return {"stacked_ids": _leak_ids(rng)}

    edge = [{"stacked_ids": np.array([[0, 0, 0, 1], [0, 0, 1, 1], [1, 1, 1, 2], [1, 1, 2, 2], [0, 2, 2, 2]])}]
    compare(lambda stacked_ids: leaky_rows(stacked_ids), _reference_leaks, draw, edge_cases=edge, draws=cases,
            name="leaky_rows", label=f"leak detector ({_name(leaky_rows)})", seed=seed, rel_tol=0, abs_tol=0)


def _leak_ids(rng: np.random.Generator) -> np.ndarray:
    """Episode ids (from 1) stacked by a stacker that may leak, zeros where it padded."""
    steps, k = int(rng.integers(2, 30)), int(rng.choice([2, 3, 4]))
    starts = np.concatenate([[True], rng.random(steps - 1) < 0.25])
    ids = np.cumsum(starts).astype(np.float32)[:, None]
    cut = str(rng.choice(["never", "start", "late", "first only"]))
    return _stacks_with(cut=cut)(ids, starts, k)[:, :, 0]


MISTAKES["check_leak_detector"] = _answers("leaky_rows", {
    "zeros are padding, not another episode: a row that starts with zeros and then holds only its own episode "
    "does not leak": lambda ids: (np.asarray(ids) != np.asarray(ids)[:, -1:]).any(axis=1),
    "a leak can hide in the middle of a row (after the padding): compare every frame with the newest, not only "
    "the oldest one": lambda ids: (np.asarray(ids)[:, 0] != 0) & (np.asarray(ids)[:, 0] != np.asarray(ids)[:, -1]),
    "a row leaks when it holds another episode than its newest frame's; comparing with the row before is "
    "something else": lambda ids: np.concatenate([[False], (np.asarray(ids)[1:, -1] != np.asarray(ids)[:-1, -1])]),
})

