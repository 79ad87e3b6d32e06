"""The exercise layer: exercises/ is generated from solutions/ (lsrl_lab.course) and checks itself (lsrl_lab.checks).

Untouched exercises must fail every check with "not implemented yet"; build/check must notice edits on
either side. That the solutions pass their checks is nbmake's part: the README's test command runs every
solution notebook (`--nbmake ... solutions`), a failed check raises in its cell, and the notebook twins
equal their .py files (test_solution_notebook_twin_is_current), so the solutions are not run twice.
"""

import json
import os
import runpy
import shutil
from pathlib import Path

import jupytext
import pytest

from lsrl_lab import checks, course
from lsrl_lab.cli import main
from lsrl_lab.errors import LsrlError

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS = sorted(p for p in (ROOT / "solutions").glob("*.py") if not p.name.startswith("_"))
NAMES = [p.stem for p in SOLUTIONS]


@pytest.fixture
def smoke(monkeypatch, tmp_path):
    """Run notebook code the way nbmake does under CI: smoke budgets, a scratch working folder; the
    notebook's figures are closed afterwards (a kernel would drop them with itself)."""
    import matplotlib.pyplot as plt
    monkeypatch.setenv("LSRL_SMOKE", "1")
    monkeypatch.chdir(tmp_path)
    yield tmp_path
    plt.close("all")


@pytest.fixture
def course_copy(tmp_path):
    """A scratch copy of solutions/ with its exercises built."""
    shutil.copytree(ROOT / "solutions", tmp_path / "solutions")
    course.build(tmp_path / "solutions", tmp_path / "exercises")
    return tmp_path / "solutions", tmp_path / "exercises"


def _checks_in(source: str) -> int:
    """How many checks a cell calls: the library's check_* or the public checks.compare."""
    return source.count("checks.check_") + source.count("checks.compare(")


def _check_calls(path: Path) -> int:
    """How many checks a notebook calls (in its code cells)."""
    return sum(_checks_in(c.source) for c in jupytext.read(path).cells if c.cell_type == "code")


# --- the committed files --------------------------------------------------------------------------


def test_there_are_five_exercises():
    assert {"ex01_fix_and_feature", "ex02_rsi", "ex03_visitation", "ex04_info_matrix",
            "ex05_silent_bug"} <= set(NAMES)


def test_exercises_are_up_to_date():
    assert course.check(ROOT / "solutions", ROOT / "exercises") == [], \
        "exercises/ is stale: run `lsrl-lab exercises build`"


@pytest.mark.parametrize("solution", SOLUTIONS, ids=NAMES)
def test_solution_notebook_twin_is_current(solution):
    assert course.notebook_is_current(solution), \
        f"{solution.with_suffix('.ipynb').name} is stale: run `lsrl-lab exercises sync`"


@pytest.mark.parametrize("solution", SOLUTIONS, ids=NAMES)
def test_solution_layout(solution):
    """Budget cell first (tagged parameters, reads LSRL_SMOKE), wall time stated, checks called."""
    nb = jupytext.read(solution)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert "parameters" in code[0].metadata.get("tags", [])
    assert 'LSRL_SMOKE = os.environ.get("LSRL_SMOKE") == "1"' in code[0].source
    text = solution.read_text(encoding="utf-8")
    assert "Wall time:** about" in text and "Try this" in text
    assert course.BEGIN in text and _check_calls(solution) >= 1


@pytest.mark.parametrize("name", NAMES)
def test_untouched_exercise_fails_every_check(name, smoke):
    """Run the exercise cell by cell: every check cell says "not implemented yet"; nothing else breaks."""
    nb = jupytext.read(ROOT / "exercises" / f"{name}.py")
    namespace = {"__name__": "__main__"}
    failed_checks = 0
    for i, cell in enumerate(c for c in nb.cells if c.cell_type == "code"):
        try:
            exec(compile(cell.source, f"{name}:cell{i}", "exec"), namespace)
        except AssertionError as e:
            assert _checks_in(cell.source), f"cell {i} failed an assertion outside a check: {e}"
            assert "not implemented yet" in str(e), str(e)
            failed_checks += 1
        except NotImplementedError:
            assert not _checks_in(cell.source)  # demos that call a stub may raise it
        else:
            assert not _checks_in(cell.source), f"check cell {i} passed on the untouched exercise"
    assert failed_checks >= 1


