"""What a student sees when a check fails: in a notebook, the check's message and no traceback of the checker
(checks.CheckFailure's `_render_traceback_`), still an AssertionError; the hunts (ex05, ex09, ex10) name
their bug only after a failed try: no stub message of theirs names it, and each failed try of a hunt's check
reveals one more hint."""

import re
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

from lsrl_lab import checks
from lsrl_lab.checks import engine

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("check_messages")

ROOT = Path(__file__).resolve().parents[1]
ANSI = re.compile(r"\x1b\[[0-9;]*m")

WRONG = "from lsrl_lab import checks\nchecks.check_fix(lambda k, n: k % n == 1, seed=0)"
CRASH = "def should_switch(k, n):\n    return [True][k]\n\nchecks.check_fix(should_switch, seed=0)"


@pytest.fixture(scope="module")
def outputs():
    """The error outputs of a tiny notebook with two failing check cells, run in a Jupyter kernel."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(WRONG), nbformat.v4.new_code_cell(CRASH)])
    NotebookClient(nb, timeout=120, kernel_name="python3", allow_errors=True).execute(cwd=str(ROOT))
    errors = []
    for cell in nb.cells:
        (error,) = [o for o in cell.outputs if o.output_type == "error"]
        errors.append((error, [line for entry in error.traceback for line in ANSI.sub("", entry).splitlines()]))
    return errors


def test_a_failing_check_shows_its_message_not_the_checker(outputs):
    error, lines = outputs[0]
    assert error.ename == "CheckFailure" and issubclass(checks.CheckFailure, AssertionError)
    text = "\n".join(lines)
    assert "✗ FIX_n (should_switch): should_switch(k=1, n=1)" in text and "seed=0" in text, text
    assert "known mistake:" in text, text
    assert "lsrl_lab/checks" not in text and "Traceback" not in text, text
    assert len(lines) < 10, text


def test_a_crashing_answer_shows_the_message_and_only_the_students_frames(outputs):
    _, lines = outputs[1]
    text = "\n".join(lines)
    assert "raised IndexError: list index out of range" in text, text
    assert "return [True][k]" in text, text  # the student's own line
    assert "lsrl_lab/checks" not in text and "_judged" not in text and "wrapper" not in text, text
    assert len(lines) < 16, text


def test_a_check_still_raises_an_assertion_error():
    with pytest.raises(AssertionError, match="known mistake"):
        checks.check_fix(lambda k, n: k % n == 1, seed=0)


# --- hunts that stay hunts ------------------------------------------------------------------------------

BUG_WORDS = {  # words that would name the hunt's bug in a stub's message (lower case; \b-bounded)
    "ex05_silent_bug": ["cop", "clone", "share", "alias", "storage", "memory", "buffer", "data_ptr",
                        "load_state_dict", ".data", "in place", "in-place", "own tensors", "batchnorm", "running stat",
                        "rebind", "parameters"],
    "ex09_truncation_hunt": ["truncat", "terminat", "flag", "reset", "final_states", "next_states", "cap",
                             "time limit", "no future", "bootstrap", "done", "cut"],
    "ex10_frame_stack_hunt": ["off by one", "off-by-one", "late", "one step", "*at*", "begin", "episode_starts[",
                              "flag", "before that step", "previous episode", "t - 1", "t-1", "earlier"],
}
HUNT_CHECKS = {"ex05_silent_bug": ["check_change_detector", "check_silent_bug"],
               "ex09_truncation_hunt": ["check_td_targets"], "ex10_frame_stack_hunt": ["check_frame_stacks"]}


def _stub_messages(name: str) -> list[str]:
    text = (ROOT / "exercises" / f"{name}.py").read_text()
    return [eval(m) for m in re.findall(r'raise NotImplementedError\(("(?:[^"\\]|\\.)*")\)', text)]


def _named(words, text):
    text = text.lower()
    return [w for w in words if re.search(r"(?<![a-z])" + re.escape(w), text)]


@pytest.mark.parametrize("name", sorted(BUG_WORDS))
def test_no_hunt_stub_names_its_bug(name):
    messages = _stub_messages(name)
    assert len(messages) >= 2, messages
    for message in messages:
        assert not _named(BUG_WORDS[name], message), (message, _named(BUG_WORDS[name], message))


@pytest.mark.parametrize("name", sorted(BUG_WORDS))
def test_a_hunt_checks_stub_failure_names_no_bug_and_reveals_no_hint(name, monkeypatch):
    monkeypatch.setattr(engine, "_hints_shown", {})
    for check, message in zip(HUNT_CHECKS[name], _stub_messages(name)[-len(HUNT_CHECKS[name]):]):
        def stub(*args, **kwargs):
            raise NotImplementedError(message)
        arguments = [stub, stub] if check == "check_change_detector" else [stub]
        with pytest.raises(AssertionError, match="not implemented yet") as failure:
            getattr(checks, check)(*arguments, seed=0)
        assert "hunt hints" not in str(failure.value)
        assert not _named(BUG_WORDS[name], str(failure.value).split(": ", 1)[1]), str(failure.value)


def test_ex05_opens_with_symptoms_and_no_spoiler():
    text = (ROOT / "exercises" / "ex05_silent_bug.py").read_text()
    intro = text.split("# %% tags=[\"parameters\"]")[0].split("# # Exercise 5")[1]
    try_this = text.split("# ## Try this")[1]
    for part in (intro, try_this):
        assert not _named(["cop", "clone", "share", "alias", "storage", "buffer", "data_ptr", "load_state_dict",
                           "assign=", ".data", "in place", "in-place"], part), part
    assert "curves" in intro


def test_ex09_says_the_cap_is_not_part_of_the_task():
    text = (ROOT / "exercises" / "ex09_truncation_hunt.py").read_text()
    assert "not part of the\n# task" in text or "not part of the task" in text


def test_each_failed_try_of_a_hunt_reveals_one_more_hint(monkeypatch):
    monkeypatch.setattr(engine, "_hints_shown", {})
    ladder = checks.HUNT_HINTS["check_td_targets"]

    def as_written(rewards, next_states, final_states, terminated, truncated, values, gamma):
        return rewards + gamma * values[next_states] * (1.0 - (terminated | truncated))
    for tries in range(1, len(ladder) + 2):
        with pytest.raises(AssertionError) as failure:
            checks.check_td_targets(as_written, cases=5, seed=tries)
        message = str(failure.value)
        shown = [hint for hint in ladder if hint in message]
        assert shown == ladder[:min(tries, len(ladder))], message
    checks.check_td_targets(lambda rewards, next_states, final_states, terminated, truncated, values, gamma:
                            rewards + gamma * np.asarray(values)[final_states] * (1.0 - terminated), cases=5, seed=0)
    assert set(checks.HUNT_HINTS) == {c for names in HUNT_CHECKS.values() for c in names}
