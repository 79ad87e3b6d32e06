"""Every "Try this" question and every lesson exercise has a worked answer that students never see.

- A solution's `## Try this` cell has as many top-level `- ` bullets as the solution-only cell after it
  (`## Worked answers (instructors)`) has numbered answers; no exercise file holds "Worked answers".
- A lesson's "Try this" bullets and numbered `## Exercises` items are answered in its section of
  docs/answers.md (`## 0N · ...`): one numbered answer each, numbered as the exercise, opening with the
  exercise's first words.
- docs/answers.md is instructors-only: in `course.INSTRUCTORS_ONLY` and in site/conf.py's exclude_patterns.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from lsrl_lab import course

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS = sorted((ROOT / "solutions").glob("ex*.py"))
LESSONS = sorted((ROOT / "notebooks").glob("0*.py"))
ANSWERS = ROOT / "docs" / "answers.md"
ITEM = re.compile(r"^(\d+)\.\s+(.*)")


def _cells(path: Path) -> list[tuple[str, list[str]]]:
    """(header line, text lines) of each py:percent cell; a markdown cell's lines lose their `# `."""
    cells: list[tuple[str, list[str]]] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("# %%"):
            cells.append((line, []))
        elif cells:
            text = line[2:] if line.startswith("# ") else ("" if line == "#" else line)
            cells[-1][1].append(text)
    return cells


def _is_markdown(header: str) -> bool:
    return header.startswith("# %% [markdown]")


def _bullets(lines: list[str]) -> list[str]:
    return [line[2:] for line in lines if line.startswith("- ")]


def _numbered(lines: list[str]) -> list[tuple[int, str]]:
    return [(int(m.group(1)), m.group(2)) for m in map(ITEM.match, lines) if m]


def _words(text: str, n: int) -> list[str]:
    """The first n words of a question or an answer's quote, without markdown, links and quotes."""
    text = re.sub(r"\]\([^)]*\)", "", text)
    text = re.sub(r"[*`\"“”\[\]…]", "", text)
    return [word.strip(".,:;()—-") for word in text.split()[:n]]


def test_every_solution_has_a_worked_answer_per_try_this_bullet():
    assert len(SOLUTIONS) >= 10
    for path in SOLUTIONS:
        cells = _cells(path)
        tries = [i for i, (h, lines) in enumerate(cells)
                 if _is_markdown(h) and any(line.strip() == "## Try this" for line in lines)]
        assert len(tries) == 1, f"{path.name}: expected one '## Try this' cell, found {len(tries)}"
        bullets = _bullets(cells[tries[0]][1])
        assert bullets, f"{path.name}: its Try this cell has no bullet"
        assert tries[0] + 1 < len(cells), f"{path.name}: no cell after Try this (the worked answers)"
        header, lines = cells[tries[0] + 1]
        assert header == '# %% [markdown] tags=["solution-only"]', \
            f"{path.name}: the cell after Try this must be a markdown cell tagged solution-only, got {header!r}"
        assert any(line.strip() == "## Worked answers (instructors)" for line in lines), \
            f"{path.name}: the solution-only cell after Try this is not titled 'Worked answers (instructors)'"
        numbers = [n for n, _ in _numbered(lines)]
        assert numbers == list(range(1, len(bullets) + 1)), \
            f"{path.name}: {len(bullets)} Try-this bullets but answers numbered {numbers}"


@pytest.mark.parametrize("folder", ["exercises", "solutions"])
def test_no_worked_answer_reaches_an_exercise(folder):
    if folder == "solutions":   # the generated text, straight from each solution
        texts = {p.name: course.exercise_text(p) for p in SOLUTIONS}
    else:
        texts = {p.name: p.read_text(encoding="utf-8") for p in (ROOT / "exercises").iterdir()
                 if p.suffix in (".py", ".ipynb")}
        assert len(texts) >= 20
    leaked = sorted(name for name, text in texts.items() if "Worked answers" in text)
    assert not leaked, f"worked answers in the student's version: {leaked}"


def _lesson_questions(path: Path) -> tuple[list[str], list[tuple[int, str]]]:
    """The lesson's "Try this" bullets and its numbered exercises, in order."""
    tries: list[str] = []
    exercises: list[tuple[int, str]] = []
    for header, lines in _cells(path):
        if not _is_markdown(header):
            continue
        section = None
        for line in lines:
            if line.startswith("#"):    # a heading ends the previous block
                section = ("try" if re.match(r"#+\s*Try this", line, re.I) else
                           "exercises" if re.match(r"#+\s*Exercises\s*$", line) else None)
            elif re.match(r"\*\*Try this[.:]?\*\*", line, re.I):
                section = "try"
            elif section == "try" and line.startswith("- "):
                tries.append(line[2:])
            elif section == "exercises" and ITEM.match(line):
                exercises.append(_numbered([line])[0])
    return tries, exercises


def _answer_sections() -> dict[str, list[tuple[int, str]]]:
    """{lesson number "01": its numbered answers} from docs/answers.md."""
    sections: dict[str, list[tuple[int, str]]] = {}
    current = None
    for line in ANSWERS.read_text(encoding="utf-8").splitlines():
        heading = re.match(r"^## (\d\d) · ", line)
        if heading:
            current = sections.setdefault(heading.group(1), [])
        elif line.startswith("## "):
            current = None
        elif current is not None and ITEM.match(line):
            current.extend(_numbered([line]))
    return sections


def test_the_lessons_questions_are_found():
    counts = {p.name[:2]: sum(map(len, _lesson_questions(p))) for p in LESSONS}
    assert len(counts) == 6 and all(counts.values()), f"a lesson with no exercise found: {counts}"
    # lesson 01's exercise list: five course exercises, then four to try in the notebook
    assert [n for n, _ in _lesson_questions(LESSONS[0])[1]] == list(range(1, 10))


@pytest.mark.parametrize("lesson", LESSONS, ids=lambda p: p.stem)
def test_every_lesson_question_has_its_answer(lesson):
    tries, exercises = _lesson_questions(lesson)
    answers = _answer_sections().get(lesson.name[:2])
    assert answers is not None, f"docs/answers.md has no section '## {lesson.name[:2]} · ...'"
    assert len(answers) == len(tries) + len(exercises), \
        f"{lesson.name}: {len(tries)} Try-this bullets and {len(exercises)} exercises, {len(answers)} answers"
    # the exercises are answered last in the section, with their own numbers, in order
    answered = answers[len(tries):]
    assert [n for n, _ in answered] == [n for n, _ in exercises], \
        f"{lesson.name}: exercises {[n for n, _ in exercises]}, answers {[n for n, _ in answered]}"
    questions = tries + [q for _, q in exercises]
    for question, (n, answer) in zip(questions, answers):
        want = _words(question, 4)
        assert _words(answer, 4) == want, \
            f"{lesson.name}, answer {n}: should open by quoting {' '.join(want)!r}, opens {answer[:60]!r}"


def test_answers_are_instructors_only():
    assert ANSWERS.is_file()
    assert "docs/answers.md" in course.INSTRUCTORS_ONLY
    conf = ast.parse((ROOT / "site" / "conf.py").read_text(encoding="utf-8"))
    excluded = next(node.value for node in conf.body if isinstance(node, ast.Assign)
                    and [t.id for t in node.targets if isinstance(t, ast.Name)] == ["exclude_patterns"])
    assert "docs/answers.md" in ast.literal_eval(excluded)
    assert "answers.md" in (ROOT / "docs" / "instructors.md").read_text(encoding="utf-8")