def test_silent_bug_check_catches_the_bug(smoke):
    namespace = runpy.run_path(str(ROOT / "solutions" / "ex05_silent_bug.py"), run_name="__main__")
    with pytest.raises(AssertionError, match="deployed changed"):
        checks.check_silent_bug(namespace["suspect_deploy"])
    with pytest.raises(AssertionError, match="distinct from online"):
        checks.check_silent_bug(lambda deployed, online: online)


# --- the checks themselves -----------------------------------------------------------------------


def test_a_failing_check_names_input_expected_got_and_seed():
    def off_by_one(k, n):
        return (k + 1) % n == 0

    with pytest.raises(AssertionError) as first:
        checks.check_fix(off_by_one, seed=123)
    message = str(first.value)
    assert "should_switch(k=" in message and "expected" in message and "got" in message
    assert "seed=123" in message
    with pytest.raises(AssertionError) as again:  # the seed replays the same failure
        checks.check_fix(off_by_one, seed=123)
    assert str(again.value) == message


def test_a_check_reports_a_crash_against_its_input():
    def crashes(reward, cost, ref_reward, ref_cost, sigma=0.2):
        raise ZeroDivisionError("oops")

    with pytest.raises(AssertionError, match=r"rsi\(reward=.*raised ZeroDivisionError"):
        checks.check_rsi(crashes)


def test_check_visitation_needs_something_to_check():
    with pytest.raises(TypeError):
        checks.check_visitation()


# --- build and check -----------------------------------------------------------------------------


def test_clear_solutions_keeps_indentation_and_uses_the_hint():
    text = ("# %%\n"
            "def f(x):\n"
            "    \"\"\"Doc.\"\"\"\n"
            "    ### BEGIN SOLUTION\n"
            "    ### HINT: add one\n"
            "    return x + 1\n"
            "    ### END SOLUTION\n"
            "\n"
            "### BEGIN SOLUTION\n"
            "y = 2\n"
            "### END SOLUTION\n")
    out = course.clear_solutions(text)
    assert "return x + 1" not in out and "y = 2" not in out and "###" not in out
    assert '    raise NotImplementedError("Exercise: add one")\n' in out
    assert f'\nraise NotImplementedError("Exercise: {course.DEFAULT_HINT}")\n' in out
    assert '    """Doc."""\n' in out


@pytest.mark.parametrize("text, line, words", [
    ("x = 1\n    ### END SOLUTION\n", 2, "without a matching"),
    ("### BEGIN SOLUTION\nx = 1\n", 1, "never closed"),
    ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION\n", 2, "inside the region"),
    ("# %%\n### BEGIN SOLUTION\n# %%\nx = 1\n### END SOLUTION\n", 3, "cell boundary"),
    ("### HINT: lost\n", 1, "outside a solution region"),
    ("### BEGIN SOLUTIONS\n", 1, "looks like a marker"),
    # near misses, in any case or spacing: each would leak a solution into exercises/ or drop a hint
    *[(f"x = 1\n{form}\ny = 2\n", 2, "looks like a marker but is not one") for form in (
        "## BEGIN SOLUTION", "### begin solution", "###BEGIN", "###BEGIN SOLUTION", "#### END SOLUTION",
        "### End Solution", "# BEGIN SOLUTION", "###END", "### HINT :", "###HINT: x", "## HINT: x", "### hint: x")],
])
def test_unbalanced_markers_raise_with_file_and_line(text, line, words):
    with pytest.raises(LsrlError, match=f"ex.py:{line}: .*{words}"):
        course.clear_solutions(text, source="ex.py")


def test_build_writes_nothing_when_a_solution_is_broken(tmp_path):
    (tmp_path / "solutions").mkdir()
    (tmp_path / "solutions" / "a_good.py").write_text("# %%\n### BEGIN SOLUTION\nx = 1\n### END SOLUTION\n")
    (tmp_path / "solutions" / "b_bad.py").write_text("# %%\ndef f():\n    ### BEGIN SOLUTION\n    return 1\n")
    with pytest.raises(LsrlError, match=r"b_bad\.py:3"):
        course.build(tmp_path / "solutions", tmp_path / "exercises")
    assert not (tmp_path / "exercises").exists() or not any((tmp_path / "exercises").iterdir())


