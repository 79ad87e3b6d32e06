"""The comparison engine of the exercise self-checks (`lsrl_lab.checks`): the machinery every check shares.

A check runs the student's code through a `_Run` (its seeded generator, its case counter, its failure messages),
or through `compare` for a pure function; `_catalogued` makes a check function a shipped check (its failures end
as one `CheckFailure`, judged against its known mistakes and, for a hunt, followed by its HUNT_HINTS). The
exercises' own checks, with their catalogues, are the modules beside this one, one per exercise of `exercises/`
(`ex01_fix_and_feature.py`, ..., `ex10_frame_stack_hunt.py`); each registers its known mistakes with
`register_mistakes` (see "known mistakes" below).
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import io
import itertools
import math
import os
import re

import numpy as np
import torch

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


_PACKAGE = os.path.dirname(os.path.abspath(__file__)) + os.sep
"""The folder of the checks' modules: their frames are the checker's, never shown to the student."""


class CheckFailure(AssertionError):
    """A check's failure: an AssertionError whose message says it all. In a notebook, IPython shows what
    `_render_traceback_` returns instead of a traceback: the message, and when the student's own code raised,
    its frames only (no frame of the checker)."""

    def _render_traceback_(self) -> list[str]:
        lines = str(self).splitlines()
        cause = self.__cause__
        if cause is not None and not isinstance(cause, AssertionError) and cause.__traceback__ is not None:
            import traceback
            frames = [f for f in traceback.extract_tb(cause.__traceback__)
                      if not f.filename.startswith(_PACKAGE)][-4:]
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
# the failure names none. Each exercise's module registers its checks' catalogues with `register_mistakes`,
# next to the check: the one way to add a known mistake (nothing else writes MISTAKES). CI runs every catalogued
# mistake through its check (tests/test_mistakes.py: each is told its own hint) and wrong answers of its own that
# are in no catalogue (tests/test_checker_uncatalogued.py: none is told a mistake, none crashes the check).

MISTAKES: dict[str, dict[str, dict]] = {}
"""check name -> {hint: {parameter of the check: the wrong function or class}}."""
MISTAKE_SEEDS = 3


def _answers(parameter: str, catalogue: dict) -> dict:
    """{hint: wrong function} of a one-parameter check as MISTAKES holds it: {hint: {parameter: wrong}}."""
    return {hint: {parameter: wrong} for hint, wrong in catalogue.items()}


def register_mistakes(check, parameter: str | tuple[str, ...], catalogue: dict) -> None:
    """Add known mistakes to the catalogue of `check` (a shipped check function), MISTAKES[its name].

    catalogue is {hint: wrong answer}, the answer put in place of the check's `parameter` when it is replayed
    ("known mistake: <hint>" for a student's answer that behaves exactly like it). A check with several
    parameters registers each parameter's mistakes with its own call; a mistake that replaces several
    parameters at once names them all, `parameter=("snapshot", "changed")`, and is a tuple of as many answers.
    A check's mistakes are tried in the order they are registered; a hint is registered once.
    """
    names = (parameter,) if isinstance(parameter, str) else tuple(parameter)
    unknown = set(names) - set(inspect.signature(check).parameters)
    if unknown:
        raise TypeError(f"{check.__name__} has no parameter {sorted(unknown)} to put a known mistake in")
    registered = MISTAKES.setdefault(check.__name__, {})
    for hint, answer in catalogue.items():
        if hint in registered:
            raise ValueError(f"{check.__name__}: the known mistake {hint!r} is registered twice")
        answers = (answer,) if isinstance(parameter, str) else tuple(answer)
        if len(answers) != len(names):
            raise ValueError(f"{check.__name__}: the known mistake {hint!r} needs one answer for each of {names}")
        registered[hint] = dict(zip(names, answers))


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
# more hint of HUNT_HINTS[check name], from a question that points where to look to the fix itself. The hunts'
# modules write their ladders next to their checks.

HUNT_HINTS: dict[str, list[str]] = {}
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
