"""The capstone (docs/capstone.md): `lsrl-lab lab --board` writes a student's row on a results board below the
shipped criteria's rows, from the lab's own numbers; a rerun updates the row instead of adding one; a bad
board path fails with one line before any training; the brief names commands that exist and quotes the
shipped Table 1 exactly as the committed report file holds it."""

import re
from pathlib import Path

import matplotlib
import pytest

from conftest import TOY

matplotlib.use("Agg")

import lsrl_lab  # noqa: E402
from lsrl_lab.cli import _parser, main  # noqa: E402
from lsrl_lab.criterion_lab import BOARD_MARK, lab, load_criterion_file, shipped_results  # noqa: E402
from lsrl_lab.errors import LsrlError  # noqa: E402

# one xdist worker runs this file: its module fixtures are made once (README, the test command)
pytestmark = pytest.mark.xdist_group("capstone")

ROOT = Path(__file__).resolve().parents[1]
CAPSTONE = ROOT / "docs" / "capstone.md"


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """A stand-in for results/gymic at the smoke budget: None and FIX, seed 0 (tests/test_report.py's, one seed)."""
    folder = tmp_path_factory.mktemp("shipped")
    configs = lsrl_lab.batch.configs_for(["gymic"], ["none", "fix"], "smoke", [0])
    lsrl_lab.compare(configs, folder, jobs=2, progress=False)
    return folder


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    path = tmp_path_factory.mktemp("toy") / "every_n.py"
    path.write_text(TOY)
    return path


def _rows(board: Path) -> list[list[str]]:
    lines = board.read_text().splitlines()
    assert lines[0] == BOARD_MARK
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in lines[3:]]


def test_lab_writes_a_row_on_the_board_below_the_baselines_and_a_rerun_updates_it(shipped, toy, tmp_path, capsys):
    board = tmp_path / "board.md"
    args = ["lab", str(toy), "--results", str(shipped), "--out", str(tmp_path / "mine"), "--board", str(board)]
    assert main(args) == 0
    assert f"board: {board}" in capsys.readouterr().out
    rows = _rows(board)
    assert [(r[0], r[1]) for r in rows] == [("none", "baseline"), ("fix", "baseline"), ("Every-n", "student")]
    # the row carries the lab's own numbers: Table 1's RSI and the seed-mean R and C it came from
    report = lab(load_criterion_file(toy), results=shipped, out=tmp_path / "mine", progress=False)
    mine = next(r for r in report.rows if r["criterion"] == "every_n")
    r, c = report.means["gymic"]["every_n"]
    assert rows[-1][2:5] == ["gymic", "smoke, 2,000 env steps", "0"]
    assert rows[-1][5:8] == [f"{r:.4g}", f"{c:.4g}", f"{mine['rsi']:.2f}"]
    assert rows[-1][8] in ("passed", "failed") and rows[-1][10] == lsrl_lab.__version__
    # a second run of the same criterion (its runs reused) updates its row instead of adding one
    (toy.parent / "again.py").write_text(TOY)
    assert main(args[:1] + [str(toy.parent / "again.py")] + args[2:]) == 0
    again = _rows(board)
    assert len(again) == 3 and [r[0] for r in again] == ["none", "fix", "Every-n"] and again[-1][5:8] == rows[-1][5:8]


def test_a_bad_board_fails_with_one_line_before_training_and_writes_nothing(shipped, toy, tmp_path, capsys):
    out = tmp_path / "mine"
    missing = tmp_path / "no-such-folder" / "board.md"
    assert main(["lab", str(toy), "--results", str(shipped), "--out", str(out), "--board", str(missing)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "does not exist" in err
    assert re.match(r"lsrl-lab: error: .+ \(.+\)$", err), err  # tests/test_bad_inputs.py's one-line form
    assert not missing.parent.exists() and not out.exists()  # nothing trained, nothing written
    notes = tmp_path / "notes.md"
    notes.write_text("# my notes\n")
    assert main(["lab", str(toy), "--results", str(shipped), "--out", str(out), "--board", str(notes)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.match(r"lsrl-lab: error: .+ is not a results board.+ \(.+\)$", err), err
    with pytest.raises(LsrlError, match="is not a results board"):
        lab(load_criterion_file(toy), results=shipped, out=out, board=notes)
    assert notes.read_text() == "# my notes\n" and not out.exists()


def test_the_brief_names_commands_that_exist():
    text = CAPSTONE.read_text()
    commands = set(re.findall(r"lsrl-lab (\w+)", text))
    known = set(_parser()._subparsers._group_actions[0].choices)
    assert commands and commands <= known, commands - known
    help_text = _parser()._subparsers._group_actions[0].choices["lab"].format_help()
    assert "--board" in help_text and "--board" in text
    assert "capstone.md" in (ROOT / "docs" / "instructors.md").read_text()
    assert "docs/capstone.md" in (ROOT / "README.md").read_text()


def test_the_briefs_baseline_table_is_the_committed_report_file():
    text = CAPSTONE.read_text()
    start = "<!-- gymic table1: copied from results/gymic/report/gymic_table1.md -->\n"
    quoted = text[text.index(start) + len(start):text.index("<!-- end gymic table1 -->")].strip()
    assert quoted == (shipped_results("gymic") / "report" / "gymic_table1.md").read_text().strip()