def test_missing_solutions_folder_is_a_clear_error(tmp_path):
    with pytest.raises(LsrlError, match="solutions folder .* not found"):
        course.build(tmp_path / "nowhere", tmp_path / "exercises")
    with pytest.raises(LsrlError, match="not found"):
        course.check(tmp_path / "nowhere", tmp_path / "exercises")
    (tmp_path / "empty").mkdir()
    with pytest.raises(LsrlError, match="no solution files"):
        course.check(tmp_path / "empty", tmp_path / "exercises")


def test_build_makes_py_and_ipynb_twins_without_outputs(course_copy):
    solutions, exercises = course_copy
    for name in NAMES:
        py, nb = exercises / f"{name}.py", exercises / f"{name}.ipynb"
        assert py.exists() and nb.exists()
        assert "### BEGIN SOLUTION" not in py.read_text() and "NotImplementedError" in py.read_text()
        cells = json.loads(nb.read_text())["cells"]
        assert all(not c.get("outputs") and c.get("execution_count") is None
                   for c in cells if c["cell_type"] == "code")
        first_code = next(c for c in cells if c["cell_type"] == "code")
        assert "parameters" in first_code["metadata"]["tags"]
    assert course.check(solutions, exercises) == []


def test_build_is_idempotent_and_leaves_current_files_alone(course_copy):
    solutions, exercises = course_copy
    before = {p: p.stat().st_mtime_ns for p in exercises.iterdir()}
    course.build(solutions, exercises)
    assert {p: p.stat().st_mtime_ns for p in exercises.iterdir()} == before


def test_editing_a_solution_and_rebuilding_updates_its_exercise(course_copy):
    solutions, exercises = course_copy
    solution = solutions / "ex02_rsi.py"
    text = solution.read_text()
    edited = text.replace("### HINT: first the indicator", "### HINT: start with the indicator", 1)
    assert edited != text
    solution.write_text(edited)
    stale = course.check(solutions, exercises)
    assert sorted(stale) == sorted([f"{exercises / 'ex02_rsi.py'} (stale)", f"{exercises / 'ex02_rsi.ipynb'} (stale)",
                                    f"{solutions / 'ex02_rsi.ipynb'} (stale: run `lsrl-lab exercises build`)"])
    course.build(solutions, exercises)        # one command: the exercise and the solution's own twin
    assert course.check(solutions, exercises) == []
    assert "Exercise: start with the indicator" in (exercises / "ex02_rsi.py").read_text()
    assert "Exercise: start with the indicator" in (exercises / "ex02_rsi.ipynb").read_text()


def test_hand_edits_to_an_exercise_are_caught(course_copy):
    solutions, exercises = course_copy
    py = exercises / "ex01_fix_and_feature.py"
    py.write_text(py.read_text().replace('raise NotImplementedError("Exercise: one line with the modulo operator")',
                                         "return k % n == 0"))
    nb_path = exercises / "ex03_visitation.ipynb"
    nb = json.loads(nb_path.read_text())
    nb["cells"][0]["source"] = ["a hand edit"]
    nb_path.write_text(json.dumps(nb))
    assert sorted(course.check(solutions, exercises)) == sorted([f"{py} (stale)", f"{nb_path} (stale)"])
    course.build(solutions, exercises)
    assert course.check(solutions, exercises) == []


def test_an_exercise_notebook_with_outputs_is_stale(course_copy):
    solutions, exercises = course_copy
    nb_path = exercises / "ex02_rsi.ipynb"
    nb = json.loads(nb_path.read_text())
    code = next(c for c in nb["cells"] if c["cell_type"] == "code")
    code["outputs"] = [{"output_type": "stream", "name": "stdout", "text": ["hi\n"]}]
    code["execution_count"] = 1
    nb_path.write_text(json.dumps(nb))
    assert course.check(solutions, exercises) == [f"{nb_path} (stale)"]


def test_missing_and_extra_exercises(course_copy):
    solutions, exercises = course_copy
    (exercises / "ex04_info_matrix.ipynb").unlink()
    (exercises / "my_notes.py").write_text("# %%\nprint('mine')\n")
    shutil.copy(exercises / "ex02_rsi.py", exercises / "ex99_removed.py")  # a generated orphan
    problems = course.check(solutions, exercises)
    assert f"{exercises / 'ex04_info_matrix.ipynb'} (missing)" in problems
    assert any(p.startswith(f"{exercises / 'my_notes.py'} (extra") for p in problems)
    assert any(p.startswith(f"{exercises / 'ex99_removed.py'} (extra") for p in problems)
    course.build(solutions, exercises)
    assert not (exercises / "ex99_removed.py").exists()  # generated orphans go, hand-made files stay
    assert course.check(solutions, exercises) == [f"{exercises / 'my_notes.py'} (extra: no "
                                                  f"{solutions / 'my_notes.py'})"]


def test_solution_only_cells_are_dropped(tmp_path):
    (tmp_path / "solutions").mkdir()
    (tmp_path / "solutions" / "ex.py").write_text(
        '# %% tags=["parameters"]\nN = 1\n\n# %% tags=["solution-only"]\nprint("the answer")\n\n'
        "# %%\ndef f():\n    ### BEGIN SOLUTION\n    return 42\n    ### END SOLUTION\n")
    course.sync(tmp_path / "solutions")
    course.build(tmp_path / "solutions", tmp_path / "exercises")
    text = (tmp_path / "exercises" / "ex.py").read_text()
    assert "the answer" not in text and "return 42" not in text and "N = 1" in text
    assert course.check(tmp_path / "solutions", tmp_path / "exercises") == []


# --- instructor tooling: new, sync, build, check --------------------------------------------------------


def test_an_ordinary_comment_is_not_mistaken_for_a_marker():
    text = "# Begin by flattening x\n# the end of the solution comes later\nx = 1\n"
    assert course.clear_solutions(text) == text


def test_check_fails_on_a_stale_solution_notebook_and_build_rewrites_it(course_copy):
    solutions, exercises = course_copy
    py = solutions / "ex02_rsi.py"
    py.write_text(py.read_text().replace("**Wall time:** about", "**Wall time:** roughly about"))
    course.build(solutions, exercises)                    # the exercise and the solution's own twin
    assert course.check(solutions, exercises) == []
    old = (solutions / "ex02_rsi.ipynb").read_text()
    (solutions / "ex02_rsi.ipynb").write_text(old.replace("roughly about", "about"))
    os.utime(solutions / "ex02_rsi.ipynb", (1, 1))        # older than its .py: stale, not edited in Jupyter
    assert course.check(solutions, exercises) == [
        f"{solutions / 'ex02_rsi.ipynb'} (stale: run `lsrl-lab exercises build`)"]
    assert course.sync(solutions) == [solutions / "ex02_rsi.ipynb"]   # sync fixes the twin, as build does
    assert course.check(solutions, exercises) == []


def test_check_flags_a_solution_region_left_in_an_exercise(course_copy):
    solutions, exercises = course_copy
    ex = exercises / "ex01_fix_and_feature.py"
    ex.write_text(ex.read_text() + "\n# %%\n### BEGIN SOLUTION\nanswer = 42\n### END SOLUTION\n")
    problems = course.check(solutions, exercises)
    assert any("ex01_fix_and_feature.py:" in p and "solution marker left in an exercise" in p for p in problems)


def test_sync_never_overwrites_a_notebook_edited_in_jupyter(course_copy):
    solutions, _ = course_copy
    nb = solutions / "ex02_rsi.ipynb"
    edited = json.loads(nb.read_text())
    edited["cells"][0]["source"] = "# edited in Jupyter"
    nb.write_text(json.dumps(edited))
    with pytest.raises(LsrlError, match="is newer than ex02_rsi.py and differs"):
        course.sync(solutions)
    with pytest.raises(LsrlError, match="is newer than ex02_rsi.py and differs"):
        course.build(solutions, _)
    assert json.loads(nb.read_text())["cells"][0]["source"] == "# edited in Jupyter"


def test_a_scaffolded_exercise_builds_checks_and_runs(course_copy, smoke, capsys):
    solutions, exercises = course_copy
    assert main(["exercises", "new", "ex06_last_tenth", "--solutions", str(solutions),
                 "--exercises", str(exercises)]) == 0
    assert main(["exercises", "check", "--solutions", str(solutions), "--exercises", str(exercises)]) == 0
    capsys.readouterr()
    solution = solutions / "ex06_last_tenth.py"
    test_solution_layout(solution)                       # the rules every exercise follows
    runpy.run_path(str(solution), run_name="__main__")   # the reference passes its own check
    assert "✓ last_tenth_mean" in capsys.readouterr().out
    nb = jupytext.read(exercises / "ex06_last_tenth.py")  # the student's version: the check says so
    namespace = {"__name__": "__main__"}
    with pytest.raises(AssertionError, match="not implemented yet"):
        for cell in (c for c in nb.cells if c.cell_type == "code"):
            exec(compile(cell.source, "ex06", "exec"), namespace)
    with pytest.raises(LsrlError, match="exists already"):
        course.new("ex06_last_tenth", solutions)
    with pytest.raises(LsrlError, match="lower-case letters"):
        course.new("Ex 7", solutions)


# --- no leak path: each is an error that names the file and line ----------------------------------------


@pytest.mark.parametrize("line", ["# ### BEGIN SOLUTION", "# ### END SOLUTION", "# BEGIN SOLUTION", "# ### HINT: x",
                                  "# ## begin solution", "#     ### BEGIN SOLUTION", "# End solution"])
def test_a_marker_in_a_markdown_cell_is_an_error(line):
    text = f"# %%\nx = 1\n\n# %% [markdown]\n# The answer:\n{line}\n# 42\n"
    with pytest.raises(LsrlError, match=r"ex\.py:6: .*(markdown cell|looks like a marker)"):
        course.clear_solutions(text, source="ex.py")


@pytest.mark.parametrize("tags", ['["solution_only"]', '["Solution-only"]', '["solutions-only"]', '["solution only"]',
                                  '["solutiononly"]', '["soluton-only"]', "['SOLUTION-ONLY']",
                                  '["parameters", "solution_only"]'])
def test_a_tag_close_to_solution_only_is_an_error(tags):
    text = f"# %%\nx = 1\n\n# %% [markdown] tags={tags}\n# The answer is 42\n"
    with pytest.raises(LsrlError, match=r"ex\.py:4: .*close to the tag 'solution-only'"):
        course.clear_solutions(text, source="ex.py")


def test_solution_only_outside_a_tags_list_is_an_error_and_the_exact_tag_drops_the_cell():
    with pytest.raises(LsrlError, match=r"ex\.py:1: 'solution-only' is close"):
        course.clear_solutions("# %% solution-only\nprint(42)\n", source="ex.py")
    for quoted in ('"solution-only"', "'solution-only'"):
        text = (f"# %%\n### BEGIN SOLUTION\nx = 1\n### END SOLUTION\n\n"
                f"# %% [markdown] tags=[{quoted}]\n# 42 is the answer\n")
        assert "42" not in course.student_text(text)


def test_a_solution_without_a_region_is_an_error_and_nothing_is_written(tmp_path):
    (tmp_path / "solutions").mkdir()
    (tmp_path / "solutions" / "whole.py").write_text('# %% [markdown]\n# Try this\n\n# %%\nanswer = 42\n')
    with pytest.raises(LsrlError, match=r"whole\.py:1: no solution region"):
        course.build(tmp_path / "solutions", tmp_path / "exercises")
    with pytest.raises(LsrlError, match=r"whole\.py:1: no solution region"):
        course.check(tmp_path / "solutions", tmp_path / "exercises")
    assert not (tmp_path / "exercises").exists()


def test_a_marker_left_in_an_exercise_notebook_is_found_in_any_cell(course_copy):
    solutions, exercises = course_copy
    nb_path = exercises / "ex02_rsi.ipynb"
    nb = json.loads(nb_path.read_text())
    nb["cells"][1]["source"] = ["Worked answer\n", "### BEGIN SOLUTION\n", "42\n", "### END SOLUTION\n"]
    nb_path.write_text(json.dumps(nb))
    problems = course.check(solutions, exercises)
    assert f"{nb_path}:cell 1, line 2 (a solution marker left in an exercise: rebuild it)" in problems
    assert f"{nb_path}:cell 1, line 4 (a solution marker left in an exercise: rebuild it)" in problems


# --- release: the student's tree ----------------------------------------------------------------------------


@pytest.fixture
def small_course(tmp_path):
    """A course root with every kind of file a release copies or leaves out (the real solutions and exercises)."""
    root = tmp_path / "course"
    shutil.copytree(ROOT / "solutions", root / "solutions")
    course.build(root / "solutions", root / "exercises")
    (root / "lsrl_lab" / "__pycache__").mkdir(parents=True)
    (root / "lsrl_lab" / "__init__.py").write_text("")
    (root / "lsrl_lab" / "__pycache__" / "x.pyc").write_bytes(b"0")
    (root / "notebooks").mkdir()
    lesson = ('# %% [markdown]\n# # Lesson\n# **Try this.** What is 6 x 7?\n\n'
              '# %% [markdown] tags=["solution-only"]\n# *Worked answer:* 42.\n\n# %%\nprint(1)\n')
    (root / "notebooks" / "01_lesson.py").write_text(lesson)
    (root / "notebooks" / "01_lesson.ipynb").write_text(course.notebook_text(lesson))
    (root / "docs").mkdir()
    (root / "docs" / "protocol.md").write_text("# Protocol\n")
    (root / "docs" / "instructors.md").write_text("# Rubric: the answer is 42\n")
    (root / "results" / "gymic" / "run" / ".checkpoints").mkdir(parents=True)
    (root / "results" / "gymic" / "run" / "summary.json").write_text("{}")
    (root / "results" / "gymic" / "run" / ".checkpoints" / "big.pt").write_bytes(b"0" * 100)
    (root / "README.md").write_text("# Course\n")
    return root


def test_release_writes_the_students_tree_without_solutions(small_course, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(small_course)
    assert main(["exercises", "release", str(tmp_path / "student")]) == 0
    assert "files of the student's tree" in capsys.readouterr().out
    student = tmp_path / "student"
    files = {p.relative_to(student).as_posix() for p in student.rglob("*") if p.is_file()}
    assert {"README.md", "lsrl_lab/__init__.py", "docs/protocol.md", "results/gymic/run/summary.json",
            "notebooks/01_lesson.py", "notebooks/01_lesson.ipynb"} <= files
    assert {f"exercises/{name}.{ext}" for name in NAMES for ext in ("py", "ipynb")} <= files
    assert not any(f.startswith(("solutions/", "docs/instructors.md")) or "__pycache__" in f or ".checkpoints" in f
                   for f in files), files
    for name in NAMES:                           # the exercises as built, byte for byte
        built = (small_course / "exercises" / f"{name}.py").read_bytes()
        assert (student / "exercises" / f"{name}.py").read_bytes() == built
    for lesson in ("01_lesson.py", "01_lesson.ipynb"):     # the lessons' worked answers stay behind
        text = (student / "notebooks" / lesson).read_text()
        assert "What is 6 x 7" in text and "42" not in text
    assert course.check(small_course / "solutions", student / "exercises") == []


def test_release_refuses_a_stale_course_a_full_folder_and_a_folder_inside_what_it_copies(small_course, tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "mine.txt").write_text("mine")
    with pytest.raises(LsrlError, match="is not an empty folder"):
        course.release(tmp_path / "full", small_course)
    with pytest.raises(LsrlError, match="inside the course's docs/"):
        course.release(small_course / "docs" / "release", small_course)
    py = small_course / "exercises" / "ex02_rsi.py"
    py.write_text(py.read_text() + "\n# a hand edit\n")
    with pytest.raises(LsrlError, match=r"not released: .*ex02_rsi\.py \(stale\).*exercises build"):
        course.release(tmp_path / "student", small_course)
    assert not (tmp_path / "student").exists()
